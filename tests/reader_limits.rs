//! Issue 18, "inputs that never hang" and "memory before validation": image readers refuse
//! paths that are not regular files before reading them, check the data size against the
//! header before allocating, and cap what compressed data may inflate to.
//!
//! A read that never ends would hang the test, so each read runs on a thread and the test fails
//! when it has not answered in 20 s; no assertion depends on that timer.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use poretrap::image::read::{read_image, ReadOptions};
use poretrap::image::tiff_stack::read_zip_image_from_reader;

/// The error message of reading `path`, from a thread that must answer within 20 s.
fn read_error(path: &Path, dims: Option<[usize; 3]>) -> String {
    let path = path.to_path_buf();
    let (tx, rx) = mpsc::channel();
    let shown = path.display().to_string();
    std::thread::spawn(move || {
        let opts = ReadOptions {
            dims,
            ..Default::default()
        };
        let _ = tx.send(read_image(&path, &opts).map(|_| ()));
    });
    match rx.recv_timeout(Duration::from_secs(20)) {
        Ok(Ok(())) => panic!("{shown}: read, expected an error"),
        Ok(Err(e)) => e.to_string(),
        Err(_) => panic!("{shown}: no answer in 20 s (the read does not end)"),
    }
}

fn mkfifo(path: &Path) {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(path.as_os_str().as_bytes()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo");
}

fn not_regular(path: &Path, kind: &str) -> String {
    format!(
        "{}: not a regular file ({kind}): images are read only from regular files, whose size \
         is checked against their header",
        path.display()
    )
}

#[test]
fn devices_fifos_and_folders_are_refused_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let zero = d.join("zero.raw");
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    let fifo = d.join("fifo.raw");
    mkfifo(&fifo);
    let folder = d.join("folder.raw");
    std::fs::create_dir(&folder).unwrap();
    for (p, kind) in [
        (&zero, "a character device"),
        (&fifo, "a FIFO"),
        (&folder, "a folder"),
    ] {
        assert_eq!(read_error(p, Some([2, 2, 2])), not_regular(p, kind));
    }
    // every reader, not only raw
    for name in ["z.mhd", "z.mha", "z.tif", "z.zip", "z.vti", "z.vtk"] {
        let p = d.join(name);
        std::os::unix::fs::symlink("/dev/zero", &p).unwrap();
        assert_eq!(read_error(&p, None), not_regular(&p, "a character device"));
    }
    // the data file of a .mhd, with HeaderSize -1 (the data are the end of the file)
    for (data, kind) in [
        (PathBuf::from("/dev/zero"), "a character device"),
        (fifo.clone(), "a FIFO"),
    ] {
        let mhd = d.join("h.mhd");
        std::fs::write(
            &mhd,
            format!(
                "NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\nHeaderSize = -1\n\
                 ElementDataFile = {}\n",
                data.display()
            ),
        )
        .unwrap();
        assert_eq!(
            read_error(&mhd, None),
            format!(
                "{}: not a regular file ({kind}): images are read only from regular files, whose \
                 size is checked against their header (this is the data file named by \
                 ElementDataFile in the header)",
                data.display()
            )
        );
    }
}

#[test]
fn header_size_minus_one_takes_the_data_from_the_end() {
    let dir = tempfile::tempdir().unwrap();
    let mut data = vec![0xEEu8; 100];
    data.extend([1u8, 2, 3, 4, 5, 6, 7, 8]);
    std::fs::write(dir.path().join("e.raw"), &data).unwrap();
    let mhd = dir.path().join("e.mhd");
    std::fs::write(
        &mhd,
        "NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\nHeaderSize = -1\nElementDataFile = e.raw\n",
    )
    .unwrap();
    let img = read_image(&mhd, &ReadOptions::default()).unwrap();
    assert_eq!(
        img.samples,
        poretrap::image::voxel::Samples::U8(vec![1, 2, 3, 4, 5, 6, 7, 8])
    );
    // shorter than the dims: said as such, with the file's bytes
    std::fs::write(dir.path().join("e.raw"), [1u8, 2, 3]).unwrap();
    let raw = dir.path().join("e.raw").display().to_string();
    assert_eq!(
        read_error(&mhd, None),
        format!(
            "{raw}: file holds 3 bytes but dims [2, 2, 2] of u8 need 8 (the file is truncated, \
             or the dims are too large)"
        )
    );
}

