//! Test helpers: unique temporary folders and a small PNG structure check, so the
//! tests need no image-decoding crate.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A fresh folder under the system temp dir, unique per process, test and call;
/// removed when dropped unless the test is panicking (the files are then kept to look
/// at).
pub(crate) struct TempDir(PathBuf);

impl std::ops::Deref for TempDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

pub(crate) fn temp_dir(tag: &str) -> TempDir {
    static SEQ: AtomicU64 = AtomicU64::new(0);
    let dir = std::env::temp_dir().join(format!(
        "cdpr-plot-test-{}-{tag}-{}",
        std::process::id(),
        SEQ.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    TempDir(dir)
}

/// CRC-32 (ISO-HDLC, the PNG chunk checksum), bitwise: slow but tiny.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// Checks that `path` is a structurally valid PNG (signature, every chunk's CRC, IHDR
/// first, IDAT present, IEND last) and returns its (width, height).
pub(crate) fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    const SIG: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
    assert!(
        bytes.len() > 8 && bytes[..8] == SIG,
        "{}: no PNG signature",
        path.display()
    );
    let mut pos = 8;
    let mut chunks = Vec::new();
    let mut size = None;
    while pos + 12 <= bytes.len() {
        let len = u32::from_be_bytes(bytes[pos..pos + 4].try_into().unwrap()) as usize;
        let kind = &bytes[pos + 4..pos + 8];
        assert!(pos + 12 + len <= bytes.len(), "truncated chunk");
        let data = &bytes[pos + 8..pos + 8 + len];
        let crc = u32::from_be_bytes(bytes[pos + 8 + len..pos + 12 + len].try_into().unwrap());
        assert_eq!(crc32(&bytes[pos + 4..pos + 8 + len]), crc, "bad CRC");
        if kind == b"IHDR" {
            let w = u32::from_be_bytes(data[0..4].try_into().unwrap());
            let h = u32::from_be_bytes(data[4..8].try_into().unwrap());
            size = Some((w, h));
        }
        chunks.push(String::from_utf8_lossy(kind).into_owned());
        pos += 12 + len;
    }
    assert_eq!(pos, bytes.len(), "trailing bytes after the last chunk");
    assert_eq!(chunks.first().map(String::as_str), Some("IHDR"));
    assert_eq!(chunks.last().map(String::as_str), Some("IEND"));
    assert!(chunks.iter().any(|c| c == "IDAT"), "no image data");
    size.unwrap()
}

/// Number of pixels in an RGB buffer that are close to `c` (within `tol` per channel).
pub(crate) fn count_near(buf: &[u8], c: (u8, u8, u8), tol: u8) -> usize {
    buf.chunks_exact(3)
        .filter(|p| p[0].abs_diff(c.0) <= tol && p[1].abs_diff(c.1) <= tol && p[2].abs_diff(c.2) <= tol)
        .count()
}

#[test]
fn crc_matches_the_png_reference_value() {
    // The IEND chunk's CRC is fixed by the spec.
    assert_eq!(crc32(b"IEND"), 0xae42_6082);
}
