//! `--set key=value` on a manifest: a dotted key path (`particles.diameter`, `flow.axis`) and a
//! value written as in YAML ("12 um", "y", "0.5"), checked exactly as if it had been in the file.

use super::error::ManifestError;
use super::raw::Manifest;
use super::{to_yaml, validate, Loaded};
use crate::pipeline::export::Variant;
use serde_yaml::{Mapping, Value};
use std::path::Path;

/// `manifest` with `value` at `key`; errors name the file, the `--set` and the key.
pub fn apply(
    manifest: &Manifest,
    key: &str,
    value: &str,
    file: &Path,
) -> Result<Manifest, ManifestError> {
    let bad = |m: String| ManifestError::invalid(file, format!("--set {key}={value}: {m}"));
    if key == "version" {
        return Err(bad(format!(
            "the manifest format version is not a setting (this poretrap reads version {}); remove the --set",
            super::raw::MANIFEST_VERSION
        )));
    }
    let mut root = serde_yaml::to_value(manifest).map_err(|e| bad(e.to_string()))?;
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(bad(
            "expected a dotted key path such as particles.diameter".into()
        ));
    }
    let mut node = &mut root;
    for (depth, part) in parts.iter().enumerate() {
        let here = parts[..depth].join(".");
        let Value::Mapping(map) = node else {
            return Err(bad(format!("{here} is a value, not a section with keys")));
        };
        let k = Value::String(part.to_string());
        if depth + 1 == parts.len() {
            let v: Value =
                serde_yaml::from_str(value).map_err(|e| bad(format!("not a YAML value: {e}")))?;
            map.insert(k, v);
            break;
        }
        node = map
            .entry(k)
            .or_insert_with(|| Value::Mapping(Mapping::new()));
    }
    serde_path_to_error::deserialize(root).map_err(|e| {
        let inner = e.inner().to_string();
        let path = e.path().to_string();
        if path == "." || path.is_empty() {
            bad(inner)
        } else {
            bad(format!("{path}: {inner}"))
        }
    })
}

/// One variant per combination of `sets` (key, values), the last key varying fastest; each
/// validated as a whole. The plan resolves paths from `file` (the original image); the YAML
/// (the variant's plan.yaml) names the image as `image/<file name>` inside the variant folder.
pub fn variants(
    loaded: &Loaded,
    file: &Path,
    sets: &[(String, Vec<String>)],
) -> Result<Vec<Variant>, ManifestError> {
    let combos = crate::hpc::sweep::product(sets);
    let mut out = Vec::with_capacity(combos.len());
    for (index, values) in combos.into_iter().enumerate() {
        let mut m = loaded.manifest.clone();
        for (key, value) in &values {
            m = apply(&m, key, value, file)?;
        }
        let plan = validate::validate(&m, file).map_err(|e| match e {
            ManifestError::Invalid { file, message } if !values.is_empty() => {
                let set: Vec<String> = values.iter().map(|(k, v)| format!("{k}={v}")).collect();
                ManifestError::Invalid {
                    file,
                    message: format!("variant {index} ({}): {message}", set.join(", ")),
                }
            }
            other => other,
        })?;
        let name = plan
            .image
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "image".into());
        m.image.path = format!("image/{name}");
        out.push(Variant {
            index,
            values,
            plan,
            plan_yaml: to_yaml(&m),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const M: &str = "version: 1\nname: t\nimage: { path: a.mhd }\nflow: { axis: x }\n";

    fn manifest() -> Manifest {
        super::super::parse::parse_manifest(M, Path::new("m.yaml")).unwrap()
    }

    #[test]
    fn a_set_value_is_checked_like_the_file() {
        let m = apply(&manifest(), "flow.axis", "z", Path::new("m.yaml")).unwrap();
        assert_eq!(m.flow.axis, super::super::raw::AxisChoice::Z);
        let m = apply(
            &manifest(),
            "flow.pressure_drop",
            "2 Pa",
            Path::new("m.yaml"),
        )
        .unwrap();
        assert_eq!(m.flow.pressure_drop.si, 2.0);
        assert_eq!(
            apply(&manifest(), "flow.axis", "w", Path::new("m.yaml"))
                .unwrap_err()
                .to_string(),
            "m.yaml: --set flow.axis=w: flow.axis: unknown variant `w`, expected one of `x`, `y`, `z`, `all`"
        );
        assert_eq!(
            apply(&manifest(), "flow.pressure_drop", "2", Path::new("m.yaml"))
                .unwrap_err()
                .to_string(),
            "m.yaml: --set flow.pressure_drop=2: flow.pressure_drop: expected a pressure such as '1 Pa', got '2'"
        );
        // plan.yaml must stay a manifest `check` reads: the format version is not a setting
        assert_eq!(
            apply(&manifest(), "version", "2", Path::new("m.yaml"))
                .unwrap_err()
                .to_string(),
            "m.yaml: --set version=2: the manifest format version is not a setting (this poretrap reads version 1); remove the --set"
        );
        let e = apply(&manifest(), "flow.axes", "x", Path::new("m.yaml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(
                "m.yaml: --set flow.axes=x: flow.axes: unknown field `axes`, expected one of `solver`, `axis`"
            ),
            "{e}"
        );
        assert_eq!(
            apply(&manifest(), "name.first", "x", Path::new("m.yaml"))
                .unwrap_err()
                .to_string(),
            "m.yaml: --set name.first=x: name is a value, not a section with keys"
        );
    }
}
