//! NumPy `.npy` files (format version 1.0 / 2.0): reading little-endian float arrays
//! (`<f4`, `<f8`) in C order, and writing them, for depth images and exported candidate
//! arrays. Errors name the file and byte offset; sizes are checked before allocating.

use std::path::Path;

const MAGIC: &[u8] = b"\x93NUMPY";

/// Largest array read, in elements (a 4k depth image is 8 M).
const MAX_ELEMENTS: usize = 1 << 28;

/// An error reading a `.npy` file.
#[derive(Debug, thiserror::Error)]
pub enum NpyError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// OS error.
        source: std::io::Error,
    },
    /// The bytes are not a supported `.npy` array.
    #[error("{path}: byte {offset}: {message}")]
    Format {
        /// File path.
        path: String,
        /// Byte offset of the problem.
        offset: usize,
        /// What is wrong.
        message: String,
    },
}

/// A float array read from `.npy`: its shape and its values in C order, as f64.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// Dimensions.
    pub shape: Vec<usize>,
    /// Values, row-major.
    pub data: Vec<f64>,
}

/// Reads a `.npy` file of `<f4` or `<f8` values.
pub fn read_npy(path: &Path) -> Result<NpyArray, NpyError> {
    let name = path.display().to_string();
    // The magic first: a file that is no `.npy` is refused before it is read whole.
    let bytes = files::read_bounded_if_magic(path, MAGIC, files::DATA_LIMIT).map_err(|source| {
        NpyError::Io {
            path: name.clone(),
            source,
        }
    })?;
    parse_npy(&bytes, &name)
}

fn header_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let start = header.find(&format!("'{key}'"))? + key.len() + 2;
    let rest = header[start..].trim_start().strip_prefix(':')?.trim_start();
    Some(rest)
}

/// Parses `.npy` bytes; `name` is used in errors.
pub fn parse_npy(bytes: &[u8], name: &str) -> Result<NpyArray, NpyError> {
    let error = |offset: usize, message: String| NpyError::Format {
        path: name.to_string(),
        offset,
        message,
    };
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err(error(0, "not a .npy file (no \\x93NUMPY magic)".into()));
    }
    let (header_len, header_start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(error(6, format!("unsupported .npy version {v}"))),
    };
    let data_start = header_start + header_len;
    if data_start > bytes.len() {
        return Err(error(
            header_start,
            format!("header of {header_len} bytes runs past the end"),
        ));
    }
    let header = std::str::from_utf8(&bytes[header_start..data_start])
        .map_err(|_| error(header_start, "header is not text".into()))?;
    let descr = header_value(header, "descr")
        .ok_or_else(|| error(header_start, "header has no 'descr'".into()))?;
    let width = if descr.starts_with("'<f4'") {
        4
    } else if descr.starts_with("'<f8'") {
        8
    } else {
        return Err(error(
            header_start,
            format!(
                "dtype {} is not '<f4' or '<f8'",
                descr.split(',').next().unwrap_or("")
            ),
        ));
    };
    if header_value(header, "fortran_order").is_some_and(|v| v.starts_with("True")) {
        return Err(error(
            header_start,
            "Fortran-order arrays are not supported".into(),
        ));
    }
    let shape_text = header_value(header, "shape")
        .and_then(|v| v.strip_prefix('('))
        .and_then(|v| v.split(')').next())
        .ok_or_else(|| error(header_start, "header has no 'shape' tuple".into()))?;
    let mut shape = Vec::new();
    for part in shape_text
        .split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
    {
        shape.push(
            part.parse::<usize>()
                .map_err(|_| error(header_start, format!("shape entry `{part}` is not a size")))?,
        );
    }
    let count = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .filter(|&n| n <= MAX_ELEMENTS)
        .ok_or_else(|| error(header_start, format!("shape {shape:?} is too large")))?;
    let body = &bytes[data_start..];
    if body.len() < count * width {
        return Err(error(
            data_start,
            format!(
                "{count} values need {} bytes; {} present",
                count * width,
                body.len()
            ),
        ));
    }
    let data = if width == 4 {
        body.chunks_exact(4)
            .take(count)
            .map(|c| f64::from(f32::from_le_bytes([c[0], c[1], c[2], c[3]])))
            .collect()
    } else {
        body.chunks_exact(8)
            .take(count)
            .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
            .collect()
    };
    Ok(NpyArray { shape, data })
}

/// The bytes of a `.npy` file (version 1.0) holding `data` as `<f4` with `shape`.
pub fn encode_f32(shape: &[usize], data: &[f32]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    let shape_text = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape_text}, }}");
    // Pad so that the data starts on a 64-byte boundary, ending with a newline.
    let total = MAGIC.len() + 4 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 4 * data.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_rejects_bad_files() {
        let bytes = encode_f32(&[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.5]);
        assert_eq!(
            (bytes.len() - 24) % 64,
            0,
            "data starts on a 64-byte boundary"
        );
        let a = parse_npy(&bytes, "a.npy").unwrap();
        assert_eq!(a.shape, vec![2, 3]);
        assert_eq!(a.data[5], 6.5);
        let e = parse_npy(&bytes[..bytes.len() - 4], "a.npy")
            .unwrap_err()
            .to_string();
        let data_start = bytes.len() - 24;
        assert!(
            e.contains(&format!("a.npy: byte {data_start}")) && e.contains("24 bytes"),
            "{e}"
        );
        let e = parse_npy(b"PK\x03\x04 not npy", "b.npy")
            .unwrap_err()
            .to_string();
        assert!(e.contains("b.npy: byte 0"), "{e}");
        let huge = encode_f32(&[9_999_999, 99_999], &[]);
        let e = parse_npy(&huge, "c.npy").unwrap_err().to_string();
        assert!(e.contains("too large"), "{e}");
        let scalar = encode_f32(&[], &[0.5]);
        assert_eq!(parse_npy(&scalar, "s.npy").unwrap().data, vec![0.5]);
    }
}
