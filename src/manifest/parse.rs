//! From YAML text to a [`Manifest`]: version first, then typed fields with key paths in errors.

use super::error::ManifestError;
use super::raw::{Manifest, MANIFEST_VERSION};
use std::path::Path;

/// Parse manifest text. `file` names the source in messages.
pub fn parse_manifest(text: &str, file: &Path) -> Result<Manifest, ManifestError> {
    let value: serde_yaml::Value = serde_yaml::from_str(text)
        .map_err(|e| ManifestError::invalid(file, format!("not valid YAML: {e}")))?;
    check_version(&value, file)?;
    let deserializer = serde_yaml::Deserializer::from_str(text);
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        let inner = strip_yaml_path(&strip_location(&e.inner().to_string()), &path);
        let location = e
            .inner()
            .location()
            .map(|l| format!(" (line {}, column {})", l.line(), l.column()))
            .unwrap_or_default();
        let message = if path == "." || path.is_empty() {
            format!("{inner}{location}")
        } else {
            format!("{path}: {inner}{location}")
        };
        ManifestError::invalid(file, message)
    })
}

/// The version key is checked before anything else, so that a future format gets a clear
/// message rather than a list of unknown keys.
fn check_version(value: &serde_yaml::Value, file: &Path) -> Result<(), ManifestError> {
    let mapping = value.as_mapping().ok_or_else(|| {
        ManifestError::invalid(
            file,
            "expected a mapping of keys (version, name, image, ...) at the top level",
        )
    })?;
    match mapping.get("version") {
        None => Err(ManifestError::invalid(
            file,
            format!("version: missing; this poretrap reads manifests with `version: {MANIFEST_VERSION}`"),
        )),
        Some(v) if v.as_u64() == Some(MANIFEST_VERSION as u64) => Ok(()),
        Some(v) => Err(ManifestError::invalid(
            file,
            format!(
                "version: expected {MANIFEST_VERSION}, got {}; this poretrap reads manifest version {MANIFEST_VERSION}",
                serde_yaml::to_string(v).unwrap_or_default().trim()
            ),
        )),
    }
}

/// serde_yaml appends " at line L column C" to messages; we print the location our own way.
fn strip_location(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message.to_string(),
    }
}

/// serde_yaml starts some messages with its own (sometimes shorter) key path; ours is exact.
fn strip_yaml_path(message: &str, path: &str) -> String {
    let mut prefix = path;
    loop {
        if let Some(rest) = message.strip_prefix(&format!("{prefix}: ")) {
            return rest.to_string();
        }
        match prefix.rfind('.') {
            Some(i) => prefix = &prefix[..i],
            None => return message.to_string(),
        }
    }
}
