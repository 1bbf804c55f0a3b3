//! What `scenarios/README.md` documents against what a parser accepts: each raw section's field
//! names, as serde's derive hands them to the deserializer, against the keys in the first column
//! of that section's tables in the README. This crate's test checks its sections; the learner
//! crate's, its `[learner.<algorithm>]` tables.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;

use serde::Deserialize;
use serde::de::Visitor;

/// The end of a look at a struct's fields: a deserialiser error that carries nothing.
#[derive(Debug)]
struct Looked;

impl fmt::Display for Looked {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("field names recorded")
    }
}

impl std::error::Error for Looked {}

impl serde::de::Error for Looked {
    fn custom<T: fmt::Display>(_: T) -> Self {
        Looked
    }
}

/// A deserialiser that records the field names a derived `Deserialize` asks for, then refuses.
struct FieldNames<'a>(&'a mut &'static [&'static str]);

impl<'de> serde::Deserializer<'de> for FieldNames<'_> {
    type Error = Looked;

    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Looked> {
        Err(Looked)
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _: &'static str,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Looked> {
        *self.0 = fields;
        Err(Looked)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option
        unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier ignored_any
    }
}

/// The keys a raw section accepts.
pub fn keys_of<T: for<'de> Deserialize<'de>>() -> BTreeSet<String> {
    let mut fields: &'static [&'static str] = &[];
    let _ = T::deserialize(FieldNames(&mut fields));
    assert!(!fields.is_empty(), "{} names no fields", std::any::type_name::<T>());
    fields.iter().map(|f| f.to_string()).collect()
}

/// The keys `readme` documents per section: the backticked names in the first column of each
/// table under a `## ` heading (`top` for "Top level", else the heading's `[name]` or
/// `[[name]]`), and those of the `[[arena.obstacles]]` examples, as `arena.obstacles`.
pub fn documented(readme: &str) -> BTreeMap<String, BTreeSet<String>> {
    let mut sections: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut section = String::new();
    let mut in_obstacle = false;
    for line in readme.lines() {
        if let Some(heading) = line.strip_prefix("## ") {
            section = match heading.split('`').nth(1) {
                Some(name) => name.trim_matches(|c| c == '[' || c == ']').to_string(),
                None => "top".to_string(),
            };
            sections.entry(section.clone()).or_default();
            in_obstacle = false;
        } else if line.trim() == "[[arena.obstacles]]" {
            in_obstacle = true;
            sections.entry(section.clone()).or_default().insert("obstacles".into());
        } else if in_obstacle && line.starts_with("```") {
            in_obstacle = false;
        } else if in_obstacle {
            if let Some((key, _)) = line.split_once('=') {
                sections.entry("arena.obstacles".into()).or_default().insert(key.trim().to_string());
            }
        } else if let Some(cell) = line.strip_prefix("| ").and_then(|rest| rest.split(" |").next()) {
            let keys: Vec<&str> = cell.split(", ").filter_map(|k| k.strip_prefix('`')?.strip_suffix('`')).collect();
            if keys.len() == cell.split(", ").count() {
                sections.entry(section.clone()).or_default().extend(keys.into_iter().map(str::to_string));
            }
        }
    }
    sections
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use super::super::RawScenario;
    use super::super::arena::{RawArena, RawObstacle};
    use super::super::controller::RawController;
    use super::super::episode::RawEpisode;
    use super::super::learner::RawLearner;
    use super::super::physics::RawPhysics;
    use super::super::restart::RawRestart;
    use super::super::reward::RawReward;
    use super::super::run::RawRun;
    use super::super::scale::RawScale;
    use super::super::self_play::RawSelfPlay;
    use super::super::team::RawTeam;
    use super::{documented, keys_of};

    #[test]
    fn the_scenario_readme_documents_exactly_the_keys_the_parser_accepts() {
        let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/README.md")).unwrap();
        let docs = documented(&readme);
        let sections: BTreeSet<String> =
            docs.keys().filter(|s| !s.contains('.') && s.as_str() != "top").cloned().collect();
        let top: BTreeSet<String> = docs["top"].union(&sections).cloned().collect();
        let accepted = [
            ("top", keys_of::<RawScenario>()),
            ("physics", keys_of::<RawPhysics>()),
            ("arena", keys_of::<RawArena>()),
            ("arena.obstacles", keys_of::<RawObstacle>()),
            ("episode", keys_of::<RawEpisode>()),
            ("run", keys_of::<RawRun>()),
            ("scale", keys_of::<RawScale>()),
            ("restart", keys_of::<RawRestart>()),
            ("controller", keys_of::<RawController>()),
            ("team", keys_of::<RawTeam>()),
            ("learner", keys_of::<RawLearner>()),
            ("reward", keys_of::<RawReward>()),
            ("self_play", keys_of::<RawSelfPlay>()),
        ];
        for (section, keys) in accepted {
            let written = if section == "top" { top.clone() } else { docs.get(section).cloned().unwrap_or_default() };
            let undocumented: Vec<_> = keys.difference(&written).collect();
            let unknown: Vec<_> = written.difference(&keys).collect();
            assert!(
                undocumented.is_empty() && unknown.is_empty(),
                "[{section}]: accepted but not documented {undocumented:?}; documented but not accepted {unknown:?}"
            );
        }
    }

    #[test]
    fn the_readme_reader_finds_keys_in_tables_and_obstacle_examples_only() {
        let text = "## Top level\n| key | default |\n|---|---|\n| `a`, `b` | 1 |\n| not a key | 2 |\n\
                    ## `[arena]`\n| `count` | 1 |\n```toml\n[[arena.obstacles]]\nshape = \"box\"\n```\n| `x` and more | 3 |\n";
        let docs = documented(text);
        assert_eq!(docs["top"], BTreeSet::from(["a".to_string(), "b".to_string()]));
        assert_eq!(docs["arena"], BTreeSet::from(["count".to_string(), "obstacles".to_string()]));
        assert_eq!(docs["arena.obstacles"], BTreeSet::from(["shape".to_string()]));
    }
}
