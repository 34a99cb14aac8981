//! A recording is a complete MCAP file at every instant, so that a killed recorder leaves
//! a file every reader opens (the Python `mcap` reader's `make_reader(f).iter_messages()`
//! and `NonSeekingReader` included, which refuse a file that ends inside a record).
//!
//! How: the MCAP writer runs without seeking (`disable_seeking`), so each chunk is built in
//! memory and handed over whole, with its message indexes. It writes into [`Staging`], not
//! into the file; [`Committer::commit`] then writes what was staged, followed by a
//! provisional end — a `DataEnd`, a `Footer` that says "no summary" (summary offset 0) and
//! the closing magic — in one write at the end of what is already committed. The next
//! commit writes over that provisional end. A write to a regular file is not cut short by
//! a signal, so a SIGKILL leaves either the previous complete file or the new one. At
//! `finish` the writer's own data end, summary and footer replace the provisional end
//! (they are at least as long, so nothing of it is left behind).
//!
//! What this does not give: durability against power loss (nothing is `fsync`ed).

use std::io::{self, Seek, SeekFrom, Write};
use std::sync::{Arc, Mutex, PoisonError};

/// `DataEnd` (opcode 0x0F, length 4, no data-section CRC), `Footer` (opcode 0x02, length
/// 20: summary start 0 = no summary, summary-offset start 0, summary CRC 0), then the magic.
pub const PROVISIONAL_END: [u8; 50] = {
    let mut b = [0u8; 50];
    b[0] = 0x0F;
    b[1] = 4;
    b[13] = 0x02;
    b[14] = 20;
    let magic = *b"\x89MCAP0\r\n";
    let mut i = 0;
    while i < 8 {
        b[42 + i] = magic[i];
        i += 1;
    }
    b
};

/// The MCAP writer's output: bytes in memory until the next commit. Seeking is refused but
/// for asking the position, which is all a non-seeking MCAP writer does.
/// Not `Clone`: a copy would count its own position.
#[derive(Debug)]
pub struct Staging {
    bytes: Arc<Mutex<Vec<u8>>>,
    position: u64,
}

impl Write for Staging {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.bytes
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .extend_from_slice(buf);
        self.position += buf.len() as u64;
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Seek for Staging {
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        match to {
            SeekFrom::Current(0) => Ok(self.position),
            SeekFrom::Start(p) if p == self.position => Ok(p),
            _ => Err(io::Error::new(
                io::ErrorKind::Unsupported,
                "a recording is written without seeking",
            )),
        }
    }
}

/// The file side: writes what was staged after what is committed.
#[derive(Debug)]
pub struct Committer<W: Write + Seek> {
    out: W,
    staged: Arc<Mutex<Vec<u8>>>,
    /// Bytes of the file that are the writer's (the provisional end after them is not).
    committed: u64,
}

impl<W: Write + Seek> Committer<W> {
    /// A committer writing to `out` from its start, and the staging the MCAP writer gets.
    pub fn new(out: W) -> (Self, Staging) {
        let bytes = Arc::new(Mutex::new(Vec::new()));
        let staging = Staging {
            bytes: bytes.clone(),
            position: 0,
        };
        let committer = Self {
            out,
            staged: bytes,
            committed: 0,
        };
        (committer, staging)
    }

    /// Writes what was staged since the last commit, then the provisional end (unless
    /// `last`: the writer has written its own end). Nothing staged: nothing to do, which is
    /// the case for most messages (they wait in the chunk being built).
    pub fn commit(&mut self, last: bool) -> io::Result<()> {
        let mut staged = self.staged.lock().unwrap_or_else(PoisonError::into_inner);
        if staged.is_empty() {
            return Ok(());
        }
        let n = staged.len() as u64;
        if !last {
            staged.extend_from_slice(&PROVISIONAL_END);
        } else if staged.len() < PROVISIONAL_END.len() {
            // A writer's end is a DataEnd, a Footer and the magic at least: as long as the
            // provisional one. Shorter would leave part of it behind.
            return Err(io::Error::other("the MCAP writer's end is shorter than a footer"));
        }
        self.out.seek(SeekFrom::Start(self.committed))?;
        self.out.write_all(&staged)?;
        self.out.flush()?;
        self.committed += n;
        staged.clear();
        Ok(())
    }

    /// Bytes committed so far (the provisional end after them not counted).
    pub fn committed(&self) -> u64 {
        self.committed
    }

    /// The output, after the last commit.
    pub fn into_inner(self) -> W {
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    #[test]
    fn the_provisional_end_is_a_data_end_and_a_footer_without_summary() {
        let mut at = 0;
        for (op, len) in [(0x0Fu8, 4u64), (0x02, 20)] {
            assert_eq!(PROVISIONAL_END[at], op);
            let l = u64::from_le_bytes(PROVISIONAL_END[at + 1..at + 9].try_into().unwrap());
            assert_eq!(l, len);
            assert!(PROVISIONAL_END[at + 9..at + 9 + len as usize]
                .iter()
                .all(|b| *b == 0));
            at += 9 + len as usize;
        }
        assert_eq!(&PROVISIONAL_END[at..], b"\x89MCAP0\r\n");
    }

    #[test]
    fn each_commit_overwrites_the_provisional_end_and_the_last_replaces_it() {
        let (mut c, mut s) = Committer::new(Cursor::new(Vec::new()));
        c.commit(false).unwrap();
        assert!(c.out.get_ref().is_empty(), "nothing staged, nothing written");
        s.write_all(b"abc").unwrap();
        c.commit(false).unwrap();
        assert_eq!(c.out.get_ref()[..3], *b"abc");
        assert_eq!(c.out.get_ref()[3..], PROVISIONAL_END);
        s.write_all(b"de").unwrap();
        assert_eq!(s.stream_position().unwrap(), 5);
        assert!(s.seek(SeekFrom::Start(0)).is_err());
        c.commit(false).unwrap();
        assert_eq!(c.out.get_ref()[..5], *b"abcde");
        assert_eq!(c.out.get_ref()[5..], PROVISIONAL_END);
        let end = [7u8; 60];
        s.write_all(&end).unwrap();
        c.commit(true).unwrap();
        let file = c.into_inner().into_inner();
        assert_eq!(file.len(), 65);
        assert_eq!(file[5..], end);
    }
}
