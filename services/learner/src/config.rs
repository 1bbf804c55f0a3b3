//! The learner's own part of the scenario: `[learner] algorithm` by name, and the algorithm's
//! keys in `[learner.<algorithm>]` (`scenarios/README.md`). The scenario code carries both
//! through unread, so that a new algorithm is added here and in its documentation alone.

use std::path::Path;

use boidspe_shared::scenario::{AlgorithmKeys, ErrorKind, Learner, ScenarioError};
use serde::Deserialize;
use toml::Spanned;

/// The learning algorithm behind the [`crate::algorithm::Algorithm`] trait.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AlgorithmKind {
    Ddpg,
    Td3,
    /// Soft Actor-Critic (Haarnoja et al. 2018): twin critics, a squashed Gaussian actor and an
    /// entropy temperature tuned toward −action_dim; the policies run its mean.
    Sac,
}

impl AlgorithmKind {
    pub const ALL: [Self; 3] = [Self::Ddpg, Self::Td3, Self::Sac];

    /// The name `[learner] algorithm` gives it, which is also its table's, `[learner.<name>]`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ddpg => "ddpg",
            Self::Td3 => "td3",
            Self::Sac => "sac",
        }
    }

    fn named(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// `[learner.td3]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Td3Keys {
    /// Actor and target updates once every this many critic updates.
    pub policy_delay: u32,
    /// σ of the target policy's smoothing noise, and its clip.
    pub target_noise: f64,
    pub target_noise_clip: f64,
}

impl Default for Td3Keys {
    /// Fujimoto et al. 2018's values.
    fn default() -> Self {
        Self { policy_delay: 2, target_noise: 0.2, target_noise_clip: 0.5 }
    }
}

/// `[learner.td3]` as written.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawTd3Keys {
    policy_delay: Option<Spanned<u32>>,
    target_noise: Option<Spanned<f64>>,
    target_noise_clip: Option<Spanned<f64>>,
}

impl Td3Keys {
    fn read(table: &AlgorithmKeys) -> Result<Self, ScenarioError> {
        let raw: RawTd3Keys = table.read()?;
        let d = Self::default();
        Ok(Self {
            policy_delay: table.in_range("policy_delay", &raw.policy_delay, d.policy_delay, 1..=1_000)?,
            target_noise: table.in_range("target_noise", &raw.target_noise, d.target_noise, 0.0..=10.0)?,
            target_noise_clip: table.in_range(
                "target_noise_clip",
                &raw.target_noise_clip,
                d.target_noise_clip,
                0.0..=10.0,
            )?,
        })
    }
}

/// The table of an algorithm without keys of its own: any key in it is unknown.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct NoKeys {}

/// An algorithm with its own keys.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlgorithmConfig {
    Ddpg,
    Td3(Td3Keys),
    Sac,
}

impl AlgorithmConfig {
    /// `kind` with its keys at their defaults.
    pub fn defaults(kind: AlgorithmKind) -> Self {
        match kind {
            AlgorithmKind::Ddpg => Self::Ddpg,
            AlgorithmKind::Td3 => Self::Td3(Td3Keys::default()),
            AlgorithmKind::Sac => Self::Sac,
        }
    }

    /// The algorithm `learner` names, with its keys read from `[learner.<name>]` of `text`, the
    /// scenario `learner` was parsed from (the contents of `file`). An unknown algorithm, a
    /// table of another algorithm, or an unknown, mistyped or out-of-range key is an error
    /// naming the file, the line and the key.
    pub fn of(learner: &Learner, text: &str, file: &Path) -> Result<Self, ScenarioError> {
        let keys = AlgorithmKeys::of(text, file, &learner.algorithm)?;
        let Some(kind) = AlgorithmKind::named(&learner.algorithm) else {
            let known: Vec<_> = AlgorithmKind::ALL.iter().map(|k| k.name()).collect();
            return Err(keys.unknown_algorithm(&known));
        };
        if let Some(other) = learner.algorithm_tables.keys().find(|&name| *name != learner.algorithm) {
            let (kind, message) = match AlgorithmKind::named(other) {
                Some(_) => (
                    ErrorKind::Inconsistent,
                    format!("keys of {other}, but [learner] algorithm is {}", learner.algorithm),
                ),
                None => (ErrorKind::UnknownKey, format!("not an algorithm's table; the tables are {}", known_tables())),
            };
            return Err(AlgorithmKeys::of(text, file, other)?.error("", None, kind, message));
        }
        Ok(match kind {
            AlgorithmKind::Ddpg => keys.read::<NoKeys>().map(|_| Self::Ddpg)?,
            AlgorithmKind::Td3 => Self::Td3(Td3Keys::read(&keys)?),
            AlgorithmKind::Sac => keys.read::<NoKeys>().map(|_| Self::Sac)?,
        })
    }
}

