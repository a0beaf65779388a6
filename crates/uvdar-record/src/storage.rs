// SPDX-License-Identifier: MIT OR Apache-2.0
//! Where recordings go: a directory on the SD card, or (in tests) anything that behaves like one.

use std::fs::File;
use std::io::{self, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// A byte sink the MCAP writer can seek in (it patches chunk headers).
pub trait Sink: Write + Seek + Send {}
impl<T: Write + Seek + Send> Sink for T {}

/// A place that creates recording files and knows its free space.
pub trait Storage: Send {
    /// Creates (truncating) the file `name`.
    fn create(&mut self, name: &str) -> io::Result<Box<dyn Sink>>;
    /// Bytes available to us on the file system.
    fn free_bytes(&self) -> io::Result<u64>;
    /// The path `name` has (for messages and summaries).
    fn path_of(&self, name: &str) -> PathBuf;
}

/// Recordings in a directory; `flush` on a file does `fdatasync` when `sync` is set.
#[derive(Debug, Clone)]
pub struct DirStorage {
    dir: PathBuf,
    sync: bool,
}

impl DirStorage {
    /// Uses `dir` (created if missing).
    pub fn new(dir: &Path, sync: bool) -> io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        Ok(Self {
            dir: dir.to_owned(),
            sync,
        })
    }
}

impl Storage for DirStorage {
    fn create(&mut self, name: &str) -> io::Result<Box<dyn Sink>> {
        // O_EXCL: an existing file is never truncated (the caller picks another name).
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(self.dir.join(name))?;
        Ok(Box::new(SyncFile {
            file,
            sync: self.sync,
        }))
    }

    fn free_bytes(&self) -> io::Result<u64> {
        let st = nix::sys::statvfs::statvfs(&self.dir).map_err(io::Error::from)?;
        // f_bavail: blocks available to unprivileged users (the daemon's user), in f_frsize units.
        #[allow(clippy::useless_conversion)] // the field widths differ between 32- and 64-bit libc
        let bytes = u64::from(st.blocks_available()).saturating_mul(u64::from(st.fragment_size()));
        Ok(bytes)
    }

    fn path_of(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }
}

/// A file whose `flush` reaches the medium: the MCAP writer flushes once per flush interval, so a
/// power cut loses at most that much.
#[derive(Debug)]
struct SyncFile {
    file: File,
    sync: bool,
}

impl Write for SyncFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        if self.sync {
            self.file.sync_data()?;
        }
        Ok(())
    }
}

impl Seek for SyncFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.file.seek(pos)
    }
}

/// Wraps a sink and publishes its size (highest position written), for rotation by size.
pub(crate) struct Counted<S> {
    inner: S,
    pos: u64,
    size: Arc<AtomicU64>,
}

impl<S> Counted<S> {
    pub(crate) fn new(inner: S) -> (Self, Arc<AtomicU64>) {
        let size = Arc::new(AtomicU64::new(0));
        (
            Self {
                inner,
                pos: 0,
                size: Arc::clone(&size),
            },
            size,
        )
    }
}

impl<S: Write> Write for Counted<S> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.pos += n as u64;
        self.size.fetch_max(self.pos, Ordering::Relaxed);
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

impl<S: Seek> Seek for Counted<S> {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.pos = self.inner.seek(pos)?;
        Ok(self.pos)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dir_storage_creates_files_and_reports_space() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut st = DirStorage::new(&dir.path().join("sub"), true).expect("storage");
        let mut f = st.create("a.mcap").expect("create");
        f.write_all(b"hello").expect("write");
        f.flush().expect("flush syncs");
        assert_eq!(std::fs::read(st.path_of("a.mcap")).expect("read"), b"hello");
        assert!(st.free_bytes().expect("statvfs") > 0);
    }

    #[test]
    fn counted_tracks_the_high_water_mark_across_seeks() {
        let (mut c, size) = Counted::new(io::Cursor::new(Vec::new()));
        c.write_all(&[0; 100]).expect("write");
        c.seek(SeekFrom::Start(10)).expect("seek");
        c.write_all(&[1; 5]).expect("write");
        assert_eq!(size.load(Ordering::Relaxed), 100);
        c.seek(SeekFrom::End(0)).expect("seek");
        c.write_all(&[2; 3]).expect("write");
        assert_eq!(size.load(Ordering::Relaxed), 103);
    }
}
