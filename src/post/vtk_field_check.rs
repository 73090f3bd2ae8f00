//! Test-only reader of the .vti files [`super::vtk_field::write_vti`] writes, from the format's
//! definition rather than from the writer: it checks the XML header (version, byte order,
//! header_type, compressor, extents), that every array's offset is where the previous array's
//! block ends, every byte count and block size, that the last block ends where the XML resumes,
//! and returns the decoded arrays.

use flate2::read::ZlibDecoder;
use std::io::Read;

/// A decoded .vti.
#[derive(Debug)]
pub struct ReadBack {
    pub dims: [usize; 3],
    pub spacing: [f64; 3],
    pub compressed: bool,
    /// The `Scalars` and `Vectors` attributes of `CellData`.
    pub active: (Option<String>, Option<String>),
    /// Name, components, values.
    pub arrays: Vec<(String, usize, Vec<f32>)>,
    /// Per array: the offset attribute and the bytes of its appended block.
    pub blocks: Vec<(u64, u64)>,
    /// Where offset 0 is in the file: the byte after the `_` that opens the appended data.
    pub appended_start: usize,
}

fn attr(tag: &str, name: &str) -> Option<String> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key)? + key.len();
    let len = tag[start..].find('"')?;
    Some(tag[start..start + len].to_string())
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

/// Parses and checks `bytes`; panics with what is wrong.
pub fn read_back(bytes: &[u8]) -> ReadBack {
    let open = b"<AppendedData encoding=\"raw\">";
    let at = bytes
        .windows(open.len())
        .position(|w| w == open)
        .expect("no <AppendedData encoding=\"raw\">");
    let xml = std::str::from_utf8(&bytes[..at]).expect("the XML header is not UTF-8");
    let underscore = at
        + open.len()
        + bytes[at + open.len()..]
            .iter()
            .position(|&c| c == b'_')
            .unwrap();
    assert!(
        bytes[at + open.len()..underscore]
            .iter()
            .all(|c| c.is_ascii_whitespace()),
        "only white space before the _ of the appended data"
    );
    let data = &bytes[underscore + 1..];
    assert!(xml.starts_with("<?xml version=\"1.0\"?>\n"), "{xml}");
    let file_tag = &xml[xml.find("<VTKFile ").unwrap()..];
    let file_tag = &file_tag[..file_tag.find('>').unwrap()];
    assert_eq!(attr(file_tag, "type").as_deref(), Some("ImageData"));
    assert_eq!(attr(file_tag, "version").as_deref(), Some("1.0"));
    assert_eq!(
        attr(file_tag, "byte_order").as_deref(),
        Some("LittleEndian")
    );
    assert_eq!(attr(file_tag, "header_type").as_deref(), Some("UInt64"));
    let compressed = match attr(file_tag, "compressor") {
        None => false,
        Some(c) => {
            assert_eq!(c, "vtkZLibDataCompressor");
            true
        }
    };
    let image = &xml[xml.find("<ImageData ").unwrap()..];
    let image = &image[..image.find('>').unwrap()];
    let whole = attr(image, "WholeExtent").unwrap();
    let piece = &xml[xml.find("<Piece ").unwrap()..];
    assert_eq!(
        attr(&piece[..piece.find('>').unwrap()], "Extent").as_deref(),
        Some(whole.as_str()),
        "one piece over the whole extent"
    );
    let e: Vec<usize> = whole.split(' ').map(|v| v.parse().unwrap()).collect();
    assert_eq!((e.len(), e[0], e[2], e[4]), (6, 0, 0, 0), "{whole}");
    let dims = [e[1], e[3], e[5]];
    assert_eq!(attr(image, "Origin").as_deref(), Some("0 0 0"));
    let s: Vec<f64> = attr(image, "Spacing")
        .unwrap()
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    let cell = &xml[xml.find("<CellData").unwrap()..];
    let cell_tag = &cell[..cell.find('>').unwrap()];
    let active = (attr(cell_tag, "Scalars"), attr(cell_tag, "Vectors"));
    let voxels = dims.iter().product::<usize>();
    let mut arrays = Vec::new();
    let mut blocks = Vec::new();
    let mut expected_offset = 0u64;
    for tag in cell.split("<DataArray ").skip(1) {
        // the leading space that split() took, for attr()
        let tag = &format!(" {}", &tag[..tag.find("/>").unwrap()]);
        assert_eq!(attr(tag, "type").as_deref(), Some("Float32"));
        assert_eq!(attr(tag, "format").as_deref(), Some("appended"));
        let name = attr(tag, "Name").unwrap();
        let comps: usize = attr(tag, "NumberOfComponents").unwrap().parse().unwrap();
        let offset: u64 = attr(tag, "offset").unwrap().parse().unwrap();
        assert_eq!(offset, expected_offset, "{name}: offset");
        let o = offset as usize;
        let raw_len = voxels * comps * 4;
        let (raw, block_bytes) = if compressed {
            let nb = u64_at(data, o) as usize;
            let nu = u64_at(data, o + 8) as usize;
            let np = u64_at(data, o + 16) as usize;
            assert_eq!(nb, raw_len.div_ceil(nu), "{name}: number of blocks");
            assert_eq!(np, raw_len % nu, "{name}: size of the last partial block");
            let mut at = o + 8 * (3 + nb);
            let mut raw = Vec::with_capacity(raw_len);
            for b in 0..nb {
                let c = u64_at(data, o + 8 * (3 + b)) as usize;
                let before = raw.len();
                ZlibDecoder::new(&data[at..at + c])
                    .read_to_end(&mut raw)
                    .unwrap();
                let want = if b + 1 == nb && np > 0 { np } else { nu };
                assert_eq!(raw.len() - before, want, "{name}: block {b}");
                at += c;
            }
            (raw, (at - o) as u64)
        } else {
            assert_eq!(u64_at(data, o) as usize, raw_len, "{name}: byte count");
            (data[o + 8..o + 8 + raw_len].to_vec(), 8 + raw_len as u64)
        };
        assert_eq!(raw.len(), raw_len, "{name}");
        let values = raw
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        arrays.push((name, comps, values));
        blocks.push((offset, block_bytes));
        expected_offset += block_bytes;
    }
    assert_eq!(
        &data[expected_offset as usize..],
        b"\n  </AppendedData>\n</VTKFile>\n",
        "the last block ends where the XML resumes"
    );
    ReadBack {
        dims,
        spacing: [s[0], s[1], s[2]],
        compressed,
        active,
        arrays,
        blocks,
        appended_start: underscore + 1,
    }
}
