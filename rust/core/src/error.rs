//! Errors of the core: bad input names its field; a failing run names its step.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub enum CoreError {
    /// An input that can never be valid (maps to Python's ValueError).
    InvalidInput { field: &'static str, message: String },
    /// Dynamics or relaxation became unstable (maps to granstab.SimulationError).
    Unstable { step: u64, message: String },
    /// A matrix to factorize or solve with is singular, structurally or
    /// numerically (maps to granstab.SingularMatrixError).
    Singular { message: String },
}

impl CoreError {
    pub fn invalid(field: &'static str, message: impl Into<String>) -> Self {
        CoreError::InvalidInput {
            field,
            message: message.into(),
        }
    }

    pub fn singular(message: impl Into<String>) -> Self {
        CoreError::Singular {
            message: message.into(),
        }
    }
}

impl fmt::Display for CoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CoreError::InvalidInput { field, message } => write!(f, "{field}: {message}"),
            CoreError::Unstable { step, message } => write!(f, "unstable at step {step}: {message}"),
            CoreError::Singular { message } => write!(f, "matrix: {message}"),
        }
    }
}

impl std::error::Error for CoreError {}

pub type Result<T> = std::result::Result<T, CoreError>;
