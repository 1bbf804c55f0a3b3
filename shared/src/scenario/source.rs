//! The file being validated: where each value stood, and the checks every section shares.

use std::fmt;
use std::ops::Range;
use std::path::Path;

use toml::Spanned;

use super::error::{ErrorKind, ScenarioError};

pub(super) type S<T> = Spanned<T>;

pub(super) struct Source<'a> {
    pub(super) text: &'a str,
    pub(super) file: &'a Path,
}

impl Source<'_> {
    pub(super) fn line_of(&self, offset: usize) -> usize {
        self.text[..offset.min(self.text.len())].bytes().filter(|&b| b == b'\n').count() + 1
    }

    pub(super) fn error(
        &self,
        span: Option<Range<usize>>,
        key: &str,
        kind: ErrorKind,
        message: String,
    ) -> ScenarioError {
        ScenarioError {
            file: self.file.into(),
            line: span.map_or(0, |s| self.line_of(s.start)),
            key: key.into(),
            kind,
            message,
        }
    }

    /// A deserialisation error, classified, with the key read off the line it points at.
    pub(super) fn toml_error(&self, e: &toml::de::Error) -> ScenarioError {
        let message = e.message().trim().to_string();
        let kind = if message.starts_with("unknown field") {
            ErrorKind::UnknownKey
        } else if message.starts_with("missing field") {
            ErrorKind::MissingKey
        } else if message.starts_with("invalid type") || message.starts_with("invalid length") {
            ErrorKind::WrongType
        } else if message.starts_with("invalid value") || message.starts_with("unknown variant") {
            ErrorKind::OutOfRange
        } else {
            ErrorKind::Syntax
        };
        let span = e.span();
        let key = span.clone().map(|s| self.key_at(s.start, &message)).unwrap_or_default();
        self.error(span, &key, kind, message)
    }

    /// The dotted key of the line holding `offset`: the last table header above it, then the key
    /// on the line itself (or the unknown/missing field the message names).
    pub(super) fn key_at(&self, offset: usize, message: &str) -> String {
        let line_start = self.text[..offset.min(self.text.len())].rfind('\n').map_or(0, |i| i + 1);
        let line = self.text[line_start..].lines().next().unwrap_or_default().trim();
        let before = &self.text[..line_start];
        let table = before.lines().rev().map(str::trim).find(|l| l.starts_with('[')).map(|header| {
            let name = header.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            if header.starts_with("[[") {
                // The n-th table of an array: `team[n]`.
                let index = before.lines().filter(|l| l.trim() == header).count() - 1;
                format!("{name}[{index}]")
            } else {
                name
            }
        });
        let named = message.split('`').nth(1).filter(|_| message.contains("field `"));
        let on_line = line.split_once('=').map(|(k, _)| k.trim().to_string()).filter(|k| !k.starts_with('['));
        let own = named.map(str::to_string).or(on_line);
        // An error on a table header is about that table itself (an unknown section, say).
        if let Some(header) =
            line.strip_prefix('[').map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string())
        {
            return header;
        }
        match (table, own) {
            (Some(t), Some(k)) => format!("{t}.{k}"),
            (Some(t), None) => t,
            (None, Some(k)) => k,
            (None, None) => String::new(),
        }
    }
}

/// Checks a spanned number against a range.
pub(super) fn in_range<T: PartialOrd + Copy + fmt::Display>(
    source: &Source,
    key: &str,
    value: &S<T>,
    range: std::ops::RangeInclusive<T>,
) -> Result<T, ScenarioError> {
    let v = *value.get_ref();
    if range.contains(&v) {
        Ok(v)
    } else {
        Err(source.error(
            Some(value.span()),
            key,
            ErrorKind::OutOfRange,
            format!("{v} is outside [{}, {}]", range.start(), range.end()),
        ))
    }
}

pub(super) fn finite3(source: &Source, key: &str, value: &S<[f64; 3]>) -> Result<[f64; 3], ScenarioError> {
    let v = *value.get_ref();
    if v.iter().all(|c| c.is_finite()) {
        Ok(v)
    } else {
        Err(source.error(Some(value.span()), key, ErrorKind::OutOfRange, format!("{v:?} has a non-finite component")))
    }
}

pub(super) fn positive(source: &Source, key: &str, value: &S<f64>) -> Result<f64, ScenarioError> {
    let v = *value.get_ref();
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(source.error(
            Some(value.span()),
            key,
            ErrorKind::OutOfRange,
            format!("{v} must be a positive finite number"),
        ))
    }
}

pub(super) fn below(source: &Source, key: &str, min: &[f64; 3], max: &S<[f64; 3]>) -> Result<(), ScenarioError> {
    if min.iter().zip(max.get_ref()).all(|(a, b)| a < b) {
        Ok(())
    } else {
        Err(source.error(
            Some(max.span()),
            key,
            ErrorKind::Inconsistent,
            format!("{:?} must exceed the minimum {min:?} on every axis", max.get_ref()),
        ))
    }
}

pub(super) fn opt<T: Copy>(v: &Option<S<T>>, default: T) -> T {
    v.as_ref().map_or(default, |s| *s.get_ref())
}

/// A replacement program's command line, `["program", "arg", …]`: empty when absent, refused
/// when it names no program.
pub(super) fn command(
    source: &Source,
    key: &str,
    value: &Option<S<Vec<String>>>,
) -> Result<Vec<String>, ScenarioError> {
    match value {
        Some(c) if c.get_ref().first().is_none_or(|program| program.is_empty()) => {
            Err(source.error(Some(c.span()), key, ErrorKind::OutOfRange, "the command needs a program".into()))
        }
        Some(c) => Ok(c.get_ref().clone()),
        None => Ok(Vec::new()),
    }
}
