//! The configuration's error (which key, what value, what was expected) and the range check
//! the sections share, so every message has the same form.

use std::fmt;

/// A configuration error: which key, what value, what was expected.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    pub key: String,
    pub value: String,
    pub expected: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "config key `{}` = {}: expected {}",
            self.key, self.value, self.expected
        )
    }
}
impl std::error::Error for ConfigError {}

pub(crate) fn err(key: &str, value: impl fmt::Display, expected: impl Into<String>) -> ConfigError {
    ConfigError {
        key: key.into(),
        value: value.to_string(),
        expected: expected.into(),
    }
}

/// `v` finite and in [lo, hi] (or (lo, hi] when `lo_open`), else the error naming the interval.
pub(crate) fn in_range(key: &str, v: f64, lo: f64, hi: f64, lo_open: bool, unit: &str) -> Result<(), ConfigError> {
    let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
    if ok {
        Ok(())
    } else {
        Err(err(
            key,
            v,
            format!("a number in {}{lo}, {hi}] {unit}", if lo_open { "(" } else { "[" }),
        ))
    }
}