/// Peak resident memory of this process, bytes (`VmHWM` of /proc/self/status).
fn peak_rss() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with("VmHWM:")).unwrap();
    let kb: u64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
    kb * 1024
}

/// Every case that would allocate what a header claims sits in this one test, which checks the
/// peak memory of the process after them (the other tests of this file read a few bytes).
#[test]
fn sizes_are_checked_against_the_header_before_any_allocation() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let before = peak_rss();
    let small_peak = |case: &str| {
        let grown = peak_rss().saturating_sub(before);
        assert!(
            grown < 64 << 20,
            "{case}: the read raised the peak memory by {grown} bytes"
        );
    };

    // a 1 KB raw file with dims of 1000³
    let raw = d.join("small.raw");
    std::fs::write(&raw, vec![7u8; 1024]).unwrap();
    assert_eq!(
        read_error(&raw, Some([1000, 1000, 1000])),
        format!(
            "{}: file holds 1024 bytes but dims [1000, 1000, 1000] of u8 need 1000000000 (the \
             file is truncated, or the dims are too large)",
            raw.display()
        )
    );
    small_peak("1 KB raw with dims 1000³");
    // dims claiming 64 TiB: the size check, not a failed allocation
    assert_eq!(
        read_error(&raw, Some([1 << 23, 1 << 23, 1])),
        format!(
            "{}: file holds 1024 bytes but dims [8388608, 8388608, 1] of u8 need 70368744177664 \
             (the file is truncated, or the dims are too large)",
            raw.display()
        )
    );
    // a product that overflows usize is said to, not wrapped to "need 0"
    assert_eq!(
        read_error(&raw, Some([1 << 32, 1 << 32, 2])),
        format!(
            "{}: dims [4294967296, 4294967296, 2] of u8 overflow: their product is more than \
             18446744073709551615 bytes, the most this machine can address (the dims are wrong)",
            raw.display()
        )
    );

    small_peak("dims of 64 TiB");
    // an .mhd whose DimSize claims 1000³, with a 1 KB data file
    let mhd = d.join("big.mhd");
    std::fs::write(
        &mhd,
        "NDims = 3\nDimSize = 1000 1000 1000\nElementType = MET_USHORT\nElementDataFile = small.raw\n",
    )
    .unwrap();
    assert_eq!(
        read_error(&mhd, None),
        format!(
            "{}: file holds 1024 bytes but dims [1000, 1000, 1000] of u16 need 2000000000 (the \
             file is truncated, or the dims are too large)",
            raw.display()
        )
    );

    small_peak(".mhd claiming 1000³");
    // an .mha with DimSize 256 8 1000000 and 512 bytes of data after its header
    let mha = d.join("long.mha");
    let mut bytes =
        b"NDims = 3\nDimSize = 256 8 1000000\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n"
            .to_vec();
    bytes.extend([0u8; 512]);
    std::fs::write(&mha, &bytes).unwrap();
    assert_eq!(
        read_error(&mha, None),
        format!(
            "{}: file holds 512 bytes but dims [256, 8, 1000000] of u8 need 2048000000 (the file \
             is truncated, or the dims are too large)",
            mha.display()
        )
    );

    small_peak(".mha claiming 256 x 8 x 1000000");
    // a gzip bomb: 64 MiB of zeros in 64 KiB of gzip, named with dims of 10³
    let gz = d.join("bomb.raw.gz");
    {
        let f = std::fs::File::create(&gz).unwrap();
        let mut enc = flate2::write::GzEncoder::new(f, flate2::Compression::best());
        let zeros = vec![0u8; 1 << 20];
        for _ in 0..64 {
            enc.write_all(&zeros).unwrap();
        }
        enc.finish().unwrap();
    }
    assert_eq!(
        read_error(&gz, Some([10, 10, 10])),
        format!(
            "{}: the gzip stream holds more than the 1000 bytes that dims [10, 10, 10] of u8 need \
             (the dims, sample type or header size do not match the file)",
            gz.display()
        )
    );

    small_peak("gzip bomb");

    // a TIFF page whose header says 60000 x 60000 over 64 bytes of strips
    let tif = d.join("wide.tif");
    std::fs::write(&tif, tiff_claiming(60000, 60000)).unwrap();
    assert_eq!(
        read_error(&tif, None),
        format!(
            "{}: page 0 is 60000 x 60000 of u8 (3600000000 bytes) but its uncompressed strips \
             hold 64 bytes (the file is truncated or its header is wrong)",
            tif.display()
        )
    );
    small_peak("TIFF claiming 60000 x 60000");
}

