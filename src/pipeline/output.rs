//! Writing run outputs atomically: a temp file in the same folder, then a rename, so that a
//! half-written file never carries a result's name.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::Path;

/// Write `bytes` to `path` through a temp file in the same folder and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w, _| Ok(w.write_all(bytes)?))
}

/// Write `path` through a temp file in the same folder and a rename, its content streamed by
/// `write` into a buffered writer; `write` also gets the folder (for scratch files beside the
/// result). Nothing carries `path`'s name unless `write` succeeded.
pub fn write_atomic_with<T>(
    path: &Path,
    write: impl FnOnce(&mut dyn Write, &Path) -> Result<T>,
) -> Result<T> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut tmp = tempfile::Builder::new()
        .prefix(".poretrap-")
        .suffix(".tmp")
        .tempfile_in(dir)
        .with_context(|| format!("creating a temp file in {}", dir.display()))?;
    let value = {
        let mut w = std::io::BufWriter::with_capacity(1 << 20, tmp.as_file_mut());
        let value = write(&mut w, dir).with_context(|| format!("writing {}", path.display()))?;
        w.flush()
            .with_context(|| format!("writing {}", path.display()))?;
        value
    };
    // Temp files are created 0600; results are ordinary files (0644 less the umask).
    use std::os::unix::fs::PermissionsExt;
    tmp.as_file()
        .set_permissions(std::fs::Permissions::from_mode(0o644))
        .and_then(|_| tmp.as_file().sync_data())
        .with_context(|| format!("writing {}", path.display()))?;
    crate::fault::reached(crate::fault::Point::Write);
    tmp.persist(path)
        .map_err(|e| e.error)
        .with_context(|| format!("renaming the temp file to {}", path.display()))?;
    Ok(value)
}

/// Serialize `value` as pretty JSON into `path`, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value).context("serialising JSON")?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}

/// Render `chart` as `dir/name.svg` and `dir/name.png`; `Ok(Err(why))` when it cannot be drawn
/// (no font, no finite points), an error when a file cannot be written.
pub fn write_plot(
    dir: &Path,
    name: &str,
    chart: &crate::post::plots::Chart,
) -> Result<std::result::Result<(), String>> {
    use crate::post::plots::{render_png, render_svg};
    match (render_svg(chart), render_png(chart)) {
        (Ok(svg), Ok(png)) => {
            write_atomic(&dir.join(format!("{name}.svg")), svg.as_bytes())?;
            write_atomic(&dir.join(format!("{name}.png")), &png)?;
            Ok(Ok(()))
        }
        (Err(e), _) | (_, Err(e)) => Ok(Err(e.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_leaves_only_the_final_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/results.json");
        write_atomic(&path, b"{}\n").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"{}\n");
        let names: Vec<_> = std::fs::read_dir(path.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names, vec!["results.json"]);
    }

    #[test]
    fn a_failed_streamed_write_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("flow_x.vti");
        let e = write_atomic_with(&path, |w, _| -> Result<()> {
            w.write_all(b"half")?;
            anyhow::bail!("the field ran out")
        })
        .unwrap_err();
        assert!(format!("{e:#}").contains("the field ran out"), "{e:#}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        let n = write_atomic_with(&path, |w, folder| {
            assert_eq!(folder, dir.path());
            w.write_all(b"whole")?;
            Ok(5)
        })
        .unwrap();
        assert_eq!((n, std::fs::read(&path).unwrap()), (5, b"whole".to_vec()));
    }
}
