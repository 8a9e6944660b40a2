//! What can stop the plant, each with a message that says why.

use std::fmt;

/// An error of the plant or its loop.
#[derive(Debug, Clone, PartialEq)]
pub enum SilError {
    /// The MuJoCo library cannot be opened or lacks a function.
    Library {
        /// The library file.
        path: String,
        /// What went wrong.
        reason: String,
    },
    /// The loaded library is not the version the bindings were generated for.
    Version {
        /// The library file.
        path: String,
        /// Its mj_version().
        library: i32,
        /// mjVERSION_HEADER of the bindings.
        headers: u32,
    },
    /// The model lacks an element the plant needs (kind, name).
    Model(String),
    /// A value handed to the plant is out of range.
    Value(String),
    /// The controller failed (its own message).
    Controller(String),
    /// A random stream gave a block of the wrong shape or failed.
    Random(String),
}

fn version_text(v: i64) -> String {
    format!("{}.{}.{}", v / 1_000_000, v / 1000 % 1000, v % 1000)
}

impl fmt::Display for SilError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SilError::Library { path, reason } => write!(f, "cannot use the MuJoCo library {path}: {reason}"),
            SilError::Version { path, library, headers } => write!(
                f,
                "the MuJoCo library {path} is version {} ({library}), but the plant's bindings \
                 (rust/sil/src/mujoco_sys.rs) were generated from the headers of MuJoCo {} ({headers}): \
                 install that mujoco version or regenerate them with `bash scripts/gen_mujoco_bindings.sh`",
                version_text(i64::from(*library)),
                version_text(i64::from(*headers))
            ),
            SilError::Model(m) | SilError::Value(m) | SilError::Controller(m) | SilError::Random(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for SilError {}
