//! OMG CDR (XCDR1, little endian) as ROS 2's `rmw` writes it: a 4-byte encapsulation
//! header `00 01 00 00`, then each primitive aligned to its size (at most 8) counted from
//! the end of the header; strings as a `u32` length that counts the terminating NUL, the
//! bytes and the NUL; sequences as a `u32` count and the elements. The writer reuses its
//! buffer, so after the first messages encoding allocates nothing.

/// The encapsulation header of little-endian plain CDR (`CDR_LE`).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Errors decoding CDR.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// The message ends before the field at `offset` does.
    #[error("CDR message of {len} bytes ends inside the field at byte {offset}")]
    Truncated {
        /// Byte offset of the field (from the message's start, header included).
        offset: usize,
        /// The message's length.
        len: usize,
    },
    /// Not little-endian plain CDR.
    #[error("encapsulation header {0:02x?} is not CDR little endian (00 01 00 00)")]
    Encapsulation([u8; 4]),
    /// A string without its NUL, or not UTF-8.
    #[error("the string at byte {0} is not NUL-terminated UTF-8")]
    BadString(usize),
}

/// Writes one CDR message into a reused buffer.
#[derive(Debug, Default)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl CdrWriter {
    /// A writer with room for `capacity` bytes.
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            buf: Vec::with_capacity(capacity),
        }
    }

    /// Starts a new message (the encapsulation header), dropping the last one.
    pub fn begin(&mut self) -> &mut Self {
        self.buf.clear();
        self.buf.extend_from_slice(&CDR_LE_HEADER);
        self
    }

    fn align(&mut self, n: usize) {
        let body = self.buf.len() - CDR_LE_HEADER.len();
        let pad = (n - body % n) % n;
        self.buf.extend(std::iter::repeat_n(0u8, pad));
    }

    /// Appends a `uint32`.
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// Appends an `int32`.
    pub fn i32(&mut self, v: i32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// Appends a `float64`.
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// Appends `float64`s.
    pub fn f64s(&mut self, values: &[f64]) -> &mut Self {
        values.iter().for_each(|&v| {
            self.f64(v);
        });
        self
    }

    /// Appends a `string`.
    pub fn string(&mut self, s: &str) -> &mut Self {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        self
    }

    /// The message so far, header included.
    pub fn bytes(&self) -> &[u8] {
        &self.buf
    }
}

/// Reads a CDR message field by field.
#[derive(Debug)]
pub struct CdrReader<'a> {
    message: &'a [u8],
    at: usize,
}

impl<'a> CdrReader<'a> {
    /// A reader of `message`, whose encapsulation header must be `CDR_LE`.
    pub fn new(message: &'a [u8]) -> Result<Self, CdrError> {
        let header: [u8; 4] =
            message
                .get(..4)
                .and_then(|h| h.try_into().ok())
                .ok_or(CdrError::Truncated {
                    offset: 0,
                    len: message.len(),
                })?;
        if header != CDR_LE_HEADER {
            return Err(CdrError::Encapsulation(header));
        }
        Ok(Self { message, at: 4 })
    }

    fn take(&mut self, n: usize, align: usize) -> Result<&'a [u8], CdrError> {
        let body = self.at - CDR_LE_HEADER.len();
        let start = self.at + (align - body % align) % align;
        let bytes = self
            .message
            .get(start..start + n)
            .ok_or(CdrError::Truncated {
                offset: start,
                len: self.message.len(),
            })?;
        self.at = start + n;
        Ok(bytes)
    }

    /// Reads a `uint32`.
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        let b = self.take(4, 4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// Reads a `string`.
    pub fn string(&mut self) -> Result<&'a str, CdrError> {
        let offset = self.at;
        let len = self.u32()? as usize;
        if len == 0 {
            return Err(CdrError::BadString(offset));
        }
        let bytes = self.take(len, 1)?;
        match bytes.split_last() {
            Some((0, text)) => std::str::from_utf8(text).map_err(|_| CdrError::BadString(offset)),
            _ => Err(CdrError::BadString(offset)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_are_aligned_from_the_end_of_the_header() {
        let mut w = CdrWriter::default();
        w.begin().i32(-1).string("ab").f64(1.0);
        // header, i32, len 3, "ab\0", pad to 8 (body 11 → 16), f64.
        let expected: Vec<u8> = [0, 1, 0, 0]
            .into_iter()
            .chain((-1i32).to_le_bytes())
            .chain(3u32.to_le_bytes())
            .chain(*b"ab\0")
            .chain([0; 5])
            .chain(1.0f64.to_le_bytes())
            .collect();
        assert_eq!(w.bytes(), expected.as_slice());
    }

    #[test]
    fn a_string_round_trips_and_bad_messages_are_named() {
        let mut w = CdrWriter::default();
        w.begin().string("commit");
        let mut r = CdrReader::new(w.bytes()).unwrap();
        assert_eq!(r.string().unwrap(), "commit");
        assert_eq!(
            CdrReader::new(&[0, 0, 0, 0]).unwrap_err(),
            CdrError::Encapsulation([0, 0, 0, 0])
        );
        let cut = &w.bytes()[..9];
        assert!(matches!(
            CdrReader::new(cut).unwrap().string(),
            Err(CdrError::Truncated { offset: 8, .. })
        ));
        let mut no_nul = w.bytes().to_vec();
        *no_nul.last_mut().unwrap() = b'x';
        assert_eq!(
            CdrReader::new(&no_nul).unwrap().string().unwrap_err(),
            CdrError::BadString(4)
        );
    }
}
