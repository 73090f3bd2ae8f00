//! Manifest errors: always the file, the key path, and what was expected.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    #[error("{}: cannot read the manifest: {source}", file.display())]
    Read {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// `message` starts with the key path when there is one ("image.voxel_size: ...").
    #[error("{}: {message}", file.display())]
    Invalid { file: PathBuf, message: String },
}

impl ManifestError {
    pub fn invalid(file: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        ManifestError::Invalid {
            file: file.into(),
            message: message.into(),
        }
    }
}
