//! Manifests: the YAML files that describe a run. The only module that knows YAML.
//!
//! `from_path` reads a file and hands its text to the pure `from_reader`/`from_str`; the parsed
//! [`Manifest`] keeps what the user wrote with every default filled (written back as
//! `plan.yaml`), and [`validate`] turns it into the pipeline's [`Plan`].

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

/// Parse and validate manifest text; `file` names it in messages and anchors relative paths.
pub fn from_str(text: &str, file: &Path) -> Result<Loaded, ManifestError> {
    let manifest = parse::parse_manifest(text, file)?;
    let plan = validate::validate(&manifest, file)?;
    Ok(Loaded { manifest, plan })
}

/// Parse and validate a manifest from any reader.
pub fn from_reader(mut reader: impl Read, file: &Path) -> Result<Loaded, ManifestError> {
    let mut text = String::new();
    reader
        .read_to_string(&mut text)
        .map_err(|source| ManifestError::Read {
            file: file.to_path_buf(),
            source,
        })?;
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
