//! `[learner.<algorithm>]`: the keys of one learning algorithm, in a table of its own that the
//! scenario code carries through unread. The crate that implements the algorithm defines and
//! checks them ([`AlgorithmKeys`]), so that adding an algorithm touches that crate and its
//! documentation, not this one.

use std::collections::BTreeMap;
use std::fmt;
use std::ops::{Range, RangeInclusive};
use std::path::Path;

use serde::Deserialize;
use serde::de::DeserializeOwned;
use toml::Spanned;
use toml::de::{DeTable, DeValue, Deserializer, ValueDeserializer};

use super::error::{ErrorKind, ScenarioError};
use super::source::{Source, in_range};

/// The tables under `[learner]` (`[learner.<name>]`), taken out of `document` so that the rest
/// deserialises as the scenario code knows it; each kept as written, to be serialised back
/// with the resolved scenario.
pub(super) fn take_algorithm_tables(
    source: &Source,
    document: &mut DeTable,
) -> Result<BTreeMap<String, toml::Table>, ScenarioError> {
    let Some(learner) = document.get_mut("learner") else { return Ok(BTreeMap::new()) };
    let DeValue::Table(learner) = learner.get_mut() else { return Ok(BTreeMap::new()) };
    let (tables, keys): (Vec<_>, Vec<_>) =
        std::mem::take(learner).into_iter().partition(|(_, v)| v.get_ref().is_table());
    *learner = keys.into_iter().collect();
    tables
        .into_iter()
        .map(|(name, value)| {
            let table = toml::Table::deserialize(ValueDeserializer::from(value)).map_err(|e| source.toml_error(&e))?;
            Ok((name.into_inner().into_owned(), table))
        })
        .collect()
}

/// The keys of `[learner.<name>]` of a scenario's text, for the crate that implements the
/// algorithm `name` to read into its own type, every error naming the file, the line and the key.
pub struct AlgorithmKeys<'a> {
    source: Source<'a>,
    name: String,
    table: Option<Spanned<DeTable<'a>>>,
    /// Where `[learner] algorithm` stands, if the file sets it.
    algorithm: Option<Range<usize>>,
}

impl<'a> AlgorithmKeys<'a> {
    /// `[learner.<name>]` of `text`, the contents of `file` (which only labels errors); absent,
    /// every key takes its default.
    pub fn of(text: &'a str, file: &'a Path, name: &str) -> Result<Self, ScenarioError> {
        let source = Source { text, file };
        let document = DeTable::parse(text).map_err(|e| source.toml_error(&e))?;
        let mut learner = match document.into_inner().remove("learner").map(Spanned::into_inner) {
            Some(DeValue::Table(learner)) => learner,
            _ => DeTable::new(),
        };
        let algorithm = learner.get("algorithm").map(Spanned::span);
        let table = learner.remove(name).and_then(|value| {
            let span = value.span();
            match value.into_inner() {
                DeValue::Table(table) => Some(Spanned::new(span, table)),
                _ => None,
            }
        });
        Ok(Self { source, name: name.to_string(), table, algorithm })
    }

    /// The table's keys as `T` (a `Deserialize` with `deny_unknown_fields`, its fields
    /// `Option<Spanned<_>>`): an unknown key or a wrong type is an error at its line.
    pub fn read<T: DeserializeOwned + Default>(&self) -> Result<T, ScenarioError> {
        match &self.table {
            None => Ok(T::default()),
            Some(table) => T::deserialize(Deserializer::from(table.clone())).map_err(|e| self.source.toml_error(&e)),
        }
    }

    /// `value` of the table's `key`, or `default` where the file does not set it, checked against `range`.
    pub fn in_range<T: PartialOrd + Copy + fmt::Display>(
        &self,
        key: &str,
        value: &Option<Spanned<T>>,
        default: T,
        range: RangeInclusive<T>,
    ) -> Result<T, ScenarioError> {
        value.as_ref().map_or(Ok(default), |v| in_range(&self.source, &self.key(key), v, range))
    }

    /// An error about the table's `key` (the table itself where `key` is empty), at `span` if
    /// known, else at the table's header.
    pub fn error(&self, key: &str, span: Option<Range<usize>>, kind: ErrorKind, message: String) -> ScenarioError {
        self.source.error(span.or_else(|| self.table.as_ref().map(Spanned::span)), &self.key(key), kind, message)
    }

    /// `[learner] algorithm` names none of `known`.
    pub fn unknown_algorithm(&self, known: &[&str]) -> ScenarioError {
        self.source.error(
            self.algorithm.clone(),
            "learner.algorithm",
            ErrorKind::OutOfRange,
            format!("unknown algorithm `{}`; the built-in learner has {}", self.name, known.join(", ")),
        )
    }

    fn key(&self, key: &str) -> String {
        if key.is_empty() { format!("learner.{}", self.name) } else { format!("learner.{}.{key}", self.name) }
    }
}
