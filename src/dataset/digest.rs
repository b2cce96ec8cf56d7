//! What a marker records of a part ([`PartRecord`]: size, rows, SHA-256) and how it is
//! measured: hashed as it is written ([`Hashing`]) or read back ([`file_digest`]).

use sha2::{Digest, Sha256};
use std::io::{Read, Write};
use std::path::Path;

/// What a marker records of one part.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct PartRecord {
    /// Path relative to the dataset folder (`runs/part-000003.parquet`).
    pub path: String,
    /// Size \[bytes\].
    pub bytes: u64,
    /// Rows.
    pub rows: u64,
    /// SHA-256 of the file, hex.
    pub sha256: String,
}

/// A writer that hashes and counts what passes through it.
pub struct Hashing<W> {
    inner: W,
    hasher: Sha256,
    bytes: u64,
}

impl<W: Write> Hashing<W> {
    /// Wrap `inner`.
    pub fn new(inner: W) -> Self {
        Hashing {
            inner,
            hasher: Sha256::new(),
            bytes: 0,
        }
    }
    /// (inner writer, bytes written, SHA-256 hex).
    pub fn finish(self) -> (W, u64, String) {
        (self.inner, self.bytes, hex(&self.hasher.finalize()))
    }
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        self.bytes += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Lower-case hex of `b`.
pub fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// SHA-256 of `bytes`, hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// (size, SHA-256 hex) of the file at `path`.
pub fn file_digest(path: &Path) -> std::io::Result<(u64, String)> {
    let mut f = crate::sim::limits::open_regular(path).map_err(|r| match r {
        crate::sim::limits::ReadRefusal::Io(e) => e,
        crate::sim::limits::ReadRefusal::Refused(why) => {
            std::io::Error::new(std::io::ErrorKind::InvalidInput, why)
        }
    })?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut n_total = 0u64;
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
        n_total += n as u64;
    }
    Ok((n_total, hex(&h.finalize())))
}

/// The text of a dataset's JSON file (manifest, marker, claim), read as
/// [`crate::sim::limits::read_text_file`] reads: a FIFO, a device or a huge file in a
/// dataset is damage ([`crate::error::Error::Damaged`]), never a blocked or unbounded read.
pub fn read_dataset_text(path: &Path) -> crate::error::Result<String> {
    use crate::sim::limits::{read_text_file, ReadRefusal};
    read_text_file(path).map_err(|r| match r {
        ReadRefusal::Io(source) => crate::error::Error::io(path, source),
        ReadRefusal::Refused(why) => crate::error::Error::unreadable(path, why),
    })
}

/// Is this error of [`read_dataset_text`] "the file does not exist"?
pub fn is_not_found(e: &crate::error::Error) -> bool {
    matches!(e, crate::error::Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
}
