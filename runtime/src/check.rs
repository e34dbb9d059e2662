//! Configuration checks the operators share. Each names the parameter it checks, so the graph
//! diagnostic points at that key's line and column and says the allowed range.
//!
//! ```
//! use sonarflow_runtime::check;
//! # fn build(p: f64, n: usize) -> Result<(), check::ConfigError> {
//! check::in_range("p", p, 0.0, 1.0)?;
//! check::at_least("bins", n, 1)?;
//! # Ok(()) }
//! ```

use std::fmt;

/// A parameter the operator refused: which key (dotted for nested tables: `origin.lat_deg`)
/// and why. A key of `None` refuses the node as a whole (an input file that cannot be read
/// names its `path` key instead).
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError {
    pub key: Option<String>,
    pub message: String,
}

impl ConfigError {
    /// `key` is refused: `message` says why (and what is allowed).
    pub fn key(key: impl Into<String>, message: impl Into<String>) -> Self {
        ConfigError {
            key: Some(key.into()),
            message: message.into(),
        }
    }

    /// The parameters together are refused (no one key is at fault).
    pub fn node(message: impl Into<String>) -> Self {
        ConfigError {
            key: None,
            message: message.into(),
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.key {
            Some(k) => write!(f, "`{k}`: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

impl std::error::Error for ConfigError {}

/// A finite number.
pub fn finite(key: &str, x: f64) -> Result<(), ConfigError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::key(
            key,
            format!("must be a finite number, got {x}"),
        ))
    }
}

/// A positive, finite number (lengths, rates, periods).
pub fn positive(key: &str, x: f64) -> Result<(), ConfigError> {
    if x > 0.0 && x.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::key(
            key,
            format!("must be positive and finite, got {x}"),
        ))
    }
}

/// Zero or a positive, finite number.
pub fn non_negative(key: &str, x: f64) -> Result<(), ConfigError> {
    if x >= 0.0 && x.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::key(
            key,
            format!("must be zero or positive and finite, got {x}"),
        ))
    }
}

/// `lo <= x <= hi`.
pub fn in_range(key: &str, x: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if x >= lo && x <= hi {
        Ok(())
    } else {
        Err(ConfigError::key(
            key,
            format!("must lie in [{lo}, {hi}], got {x}"),
        ))
    }
}

/// `lo < x < hi` (angles that must not reach their limits).
pub fn in_open_range(key: &str, x: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if x > lo && x < hi {
        Ok(())
    } else {
        Err(ConfigError::key(
            key,
            format!("must lie in ({lo}, {hi}), got {x}"),
        ))
    }
}

/// `lo < x <= hi`.
pub fn in_left_open_range(key: &str, x: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if x > lo && x <= hi {
        Ok(())
    } else {
        Err(ConfigError::key(
            key,
            format!("must lie in ({lo}, {hi}], got {x}"),
        ))
    }
}

/// `x` (parameter `key`) must not exceed `limit` (parameter `limit_key`).
pub fn not_above(key: &str, x: f64, limit_key: &str, limit: f64) -> Result<(), ConfigError> {
    if x <= limit {
        Ok(())
    } else {
        Err(ConfigError::key(
            key,
            format!("must not exceed `{limit_key}` ({limit}), got {x}"),
        ))
    }
}

/// A count of at least `min`.
pub fn at_least<N: PartialOrd + fmt::Display>(key: &str, n: N, min: N) -> Result<(), ConfigError> {
    if n >= min {
        Ok(())
    } else {
        Err(ConfigError::key(
            key,
            format!("must be at least {min}, got {n}"),
        ))
    }
}

/// A count within `[min, max]`.
pub fn count_in<N: PartialOrd + fmt::Display>(
    key: &str,
    n: N,
    min: N,
    max: N,
) -> Result<(), ConfigError> {
    if n >= min && n <= max {
        Ok(())
    } else {
        Err(ConfigError::key(
            key,
            format!("must lie in [{min}, {max}], got {n}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_check_names_its_key_and_the_range() {
        assert!(positive("gate_m", 1.0).is_ok());
        let e = positive("gate_m", f64::NAN).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("gate_m"));
        assert_eq!(
            e.to_string(),
            "`gate_m`: must be positive and finite, got NaN"
        );
        assert!(non_negative("x", 0.0).is_ok() && non_negative("x", -1.0).is_err());
        assert!(finite("x", f64::INFINITY).is_err());
        assert!(in_range("p", 1.0, 0.0, 1.0).is_ok());
        assert_eq!(
            in_open_range("a", 180.0, 0.0, 180.0).unwrap_err().message,
            "must lie in (0, 180), got 180"
        );
        assert!(in_left_open_range("p", 0.0, 0.0, 1.0).is_err());
        assert!(in_left_open_range("p", 1.0, 0.0, 1.0).is_ok());
        assert!(at_least("k", 0usize, 1).is_err() && at_least("k", 1usize, 1).is_ok());
        assert!(count_in("n", 5u32, 1, 4).is_err());
        assert_eq!(ConfigError::node("x").to_string(), "x");
        assert!(not_above("lo", 1.0, "hi", 1.0).is_ok());
        assert_eq!(
            not_above("lo", 2.0, "hi", 1.0).unwrap_err().to_string(),
            "`lo`: must not exceed `hi` (1), got 2"
        );
    }
}
