//! Manifests: the YAML files that describe a run. The only module that knows YAML.
//!
//! `from_path` reads a file and hands its text to the pure `from_reader`/`from_str`; the parsed
//! [`Manifest`] keeps what the user wrote with every default filled (written back as
//! `plan.yaml`), and [`validate`] turns it into the pipeline's [`Plan`].

pub mod bounds;
pub mod error;
pub mod overrides;
pub mod parse;
pub mod quantity;
pub mod raw;
pub mod raw_hpc;
pub mod raw_output;
pub mod raw_particles;
pub mod raw_post;
pub mod validate;
pub mod validate_hpc;
pub mod validate_particles;
pub mod validate_post;

pub use error::ManifestError;
pub use raw::Manifest;

use crate::pipeline::plan::Plan;
use std::io::Read;
use std::path::Path;

/// A manifest and the plan made from it.
#[derive(Clone, Debug)]
pub struct Loaded {
    pub manifest: Manifest,
    pub plan: Plan,
}

/// Largest manifest read, bytes: a manifest is a few kilobytes of YAML, and a file far larger
/// (or a device such as /dev/zero given by mistake) is refused before it fills the memory.
pub const MAX_MANIFEST_BYTES: u64 = 1 << 20;

/// Parse and validate manifest text; `file` names it in messages and anchors relative paths.
/// A leading UTF-8 byte-order mark (as some Windows editors write) is skipped.
pub fn from_str(text: &str, file: &Path) -> Result<Loaded, ManifestError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let manifest = parse::parse_manifest(text, file)?;
    let plan = validate::validate(&manifest, file)?;
    Ok(Loaded { manifest, plan })
}

/// Parse and validate a manifest from any reader (at most [`MAX_MANIFEST_BYTES`] are read).
pub fn from_reader(reader: impl Read, file: &Path) -> Result<Loaded, ManifestError> {
    let mut text = String::new();
    reader
        .take(MAX_MANIFEST_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(|source| ManifestError::Read {
            file: file.to_path_buf(),
            source,
        })?;
    if text.len() as u64 > MAX_MANIFEST_BYTES {
        return Err(ManifestError::invalid(
            file,
            "the manifest is larger than 1 MiB, and a manifest is a few kilobytes of YAML: is \
             this the manifest?",
        ));
    }
    from_str(&text, file)
}

/// Read, parse and validate a manifest file.
pub fn from_path(file: &Path) -> Result<Loaded, ManifestError> {
    let reader = std::fs::File::open(file).map_err(|source| ManifestError::Read {
        file: file.to_path_buf(),
        source,
    })?;
    from_reader(reader, file)
}

/// Read a manifest for a run: the loaded plan and the run's plan.yaml text, whose image path
/// is made absolute so that plan.yaml reruns from anywhere.
pub fn from_path_for_run(file: &Path) -> Result<(Loaded, String), ManifestError> {
    Ok(for_run(from_path(file)?))
}

/// A loaded manifest made ready to run: the image path absolute (so plan.yaml reruns from any
/// folder), and plan.yaml's text.
pub fn for_run(mut loaded: Loaded) -> (Loaded, String) {
    let image = loaded
        .plan
        .image
        .path
        .canonicalize()
        .unwrap_or_else(|_| loaded.plan.image.path.clone());
    loaded.manifest.image.path = image.display().to_string();
    let yaml = to_yaml(&loaded.manifest);
    (loaded, yaml)
}

/// The manifest with every default filled, as YAML (what `plan.yaml` holds).
pub fn to_yaml(manifest: &Manifest) -> String {
    let body =
        serde_yaml::to_string(manifest).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"));
    format!(
        "# Resolved poretrap manifest: every default filled in. Rerunning it reproduces the run.\n{body}"
    )
}

/// JSON Schema of the manifest, for editors.
pub fn json_schema() -> String {
    let schema = schemars::schema_for!(Manifest);
    serde_json::to_string_pretty(&schema).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "version: 1\nname: t\nimage:\n  path: pack.mhd\n  pore_label: 0\n\
                           flow:\n  axis: x\n  pressure_drop: 1 Pa\n";

    #[test]
    fn a_byte_order_mark_is_skipped() {
        let plain = from_str(MINIMAL, Path::new("m.yaml")).unwrap();
        let bom = format!("\u{feff}{MINIMAL}");
        let marked = from_reader(bom.as_bytes(), Path::new("m.yaml")).unwrap();
        assert_eq!(to_yaml(&plain.manifest), to_yaml(&marked.manifest));
    }

    #[test]
    fn an_endless_or_huge_input_is_refused_after_a_mebibyte() {
        // /dev/zero's like: an endless reader, refused after reading 1 MiB + 1 bytes
        let endless = std::io::repeat(b' ');
        let e = from_reader(endless, Path::new("/dev/zero")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "/dev/zero: the manifest is larger than 1 MiB, and a manifest is a few kilobytes of \
             YAML: is this the manifest?"
        );
        // a manifest padded with a comment to exactly the limit is still read
        let mut padded = MINIMAL.to_string();
        padded.push('#');
        while (padded.len() as u64) < MAX_MANIFEST_BYTES - 1 {
            padded.push('x');
        }
        padded.push('\n');
        assert_eq!(padded.len() as u64, MAX_MANIFEST_BYTES);
        assert!(from_reader(padded.as_bytes(), Path::new("m.yaml")).is_ok());
    }
}
