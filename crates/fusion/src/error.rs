/// Bad fusion input: a malformed odometry file, an invalid parameter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FusionError {
    /// A malformed line of an odometry file.
    #[error("{source_name}:{line}: {message}")]
    Parse {
        /// The file.
        source_name: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// An odometry log that cannot serve the frames.
    #[error("{source_name}: {message}")]
    Log {
        /// The file.
        source_name: String,
        /// What is wrong.
        message: String,
    },
    /// A parameter out of its range.
    #[error("odometry.{key}: {message}")]
    Invalid {
        /// The key, e.g. `distance_noise`.
        key: &'static str,
        /// Why.
        message: String,
    },
    /// Inputs that do not fit together.
    #[error("{0}")]
    Mismatch(String),
}
