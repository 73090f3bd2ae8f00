//! `ImageError`: every failure of reading, writing or reshaping an image, named by its file.

use std::fmt;

/// An image file could not be read or written, or an image could not be reshaped.
///
/// `Display` gives one line, `"<path>: <what went wrong and what was expected>"`; the path is the
/// file name as the user gave it (empty for in-memory operations such as cropping, in which case
/// only the message is shown).
#[derive(Debug)]
pub struct ImageError {
    /// The file, as the user (or the manifest) named it.
    pub path: String,
    pub kind: ImageErrorKind,
}

/// What went wrong.
#[derive(Debug, thiserror::Error)]
pub enum ImageErrorKind {
    /// The operating system refused an operation (`action` is e.g. "cannot open").
    #[error("{action}: {err}")]
    Io {
        action: &'static str,
        err: std::io::Error,
    },
    /// The data ends before the dims say it should.
    #[error("file holds {got} bytes{after} but dims {dims:?} of {sample} need {need} (the file is truncated, or the dims are too large)", after = after_header(*.header_bytes))]
    TooShort {
        got: u64,
        need: u64,
        header_bytes: usize,
        dims: [usize; 3],
        sample: &'static str,
    },
    /// The data is longer than the dims say: the dims (or sample type, or header size) are wrong.
    #[error("file holds {got} bytes{after} but dims {dims:?} of {sample} need {need} (the dims, sample type or header size do not match the file)", after = after_header(*.header_bytes))]
    TooLong {
        got: u64,
        need: u64,
        header_bytes: usize,
        dims: [usize; 3],
        sample: &'static str,
    },
    /// A compressed stream holds more than the dims need (it is read no further than one byte
    /// past them, so that a small file cannot inflate without bound).
    #[error("the {compression} stream holds more than the {need} bytes{after} that dims {dims:?} of {sample} need (the dims, sample type or header size do not match the file)", after = after_header(*.header_bytes))]
    StreamTooLong {
        compression: &'static str,
        need: u64,
        header_bytes: usize,
        dims: [usize; 3],
        sample: &'static str,
    },
    /// The dims multiply to more bytes than an address can count.
    #[error("dims {dims:?} of {sample} overflow: their product is more than {max} bytes, the most this machine can address (the dims are wrong)", max = usize::MAX)]
    DimsOverflow {
        dims: [usize; 3],
        sample: &'static str,
    },
    /// The path is a device, FIFO, socket or folder: it has no length, or may never end.
    #[error("not a regular file ({kind}): images are read only from regular files, whose size is checked against their header{role}", role = if *.data_file { " (this is the data file named by ElementDataFile in the header)" } else { "" })]
    NotRegularFile {
        /// "a character device", "a FIFO", "a folder", ...
        kind: &'static str,
        /// The file is the data file named by a MetaImage header.
        data_file: bool,
    },
    /// A gzip (or zlib) stream ended early.
    #[error("truncated {0} stream")]
    TruncatedStream(&'static str),
    /// A required key is absent from a header.
    #[error("missing key '{0}'")]
    MissingKey(String),
    /// The file name's extension names no format poretrap reads (or writes).
    #[error("unknown image file extension {ext} (supported: {supported})")]
    UnknownExtension {
        /// The extension as shown: quoted (`'.png'`), or `(none)`.
        ext: String,
        supported: String,
    },
    /// A raw file was given without its dims.
    #[error("a raw image file does not say its size: set `image.dims` in the manifest (ReadOptions.dims), e.g. dims: [400, 400, 400]")]
    MissingDims,
    /// Page `page` of a TIFF stack differs from page 0.
    #[error("page {page} is {what} but page 0 is {first} (all pages of a TIFF stack must have the same {property})")]
    PageMismatch {
        page: usize,
        what: String,
        first: String,
        property: &'static str,
    },
    /// Anything else: the message says what was found and what was expected.
    #[error("{0}")]
    Invalid(String),
}

fn after_header(header_bytes: usize) -> String {
    if header_bytes == 0 {
        String::new()
    } else {
        format!(" after its {header_bytes}-byte header")
    }
}

impl ImageError {
    pub fn new(path: impl Into<String>, kind: ImageErrorKind) -> Self {
        ImageError {
            path: path.into(),
            kind,
        }
    }

    /// A free-form error: `msg` says what was found and what was expected.
    pub fn invalid(path: impl Into<String>, msg: impl Into<String>) -> Self {
        Self::new(path, ImageErrorKind::Invalid(msg.into()))
    }

    pub fn io(path: impl Into<String>, action: &'static str, err: std::io::Error) -> Self {
        Self::new(path, ImageErrorKind::Io { action, err })
    }
}

impl fmt::Display for ImageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.path.is_empty() {
            write!(f, "{}", self.kind)
        } else {
            write!(f, "{}: {}", self.path, self.kind)
        }
    }
}

impl std::error::Error for ImageError {}

/// Result of the image module.
pub type Result<T, E = ImageError> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_is_one_line_with_the_path() {
        let e = ImageError::new("x.mhd", ImageErrorKind::MissingKey("DimSize".into()));
        assert_eq!(e.to_string(), "x.mhd: missing key 'DimSize'");
        let e = ImageError::invalid("", "crop box leaves the image");
        assert_eq!(e.to_string(), "crop box leaves the image");
        let e = ImageError::new(
            "a.raw",
            ImageErrorKind::TooShort {
                got: 10,
                need: 12,
                header_bytes: 4,
                dims: [2, 2, 3],
                sample: "u8",
            },
        );
        assert_eq!(
            e.to_string(),
            "a.raw: file holds 10 bytes after its 4-byte header but dims [2, 2, 3] of u8 need 12 \
             (the file is truncated, or the dims are too large)"
        );
    }
}
