//! The container every baked file shares (`.hva`, `.hia`): an 8-byte magic, a u32 format
//! version, the body, and an FNV-1a 64 checksum of everything before it; little-endian
//! throughout. Writing helpers, and a reader whose errors name the file.

use super::{fnv1a, BakeError};
use std::path::Path;

/// A file's first bytes: its magic and format version.
pub(crate) fn header(magic: &[u8; 8], version: u32, capacity: usize) -> Vec<u8> {
    let mut b = Vec::with_capacity(capacity + 20);
    b.extend_from_slice(magic);
    put_u32(&mut b, version);
    b
}

pub(crate) fn put_u32(b: &mut Vec<u8>, x: u32) {
    b.extend_from_slice(&x.to_le_bytes());
}

/// A name: its byte length (u32), then its UTF-8 bytes zero-padded to 4 bytes.
pub(crate) fn put_name(b: &mut Vec<u8>, name: &str) {
    put_u32(b, name.len() as u32);
    b.extend_from_slice(name.as_bytes());
    b.resize(b.len().div_ceil(4) * 4, 0);
}

/// Append the checksum of everything so far: the file is complete.
pub(crate) fn seal(mut b: Vec<u8>) -> Vec<u8> {
    let sum = fnv1a(&b);
    b.extend_from_slice(&sum.to_le_bytes());
    b
}

/// Check a file's magic, length, version and checksum, in that order (so a file of another
/// version says so rather than failing its checksum), and return a reader of its body after
/// the version. `what` names the kind of file in the bad-magic error.
pub(crate) fn open<'a>(
    bytes: &'a [u8],
    path: &'a Path,
    magic: &[u8; 8],
    what: &str,
    version: u32,
) -> Result<Reader<'a>, BakeError> {
    let bad = |m: String| BakeError::file(path, m);
    if bytes.len() < 8 || &bytes[..8] != magic {
        return Err(bad(format!("not a horde {what} (bad magic)")));
    }
    if bytes.len() < 20 {
        return Err(bad(format!("truncated: {} bytes, too short for a version and a checksum", bytes.len())));
    }
    let (body, tail) = bytes.split_at(bytes.len() - 8);
    let mut r = Reader { b: body, at: 8, path };
    let v = r.u32()?;
    if v != version {
        return Err(bad(format!("format version {v}; this horde reads version {version}")));
    }
    if fnv1a(body) != u64::from_le_bytes(tail.try_into().unwrap()) {
        return Err(bad("checksum mismatch (truncated or corrupted)".into()));
    }
    Ok(r)
}

/// A little-endian cursor over a file's body; reads past the end are errors naming the byte.
pub(crate) struct Reader<'a> {
    b: &'a [u8],
    at: usize,
    path: &'a Path,
}

impl<'a> Reader<'a> {
    pub fn bytes(&mut self, n: usize) -> Result<&'a [u8], BakeError> {
        let at = self.at;
        let s = self
            .b
            .get(at..at.saturating_add(n))
            .ok_or_else(|| BakeError::file(self.path, format!("truncated at byte {at}")))?;
        self.at += n;
        Ok(s)
    }

    pub fn u32(&mut self) -> Result<u32, BakeError> {
        Ok(u32::from_le_bytes(self.bytes(4)?.try_into().unwrap()))
    }

    pub fn u64(&mut self) -> Result<u64, BakeError> {
        Ok(self.u32()? as u64 | (self.u32()? as u64) << 32)
    }

    pub fn f32(&mut self) -> Result<f32, BakeError> {
        Ok(f32::from_bits(self.u32()?))
    }

    /// A name as [`put_name`] writes it; `what` says whose, in the error.
    pub fn name(&mut self, what: &str) -> Result<String, BakeError> {
        let len = self.u32()? as usize;
        let padded = self.bytes(len.div_ceil(4).saturating_mul(4))?;
        let s = std::str::from_utf8(&padded[..len])
            .map_err(|_| BakeError::file(self.path, format!("{what}: name is not UTF-8")))?;
        Ok(s.to_string())
    }

    /// Bytes of the body not read yet.
    pub fn left(&self) -> usize {
        self.b.len() - self.at
    }

    /// The rest of the body, consumed.
    pub fn rest(&mut self) -> &'a [u8] {
        let s = &self.b[self.at..];
        self.at = self.b.len();
        s
    }
}