/// An 8 x 8 grey TIFF page whose width and height tags are then rewritten to `w` and `h`.
fn tiff_claiming(w: u32, h: u32) -> Vec<u8> {
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut enc = tiff::encoder::TiffEncoder::new(&mut buf).unwrap();
        enc.write_image::<tiff::encoder::colortype::Gray8>(8, 8, &[9u8; 64])
            .unwrap();
    }
    let mut bytes = buf.into_inner();
    assert_eq!(&bytes[..4], b"II*\0");
    let ifd = u32::from_le_bytes(bytes[4..8].try_into().unwrap()) as usize;
    let entries = u16::from_le_bytes([bytes[ifd], bytes[ifd + 1]]) as usize;
    for k in 0..entries {
        let e = ifd + 2 + 12 * k;
        let tag = u16::from_le_bytes([bytes[e], bytes[e + 1]]);
        let kind = u16::from_le_bytes([bytes[e + 2], bytes[e + 3]]);
        let value = match tag {
            256 => w,
            257 => h,
            _ => continue,
        };
        if kind == 3 {
            bytes[e + 8..e + 10].copy_from_slice(&(value as u16).to_le_bytes());
        } else {
            bytes[e + 8..e + 12].copy_from_slice(&value.to_le_bytes());
        }
    }
    bytes
}

/// A zip archive holding `s.tif` with `content`, deflated, whose declared uncompressed size is
/// then rewritten to `declared` in the local header and the central directory.
fn zip_declaring(content: &[u8], declared: u32) -> Vec<u8> {
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut z = zip::ZipWriter::new(&mut buf);
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated);
        z.start_file("s.tif", opts).unwrap();
        z.write_all(content).unwrap();
        z.finish().unwrap();
    }
    let mut bytes = buf.into_inner();
    let find = |bytes: &[u8], sig: &[u8]| bytes.windows(4).position(|w| w == sig).unwrap();
    let local = find(&bytes, b"PK\x03\x04");
    bytes[local + 22..local + 26].copy_from_slice(&declared.to_le_bytes());
    let central = find(&bytes, b"PK\x01\x02");
    bytes[central + 24..central + 28].copy_from_slice(&declared.to_le_bytes());
    bytes
}

#[test]
fn a_zip_member_is_size_checked_before_and_while_it_inflates() {
    let content = vec![0u8; 4 << 20];
    // declares 100 bytes, inflates to 4 MiB
    let zip = zip_declaring(&content, 100);
    let e = read_zip_image_from_reader(std::io::Cursor::new(zip), "lie.zip").unwrap_err();
    assert_eq!(
        e.to_string(),
        "lie.zip/s.tif: the zip member inflates to more than the 100 bytes its header declares \
         (the archive is damaged or crafted)"
    );
    // declares 4 GB from a few kilobytes: more than deflate can give
    let zip = zip_declaring(&content, 0xFFFF_FFF0);
    let central = zip.windows(4).position(|w| w == b"PK\x01\x02").unwrap();
    let compressed = u32::from_le_bytes(zip[central + 20..central + 24].try_into().unwrap());
    let e = read_zip_image_from_reader(std::io::Cursor::new(zip), "claim.zip").unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "claim.zip/s.tif: the zip member declares 4294967280 bytes from {compressed} \
             compressed bytes, more than deflate can expand them (at most 1032 to 1; the archive \
             is damaged or crafted)"
        )
    );
}
