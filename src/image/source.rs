//! Opening image files for reading: regular files only, with their length known before any
//! byte is read, so that a header's size claims are checked against the file, never trusted.
//!
//! A device (`/dev/zero`), a FIFO or a socket has no length and may never end; a folder holds no
//! data. Each is refused before it is read. A FIFO is opened without blocking (`O_NONBLOCK`),
//! so that opening it does not wait for a writer, and the kind is read from the opened file
//! (`fstat`), so that the file checked is the file read.

use std::fs::{File, OpenOptions};
use std::path::Path;

use super::error::{ImageError, ImageErrorKind, Result};

/// An opened regular file and its length, bytes.
pub(crate) struct RegularFile {
    pub file: File,
    pub len: u64,
}

/// What the file is for, as said in errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Role {
    /// The image file the user named.
    Image,
    /// The data file named by `ElementDataFile` in a MetaImage header.
    MhdDataFile,
}

/// Opens `path` for reading if it is a regular file (symbolic links are followed); `name`
/// names it in errors.
pub(crate) fn open_regular(path: &Path, name: &str, role: Role) -> Result<RegularFile> {
    let mut options = OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // a FIFO opened for reading would wait for a writer; on a regular file the flag does
        // nothing
        options.custom_flags(libc::O_NONBLOCK);
    }
    let open_action = match role {
        Role::Image => "cannot open",
        Role::MhdDataFile => "cannot open (the data file named by ElementDataFile in the header)",
    };
    let file = options
        .open(path)
        .map_err(|e| ImageError::io(name, open_action, e))?;
    let meta = file
        .metadata()
        .map_err(|e| ImageError::io(name, "cannot read", e))?;
    if !meta.is_file() {
        return Err(ImageError::new(
            name,
            ImageErrorKind::NotRegularFile {
                kind: kind_of(&meta.file_type()),
                data_file: role == Role::MhdDataFile,
            },
        ));
    }
    Ok(RegularFile {
        file,
        len: meta.len(),
    })
}

/// What a file that is not a regular file is, in words.
fn kind_of(t: &std::fs::FileType) -> &'static str {
    if t.is_dir() {
        return "a folder";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "not a file"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_and_folders_are_refused_by_kind() {
        let e = open_regular(Path::new("/dev/zero"), "/dev/zero", Role::Image)
            .err()
            .unwrap();
        assert_eq!(
            e.to_string(),
            "/dev/zero: not a regular file (a character device): images are read only from \
             regular files, whose size is checked against their header"
        );
        let dir = tempfile::tempdir().unwrap();
        let name = dir.path().display().to_string();
        let e = open_regular(dir.path(), &name, Role::Image).err().unwrap();
        assert_eq!(
            e.to_string(),
            format!(
                "{name}: not a regular file (a folder): images are read only from regular \
                 files, whose size is checked against their header"
            )
        );
        let p = dir.path().join("f.raw");
        std::fs::write(&p, [1u8, 2, 3]).unwrap();
        assert_eq!(open_regular(&p, "f.raw", Role::Image).ok().unwrap().len, 3);
    }
}
