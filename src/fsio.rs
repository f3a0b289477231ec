//! Writing files so that nothing half-written is ever left behind. At the bottom of the
//! layers (no horde module below it), for the baker's caches and the commands' outputs alike.

use std::path::{Path, PathBuf};

/// A file that could not be written: its path and why.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {msg}", path = path.display())]
pub struct WriteError {
    pub path: PathBuf,
    pub msg: String,
}

/// Write `bytes` to `path` through a temporary file in the same folder and a rename, so a
/// failure never leaves a partial file behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let err = |e: std::io::Error| WriteError { path: path.to_path_buf(), msg: e.to_string() };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(WriteError { path: path.to_path_buf(), msg: format!("folder {} does not exist", dir.display()) });
    }
    let name =
        path.file_name().ok_or_else(|| WriteError { path: path.to_path_buf(), msg: "not a file name".into() })?;
    // Unique per process and per call, so concurrent writers of one path never share a
    // temporary file (the last rename wins, and every rename moves a complete file).
    static SERIAL: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let serial = SERIAL.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{}.tmp{}-{serial}", name.to_string_lossy(), std::process::id()));
    std::fs::write(&tmp, bytes).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(e)
    })
}
