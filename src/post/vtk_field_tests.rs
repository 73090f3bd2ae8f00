//! The files are read back by `post::vtk_field_check`, written from the format's description.
//! vtkio 0.6 is no second reader here: it parses the appended data as XML text, so raw bytes
//! that happen to be '<' or invalid UTF-8 stop it. VTK 9.7's own reader (vtkXMLImageDataReader)
//! read the flow files of a run back by hand (BENCHMARKS.md, "Berea 400³ ... memory").

use super::*;
use crate::post::vtk_field_check::read_back;
use std::io::Cursor;

/// A velocity-like array (3 components) and a scalar one, as functions of the voxel.
fn values(dims: [usize; 3]) -> (Vec<f32>, Vec<f32>) {
    let n = dims.iter().product::<usize>();
    let u = (0..3 * n)
        .map(|i| {
            if i % 7 == 0 {
                0.0
            } else {
                (i as f32).sin() * 1e-4
            }
        })
        .collect();
    let p = (0..n).map(|i| i as f32 * 0.25 - 3.0).collect();
    (u, p)
}

fn specs() -> Vec<CellArraySpec> {
    vec![
        CellArraySpec {
            name: "U".into(),
            components: 3,
        },
        CellArraySpec {
            name: "p".into(),
            components: 1,
        },
    ]
}

fn write(dims: [usize; 3], zlib: bool) -> (Vec<u8>, VtiWritten) {
    let (u, p) = values(dims);
    let slice = dims[0] * dims[1];
    let mut fill = |a: usize, k: usize, out: &mut [f32]| {
        assert!(out.iter().all(|&v| v == 0.0), "zeroed before every call");
        let src = if a == 0 { &u } else { &p };
        out.copy_from_slice(&src[k * out.len()..(k + 1) * out.len()]);
        assert_eq!(out.len(), slice * [3, 1][a]);
    };
    let mut scratch = Cursor::new(Vec::new());
    let appended = if zlib {
        Appended::Zlib {
            level: 6,
            scratch: &mut scratch,
        }
    } else {
        Appended::Raw
    };
    let mut bytes = Vec::new();
    let written = write_vti(
        &mut bytes,
        dims,
        2e-6,
        "test field -- U in m/s",
        &specs(),
        appended,
        &mut fill,
    )
    .unwrap();
    assert_eq!(written.file_bytes, bytes.len() as u64);
    (bytes, written)
}

#[test]
fn raw_and_zlib_files_read_back_with_their_headers_offsets_and_byte_counts() {
    // 64 x 64 x 40 voxels: U is 1,966,080 bytes, one full 1 MiB zlib block and a partial one;
    // p (655,360 bytes) a single partial block
    let dims = [64, 64, 40];
    let (u, p) = values(dims);
    for zlib in [false, true] {
        let (bytes, written) = write(dims, zlib);
        let back = read_back(&bytes);
        assert_eq!(back.dims, dims);
        assert_eq!(back.spacing, [2e-6; 3]);
        assert_eq!(back.compressed, zlib);
        assert_eq!(back.active, (Some("p".into()), Some("U".into())));
        assert_eq!(back.blocks, written.arrays);
        assert_eq!(back.arrays[0], ("U".into(), 3, u.clone()));
        assert_eq!(back.arrays[1], ("p".into(), 1, p.clone()));
        if zlib {
            assert!(bytes.len() < 4 * 4 * dims.iter().product::<usize>());
        } else {
            // the byte counts of uncompressed data are 8-byte headers and 4 bytes a value
            assert_eq!(
                written.arrays[1],
                (8 + u.len() as u64 * 4, 8 + p.len() as u64 * 4)
            );
        }
        let text = String::from_utf8_lossy(&bytes[..400]);
        assert!(text.contains("<!-- test field - - U in m/s -->"), "{text}");
    }
}

#[test]
fn an_array_of_exactly_one_zlib_block_says_its_last_block_is_full() {
    // 64³ scalars: 1 MiB exactly
    let dims = [64, 64, 64];
    let (bytes, _) = write(dims, true);
    let back = read_back(&bytes);
    let (p_offset, _) = back.blocks[1];
    let start = back.appended_start + p_offset as usize;
    let head: Vec<u64> = (0..3)
        .map(|i| u64::from_le_bytes(bytes[start + 8 * i..start + 8 * i + 8].try_into().unwrap()))
        .collect();
    assert_eq!(head, vec![1, ZLIB_BLOCK as u64, 0]);
    assert_eq!(back.arrays[1].2, values(dims).1);
}

#[test]
fn the_same_field_writes_the_same_bytes() {
    // a resumed run must end with the same file as an uninterrupted one
    for zlib in [false, true] {
        assert_eq!(write([7, 3, 5], zlib).0, write([7, 3, 5], zlib).0);
    }
}
