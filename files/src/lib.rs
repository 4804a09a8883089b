//! The one way Pinpoint's crates read a whole file: regular files only, with a size limit
//! suited to its kind, so that `--stations /dev/zero`, a FIFO named as a cell's mesh or a
//! 3 GB file given as a store ends in a clear error instead of exhausting memory or
//! blocking. A folder is refused as such (not "no such file"), and a binary format can read
//! its header first and check it before reading the rest.
//!
//! Errors are `std::io::Error`s, so each reader keeps its own `Io { path, source }` error;
//! their messages say what is wrong without repeating the path.

use std::io::{Error, ErrorKind, Read};
use std::path::Path;

/// Text configuration files (stations, pen profile, cell, point pairs): 1 MiB.
pub const CONFIG_LIMIT: u64 = 1 << 20;

/// A grasp library: 64 MiB (about 100 000 taught grasps).
pub const LIBRARY_LIMIT: u64 = 64 << 20;

/// Meshes, candidate stores, `.npy` arrays, images and models: 2 GiB.
pub const DATA_LIMIT: u64 = 2 << 30;

/// Errors reading a TOML configuration file (a pen profile, a cell); each names the file
/// and, for a value that makes no sense, the field.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// OS error.
        source: std::io::Error,
    },
    /// TOML syntax, a missing field or a wrong type.
    #[error("{path}: {message}")]
    Syntax {
        /// File path.
        path: String,
        /// The parser's message (line, column and key).
        message: String,
    },
    /// A value that parses but makes no sense.
    #[error("{path}: field `{field}`: {message}")]
    Invalid {
        /// File path.
        path: String,
        /// Field name.
        field: String,
        /// What is wrong.
        message: String,
    },
}

/// Opens `path` for reading when it is a regular file (symbolic links followed). A folder,
/// a device (`/dev/urandom` would be read to the limit), a pipe (opening a FIFO blocks
/// until a writer comes) or a socket is refused by its kind, looked up before the file is
/// opened.
fn open(path: &Path) -> std::io::Result<std::fs::File> {
    let kind = std::fs::metadata(path)?.file_type();
    if kind.is_dir() {
        return Err(Error::new(
            ErrorKind::IsADirectory,
            "is a folder, not a file",
        ));
    }
    if !kind.is_file() {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            "is not a regular file (a device, pipe or socket); give a file",
        ));
    }
    let file = std::fs::File::open(path)?;
    // Replaced between the look-up and the open: judge what was opened.
    if !file.metadata()?.is_file() {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            "is not a regular file (a device, pipe or socket); give a file",
        ));
    }
    Ok(file)
}

/// Reads all of `path`, a regular file, refusing more than `limit` bytes without reading
/// beyond the limit (a file that grows while it is read included).
pub fn read_bounded(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    let file = open(path)?;
    let declared = file.metadata()?.len();
    if declared > limit {
        return Err(too_large(limit, Some(declared)));
    }
    let mut bytes = Vec::with_capacity(declared as usize);
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(limit, None));
    }
    Ok(bytes)
}

/// Reads all of `path` as UTF-8 text, like [`read_bounded`]; invalid UTF-8 is refused with
/// its byte offset. A leading byte-order mark is dropped.
pub fn read_text_bounded(path: &Path, limit: u64) -> std::io::Result<String> {
    let bytes = read_bounded(path, limit)?;
    let mut text = String::from_utf8(bytes).map_err(|e| {
        Error::new(
            ErrorKind::InvalidData,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })?;
    if text.starts_with('\u{feff}') {
        text.drain(..'\u{feff}'.len_utf8());
    }
    Ok(text)
}

/// Reads at most the first `n` bytes of `path` (fewer if the file is shorter).
fn read_prefix(path: &Path, n: usize) -> std::io::Result<Vec<u8>> {
    let mut bytes = Vec::with_capacity(n);
    open(path)?.take(n as u64).read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// Reads a binary format's file whose first bytes must be `magic`: the whole file, like
/// [`read_bounded`], when it starts with them; otherwise only those first bytes, so that
/// the format's parser reports the wrong magic without the rest being read.
pub fn read_bounded_if_magic(path: &Path, magic: &[u8], limit: u64) -> std::io::Result<Vec<u8>> {
    let head = read_prefix(path, magic.len())?;
    if head != magic {
        return Ok(head);
    }
    read_bounded(path, limit)
}

fn too_large(limit: u64, size: Option<u64>) -> Error {
    let message = match size {
        Some(size) => format!("{size} bytes, more than the {limit} this kind of file may have"),
        None => format!("more than the {limit} bytes this kind of file may have"),
    };
    Error::new(ErrorKind::InvalidData, message)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("pinpoint-files-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn limits_hold_for_files_devices_and_folders() {
        let d = dir("limits");
        let path = d.join("ten.txt");
        std::fs::write(&path, b"0123456789").unwrap();
        assert_eq!(read_bounded(&path, 10).unwrap(), b"0123456789");
        let e = read_bounded(&path, 9).unwrap_err();
        assert!(e.to_string().contains("10 bytes, more than the 9"), "{e}");
        // A device of endless bytes is refused by its kind, before a byte is read.
        for device in ["/dev/zero", "/dev/urandom"] {
            let e = read_bounded(Path::new(device), 1 << 16).unwrap_err();
            assert!(
                e.to_string().contains("not a regular file"),
                "{device}: {e}"
            );
        }
        // So is a FIFO, without blocking in open() for a writer that never comes.
        let fifo = d.join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let e = read_text_bounded(&fifo, 100).unwrap_err();
            assert!(e.to_string().contains("not a regular file"), "{e}");
            let e = read_bounded_if_magic(&fifo, b"ply", 100).unwrap_err();
            assert!(e.to_string().contains("not a regular file"), "{e}");
        } else {
            eprintln!("mkfifo is not available: the FIFO half of this test is skipped");
        }
        let e = read_text_bounded(&d, 100).unwrap_err();
        assert_eq!(e.to_string(), "is a folder, not a file");
        assert_eq!(read_prefix(&path, 4).unwrap(), b"0123");
        assert_eq!(read_prefix(&path, 40).unwrap().len(), 10);
        assert_eq!(
            read_bounded_if_magic(&path, b"0123", 10).unwrap(),
            b"0123456789"
        );
        assert_eq!(read_bounded_if_magic(&path, b"PLY!", 10).unwrap(), b"0123");
        assert!(read_bounded_if_magic(&path, b"0123", 9).is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn text_drops_a_byte_order_mark_and_names_bad_utf8() {
        let d = dir("text");
        let bom = d.join("bom.csv");
        std::fs::write(&bom, "\u{feff}0,1,2\n").unwrap();
        assert_eq!(read_text_bounded(&bom, 100).unwrap(), "0,1,2\n");
        let bad = d.join("bad.txt");
        std::fs::write(&bad, b"ok\xff").unwrap();
        let e = read_text_bounded(&bad, 100).unwrap_err();
        assert!(e.to_string().contains("byte 2"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
