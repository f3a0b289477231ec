//! The error every command returns: one line, naming the file and what is wrong.

use crate::asset::AssetError;
use crate::gpu::GpuError;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Asset(#[from] AssetError),
    #[error("vulkan: {0}")]
    Gpu(#[from] GpuError),
    #[error(transparent)]
    Bake(#[from] crate::bake::BakeError),
    #[error("{0}")]
    Usage(String),
    #[error("{path}: {msg}")]
    Output { path: PathBuf, msg: String },
}

pub type Result<T> = std::result::Result<T, Error>;

pub fn usage(msg: impl Into<String>) -> Error {
    Error::Usage(msg.into())
}

/// Write `bytes` to `path` through a temporary file in the same folder and a rename, so a
/// failure never leaves a partial file behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let err = |e: std::io::Error| Error::Output { path: path.to_path_buf(), msg: e.to_string() };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(Error::Output {
            path: path.to_path_buf(),
            msg: format!("folder {} does not exist", dir.display()),
        });
    }
    let name =
        path.file_name().ok_or_else(|| Error::Output { path: path.to_path_buf(), msg: "not a file name".into() })?;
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

/// Encode an RGBA image as PNG and write it atomically.
pub fn write_png(path: &Path, img: &image::RgbaImage) -> Result<()> {
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|e| Error::Output { path: path.to_path_buf(), msg: e.to_string() })?;
    write_atomic(path, &bytes)
}
