//! STL writers for a [`Surface`]: multi-solid ASCII (one `solid` per tag, the input gmsh
//! classifies) and binary (e.g. the wall-only surface LIGGGHTS reads as a mesh wall).
//!
//! Coordinates are the surface's voxel units times `scale`: `scale = surface.voxel_size` writes
//! metres, `scale = 1` voxel units (LIGGGHTS can scale on reading). Writers take any
//! `io::Write`; [`write_file`] is the path wrapper (temp file, then rename).

use std::io::{self, Write};
use std::path::Path;

use crate::mesh::surface::{triangle_normal, Surface, SurfaceTag};

/// ASCII STL with one `solid <name>` block per tag present (names from [`SurfaceTag::name`]),
/// in the order inlet, outlet, sides, grains.
pub fn write_ascii_solids<W: Write>(w: &mut W, surface: &Surface, scale: f64) -> io::Result<()> {
    for tag in SurfaceTag::ALL {
        if !surface.tags.contains(&tag) {
            continue;
        }
        let name = tag.name();
        writeln!(w, "solid {name}")?;
        for (t, _) in surface
            .triangles
            .iter()
            .zip(&surface.tags)
            .filter(|(_, &g)| g == tag)
        {
            let n = triangle_normal(&surface.vertices, t);
            writeln!(w, "  facet normal {:e} {:e} {:e}", n[0], n[1], n[2])?;
            writeln!(w, "    outer loop")?;
            for &v in t {
                let p = surface.vertices[v as usize];
                writeln!(
                    w,
                    "      vertex {:e} {:e} {:e}",
                    p[0] * scale,
                    p[1] * scale,
                    p[2] * scale
                )?;
            }
            writeln!(w, "    endloop")?;
            writeln!(w, "  endfacet")?;
        }
        writeln!(w, "endsolid {name}")?;
    }
    Ok(())
}

/// Binary STL of all triangles of `surface` (select the tags first with [`Surface::select`]).
/// `header` fills the 80-byte header (truncated, padded with spaces; it must not start with
/// "solid", which readers take for ASCII).
pub fn write_binary<W: Write>(
    w: &mut W,
    surface: &Surface,
    scale: f64,
    header: &str,
) -> io::Result<()> {
    let mut head = [b' '; 80];
    let text = if header.starts_with("solid") {
        format!("poretrap {header}")
    } else {
        header.to_string()
    };
    for (b, c) in head.iter_mut().zip(text.bytes()) {
        *b = c;
    }
    w.write_all(&head)?;
    let count = u32::try_from(surface.triangles.len())
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "too many triangles for STL"))?;
    w.write_all(&count.to_le_bytes())?;
    for t in &surface.triangles {
        let mut rec = Vec::with_capacity(50);
        for x in triangle_normal(&surface.vertices, t) {
            rec.extend_from_slice(&(x as f32).to_le_bytes());
        }
        for &v in t {
            for x in surface.vertices[v as usize] {
                rec.extend_from_slice(&((x * scale) as f32).to_le_bytes());
            }
        }
        rec.extend_from_slice(&0u16.to_le_bytes());
        w.write_all(&rec)?;
    }
    Ok(())
}

/// Writes `bytes` to `path` through a temp file in the same folder, then renames it.
pub fn write_file(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut tmp = tempfile::Builder::new()
        .prefix(".poretrap-")
        .suffix(".tmp")
        .tempfile_in(dir)?;
    tmp.write_all(bytes)?;
    use std::os::unix::fs::PermissionsExt;
    tmp.as_file()
        .set_permissions(std::fs::Permissions::from_mode(0o644))?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Axis;

    /// Two triangles of a unit square at z = 0 (outlet of a z-flow box of 1³) and one wall.
    fn tiny() -> Surface {
        Surface {
            vertices: vec![
                [0.0, 0.0, 1.0],
                [1.0, 0.0, 1.0],
                [1.0, 1.0, 1.0],
                [0.0, 1.0, 1.0],
                [0.5, 0.5, 0.5],
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3], [0, 4, 1]],
            tags: vec![SurfaceTag::Outlet, SurfaceTag::Outlet, SurfaceTag::Wall],
            dims: [1, 1, 1],
            voxel_size: 2e-6,
            axis: Axis::Z,
            dropped_shells: 0,
        }
    }

    #[test]
    fn ascii_has_one_solid_per_tag() {
        let mut out = Vec::new();
        write_ascii_solids(&mut out, &tiny(), 2e-6).unwrap();
        let text = String::from_utf8(out).unwrap();
        let solids: Vec<&str> = text.lines().filter(|l| l.starts_with("solid")).collect();
        assert_eq!(solids, vec!["solid outlet", "solid grains"]);
        assert_eq!(text.matches("facet normal").count(), 3);
        assert!(text.contains("  facet normal 0e0 0e0 1e0\n"));
        assert!(text.contains("      vertex 2e-6 2e-6 2e-6\n"));
        assert!(text.ends_with("endsolid grains\n"));
    }

    #[test]
    fn binary_layout() {
        let s = tiny().select(&[SurfaceTag::Wall]);
        let mut out = Vec::new();
        write_binary(&mut out, &s, 1.0, "solid grains").unwrap();
        assert_eq!(out.len(), 80 + 4 + 50);
        assert!(out.starts_with(b"poretrap solid grains   "));
        assert_eq!(u32::from_le_bytes(out[80..84].try_into().unwrap()), 1);
        let f = |at: usize| f32::from_le_bytes(out[at..at + 4].try_into().unwrap());
        // (0.5 0.5 -0.5) × (1 0 0) = (0, -0.5, -0.5): the right-hand-rule normal, normalised.
        let n = [f(84), f(88), f(92)];
        let want = [0.0, -1.0 / 2f32.sqrt(), -1.0 / 2f32.sqrt()];
        for d in 0..3 {
            assert!((n[d] - want[d]).abs() < 1e-6, "{n:?}");
        }
        assert_eq!([f(96), f(100), f(104)], [0.0, 0.0, 1.0]);
        assert_eq!([f(108), f(112), f(116)], [0.5, 0.5, 0.5]);
        assert_eq!(&out[132..134], &[0, 0]);
    }
}
