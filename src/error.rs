//! The error every command returns: one line, naming the file and what is wrong. It sits at
//! the top with `runtime` and `jobs`, wrapping the lower layers' errors; nothing below them uses
//! it (files are written through `crate::fsio`).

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
    #[error(transparent)]
    Lipsync(#[from] crate::lipsync::LipsyncError),
    #[error("{0}")]
    Usage(String),
    #[error("{path}: {msg}")]
    Output { path: PathBuf, msg: String },
}

pub type Result<T> = std::result::Result<T, Error>;

pub fn usage(msg: impl Into<String>) -> Error {
    Error::Usage(msg.into())
}

/// Write `bytes` to `path` atomically ([`crate::fsio::write_atomic`]): a failure never
/// leaves a partial file behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::fsio::write_atomic(path, bytes).map_err(|e| Error::Output { path: e.path, msg: e.msg })
}

/// Encode an RGBA image as PNG and write it atomically.
pub fn write_png(path: &Path, img: &image::RgbaImage) -> Result<()> {
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|e| Error::Output { path: path.to_path_buf(), msg: e.to_string() })?;
    write_atomic(path, &bytes)
}