/// The tables that `[learner]` may hold, for error messages.
fn known_tables() -> String {
    AlgorithmKind::ALL.iter().map(|k| format!("[learner.{}]", k.name())).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use boidspe_shared::scenario::Scenario;
    use boidspe_shared::scenario::documented::{documented, keys_of};

    fn config_of(learner: &str) -> Result<AlgorithmConfig, ScenarioError> {
        let text = format!(
            "[learner]\n{learner}\n[[team]]\nrole = \"pursuer\"\nbrain = \"actor\"\n[[team]]\nrole = \"evader\"\n"
        );
        let file = Path::new("keys.toml");
        let s = Scenario::parse(&text, file)?;
        AlgorithmConfig::of(&s.learner, &text, file)
    }

    #[test]
    fn td3_reads_its_own_table_and_the_others_take_none() {
        let td3 = config_of("algorithm = \"td3\"\n[learner.td3]\npolicy_delay = 3\ntarget_noise = 0.1").unwrap();
        assert_eq!(td3, AlgorithmConfig::Td3(Td3Keys { policy_delay: 3, target_noise: 0.1, target_noise_clip: 0.5 }));
        assert_eq!(config_of("algorithm = \"td3\"").unwrap(), AlgorithmConfig::defaults(AlgorithmKind::Td3));
        assert_eq!(config_of("").unwrap(), AlgorithmConfig::Ddpg);
        assert_eq!(config_of("algorithm = \"sac\"\n[learner.sac]").unwrap(), AlgorithmConfig::Sac);
    }

    #[test]
    fn a_wrong_algorithm_or_key_names_its_line_and_key() {
        let cases = [
            ("algorithm = \"ppo\"", 2, "learner.algorithm", ErrorKind::OutOfRange),
            (
                "algorithm = \"td3\"\n[learner.td3]\npolicy_delay = 0",
                4,
                "learner.td3.policy_delay",
                ErrorKind::OutOfRange,
            ),
            ("algorithm = \"td3\"\n[learner.td3]\ndelay = 2", 4, "learner.td3.delay", ErrorKind::UnknownKey),
            (
                "algorithm = \"td3\"\n[learner.td3]\ntarget_noise = \"x\"",
                4,
                "learner.td3.target_noise",
                ErrorKind::WrongType,
            ),
            ("algorithm = \"ddpg\"\n[learner.td3]\npolicy_delay = 2", 3, "learner.td3", ErrorKind::Inconsistent),
            ("[learner.ppo]\nclip = 0.2", 2, "learner.ppo", ErrorKind::UnknownKey),
            ("algorithm = \"sac\"\n[learner.sac]\nalpha = 0.2", 4, "learner.sac.alpha", ErrorKind::UnknownKey),
        ];
        for (learner, line, key, kind) in cases {
            let e = config_of(learner).expect_err(learner);
            assert_eq!((e.line, e.key.as_str(), e.kind), (line, key, kind), "{learner}: {e}");
        }
    }

    #[test]
    fn the_resolved_scenario_keeps_the_algorithm_table() {
        let text = "[learner]\nalgorithm = \"td3\"\n[learner.td3]\npolicy_delay = 4\n[[team]]\nrole = \"pursuer\"\nbrain = \"actor\"\n[[team]]\nrole = \"evader\"\n";
        let s = Scenario::parse(text, Path::new("a.toml")).unwrap();
        let resolved = s.to_toml();
        let again = Scenario::parse(&resolved, Path::new("resolved.toml")).unwrap();
        assert_eq!(again, s, "{resolved}");
        let keys = AlgorithmConfig::of(&again.learner, &resolved, Path::new("resolved.toml")).unwrap();
        assert_eq!(keys, AlgorithmConfig::Td3(Td3Keys { policy_delay: 4, ..Td3Keys::default() }), "{resolved}");
    }

    #[test]
    fn the_scenario_readme_documents_exactly_the_algorithm_keys() {
        let readme =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/README.md")).unwrap();
        let docs = documented(&readme);
        assert_eq!(docs.get("learner.td3"), Some(&keys_of::<RawTd3Keys>()), "scenarios/README.md, [learner.td3]");
    }
}
