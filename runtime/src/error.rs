//! The error an operator returns while it runs.

use std::fmt;

/// An error raised by an operator while it runs. The runtime adds the node id.
#[derive(Debug, Clone)]
pub struct OpError {
    pub message: String,
}

impl OpError {
    pub fn new(message: impl Into<String>) -> Self {
        OpError {
            message: message.into(),
        }
    }
}

impl fmt::Display for OpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for OpError {}

impl From<std::io::Error> for OpError {
    fn from(e: std::io::Error) -> Self {
        OpError::new(e.to_string())
    }
}

impl From<String> for OpError {
    fn from(e: String) -> Self {
        OpError::new(e)
    }
}

impl From<&str> for OpError {
    fn from(e: &str) -> Self {
        OpError::new(e)
    }
}
