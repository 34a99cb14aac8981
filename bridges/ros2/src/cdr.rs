//! CDR, as ROS 2 puts it on the wire (rmw_zenoh → Fast-CDR, XCDR1, little-endian): a 4-byte
//! encapsulation header `00 01 00 00`, then the fields in order, each primitive aligned to
//! its own size (8 for 64-bit types) *counted from the end of the header*; strings as a
//! `u32` length that counts the terminating NUL, the bytes and the NUL; sequences as a
//! `u32` count and the elements; no trailing padding. docs/ros2-wire-notes.md §6 has the
//! worked layouts these functions are tested against (and `tests/ros2_node.rs` checks
//! them with an independent implementation, the Python `rosbags` serializer).
//!
//! The writer reuses its buffer, so encoding a message per telemetry sample allocates
//! only when a message grows past every earlier one.

/// The encapsulation header: plain CDR, little-endian, no options.
pub const HEADER_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// Plain CDR, big-endian (accepted on input: a reader must honour either).
pub const HEADER_BE: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// Largest CDR payload accepted on input, bytes: the inputs are small fixed messages
/// (a TwistStamped with a frame name is well under 1 KiB).
pub const MAX_INPUT_BYTES: usize = 64 * 1024;

/// Writes one CDR payload.
#[derive(Debug, Default, Clone)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl CdrWriter {
    pub fn new() -> Self {
        Self::default()
    }

    /// Starts a new payload (the header), keeping the buffer's capacity.
    pub fn begin(&mut self) -> &mut Self {
        self.buf.clear();
        self.buf.extend_from_slice(&HEADER_LE);
        self
    }

    /// The payload written since [`Self::begin`].
    pub fn bytes(&self) -> &[u8] {
        &self.buf
    }

    fn align(&mut self, n: usize) {
        let rel = self.buf.len() - HEADER_LE.len();
        let pad = (n - rel % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.buf.push(v);
        self
    }

    pub fn bool(&mut self, v: bool) -> &mut Self {
        self.u8(u8::from(v))
    }

    pub fn i32(&mut self, v: i32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn f32(&mut self, v: f32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn f64s(&mut self, v: &[f64]) -> &mut Self {
        for x in v {
            self.f64(*x);
        }
        self
    }

    pub fn string(&mut self, s: &str) -> &mut Self {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        self
    }

    /// A sequence's element count (the elements follow, written by the caller).
    pub fn count(&mut self, n: usize) -> &mut Self {
        self.u32(n as u32)
    }

    /// `float64[]`: the count, then the elements (an empty sequence gets no padding, as
    /// Fast-CDR writes it).
    pub fn f64_seq(&mut self, v: &[f64]) -> &mut Self {
        self.count(v.len());
        self.f64s(v)
    }

    pub fn string_seq<'a>(&mut self, v: impl ExactSizeIterator<Item = &'a str>) -> &mut Self {
        self.count(v.len());
        for s in v {
            self.string(s);
        }
        self
    }
}

/// What is wrong with a CDR payload.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CdrError {
    #[error("is {len} bytes, shorter than the 4-byte CDR encapsulation header")]
    NoHeader { len: usize },
    #[error("has encapsulation header {header:02x?}, not plain CDR (00 00 or 00 01, options 00 00)")]
    Encapsulation { header: [u8; 4] },
    #[error("ends at byte {len} in `{field}`, which needs {need} more bytes")]
    Truncated {
        field: &'static str,
        len: usize,
        need: usize,
    },
    #[error("has {extra} bytes after the last field (`{after}`), more than alignment padding")]
    Trailing { after: &'static str, extra: usize },
    #[error("is {len} bytes, more than the {max} accepted")]
    TooLarge { len: usize, max: usize },
    #[error("has string `{field}` without its terminating NUL, or not UTF-8")]
    BadString { field: &'static str },
    #[error("has `{field}` = {value}, which is not finite")]
    NonFinite { field: &'static str, value: f64 },
}

impl CdrError {
    /// The field the error is about (`""` when it is the payload as a whole).
    pub fn field(&self) -> &'static str {
        match self {
            Self::Truncated { field, .. } | Self::BadString { field } | Self::NonFinite { field, .. } => {
                field
            }
            Self::Trailing { after, .. } => after,
            _ => "",
        }
    }
}

/// Reads one CDR payload; every read names the field it is for, so an error can say which.
#[derive(Debug)]
pub struct CdrReader<'a> {
    body: &'a [u8],
    pos: usize,
    little: bool,
    last: &'static str,
}

impl<'a> CdrReader<'a> {
    /// Checks the size and the header.
    pub fn new(bytes: &'a [u8]) -> Result<Self, CdrError> {
        if bytes.len() > MAX_INPUT_BYTES {
            return Err(CdrError::TooLarge {
                len: bytes.len(),
                max: MAX_INPUT_BYTES,
            });
        }
        let Some((h, body)) = bytes.split_first_chunk::<4>() else {
            return Err(CdrError::NoHeader { len: bytes.len() });
        };
        let little = match *h {
            HEADER_LE => true,
            HEADER_BE => false,
            header => return Err(CdrError::Encapsulation { header }),
        };
        Ok(Self {
            body,
            pos: 0,
            little,
            last: "",
        })
    }

    fn take<const N: usize>(&mut self, field: &'static str) -> Result<[u8; N], CdrError> {
        let pad = (N - self.pos % N) % N;
        let start = self.pos + pad;
        let end = start + N;
        let Some(b) = self.body.get(start..end) else {
            return Err(CdrError::Truncated {
                field,
                len: self.body.len() + 4,
                need: end.saturating_sub(self.body.len()),
            });
        };
        self.pos = end;
        self.last = field;
        let mut out = [0u8; N];
        out.copy_from_slice(b);
        if !self.little {
            out.reverse();
        }
        Ok(out)
    }

    pub fn u8(&mut self, field: &'static str) -> Result<u8, CdrError> {
        Ok(self.take::<1>(field)?[0])
    }

    pub fn u32(&mut self, field: &'static str) -> Result<u32, CdrError> {
        Ok(u32::from_le_bytes(self.take::<4>(field)?))
    }

    pub fn i32(&mut self, field: &'static str) -> Result<i32, CdrError> {
        Ok(i32::from_le_bytes(self.take::<4>(field)?))
    }

    /// A `float64`, refused unless finite: nothing downstream should see a NaN.
    pub fn f64(&mut self, field: &'static str) -> Result<f64, CdrError> {
        let value = f64::from_le_bytes(self.take::<8>(field)?);
        if value.is_finite() {
            Ok(value)
        } else {
            Err(CdrError::NonFinite { field, value })
        }
    }

    pub fn f64x3(&mut self, fields: [&'static str; 3]) -> Result<[f64; 3], CdrError> {
        Ok([self.f64(fields[0])?, self.f64(fields[1])?, self.f64(fields[2])?])
    }

    /// A string (its content is not needed by any input: only checked and skipped).
    pub fn string(&mut self, field: &'static str) -> Result<&'a str, CdrError> {
        let len = self.u32(field)? as usize;
        let Some(b) = self.body.get(self.pos..self.pos + len) else {
            return Err(CdrError::Truncated {
                field,
                len: self.body.len() + 4,
                need: (self.pos + len).saturating_sub(self.body.len()),
            });
        };
        self.pos += len;
        match b.split_last() {
            Some((0, text)) => std::str::from_utf8(text).map_err(|_| CdrError::BadString { field }),
            _ => Err(CdrError::BadString { field }),
        }
    }

    /// Refuses bytes past the last field beyond what a writer that pads its allocation to
    /// 4 bytes leaves (rmw_zenoh sizes its buffer `(n + 3) & !3` but sends `n`).
    pub fn finish(self) -> Result<(), CdrError> {
        let extra = self.body.len() - self.pos;
        if extra > 3 {
            return Err(CdrError::Trailing {
                after: self.last,
                extra,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strings_count_their_nul_and_doubles_align_after_the_header() {
        let mut w = CdrWriter::new();
        w.begin().string("hi");
        assert_eq!(w.bytes(), [0, 1, 0, 0, 3, 0, 0, 0, b'h', b'i', 0]);
        // Header { stamp {1, 2}, "" } then a double: 3 pad bytes after the empty string.
        w.begin().i32(1).u32(2).string("").f64(1.0);
        let b = w.bytes();
        assert_eq!(b.len(), 4 + 4 + 4 + 5 + 3 + 8);
        assert_eq!(&b[20..28], &1.0f64.to_le_bytes());
        // An empty float64 sequence: the count only, no padding.
        w.begin().u8(1).f64_seq(&[]);
        assert_eq!(w.bytes(), [0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0]);
    }

    #[test]
    fn reads_back_what_it_writes_and_names_the_field_that_is_short() {
        let mut w = CdrWriter::new();
        w.begin().string("map").f64(2.5).u32(7);
        let mut r = CdrReader::new(w.bytes()).unwrap();
        assert_eq!(r.string("frame_id").unwrap(), "map");
        assert_eq!(r.f64("x").unwrap(), 2.5);
        assert_eq!(r.u32("n").unwrap(), 7);
        r.finish().unwrap();

        let short = &w.bytes()[..w.bytes().len() - 2];
        let mut r = CdrReader::new(short).unwrap();
        r.string("frame_id").unwrap();
        r.f64("x").unwrap();
        let e = r.u32("n").unwrap_err();
        assert_eq!(e.field(), "n");
        assert!(e.to_string().contains("`n`"), "{e}");
    }

    #[test]
    fn refuses_other_encapsulations_nan_and_garbage_after_the_end() {
        assert!(matches!(
            CdrReader::new(&[0, 1]),
            Err(CdrError::NoHeader { len: 2 })
        ));
        // XCDR2 (0x07) is not what ROS 2 Jazzy sends.
        assert!(matches!(
            CdrReader::new(&[0, 7, 0, 0]),
            Err(CdrError::Encapsulation { .. })
        ));
        let mut w = CdrWriter::new();
        w.begin().f64(f64::NAN);
        let e = CdrReader::new(w.bytes()).unwrap().f64("linear.x").unwrap_err();
        assert_eq!(e.field(), "linear.x");
        w.begin().f64(1.0).u32(0).u32(0);
        let mut r = CdrReader::new(w.bytes()).unwrap();
        r.f64("x").unwrap();
        assert!(matches!(r.finish(), Err(CdrError::Trailing { extra: 8, .. })));
    }

    #[test]
    fn reads_big_endian_too() {
        let mut b = HEADER_BE.to_vec();
        b.extend_from_slice(&[0; 8]); // a u32, then padding to 8
        b.extend_from_slice(&1.5f64.to_be_bytes());
        let mut r = CdrReader::new(&b).unwrap();
        assert_eq!(r.u32("pad").unwrap(), 0);
        assert_eq!(r.f64("x").unwrap(), 1.5);
    }
}
