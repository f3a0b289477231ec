//! Accessor decoding for the glTF importer, with explicit bounds checks: the `gltf` crate's
//! readers trust byte offsets, so every view, stride, count and sparse substitution is checked
//! here before a byte is read. A child of `gltf_import` (it reads the importer's context).

use super::{Ctx, MAX_ACCESSOR_COUNT};
use crate::asset::Result;
use gltf::accessor::{DataType, Dimensions};

/// Accessor contents widened to f64 (exact for every glTF component type, u32 included).
pub(super) struct Raw {
    comps: usize,
    ty: DataType,
    normalized: bool,
    data: Vec<f64>,
}

impl<'a> Ctx<'a> {
    /// The bytes of a buffer view, checked against its buffer.
    pub(super) fn view_bytes(&self, view: &gltf::buffer::View) -> Result<&'a [u8]> {
        let b = view.buffer().index();
        let data: &'a [u8] = self.buffers.get(b).map(|d| &d.0[..]).unwrap_or(&[]);
        let (start, len) = (view.offset(), view.length());
        let end = start.checked_add(len).filter(|&e| e <= data.len());
        end.map(|e| &data[start..e]).ok_or_else(|| {
            let i = view.index();
            self.err(format!(
                "buffer view {i} (bytes {start}..+{len}) points outside buffer {b} ({} bytes)",
                data.len()
            ))
        })
    }

    /// Decode `count` elements of `comps` components starting `offset` bytes into a view.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn read_strided(
        &self,
        what: &str,
        view: &gltf::buffer::View,
        offset: usize,
        count: usize,
        comps: usize,
        ty: DataType,
        out: &mut [f64],
    ) -> Result<()> {
        let bytes = self.view_bytes(view)?;
        let csize = ty.size();
        let elem = comps * csize;
        let stride = view.stride().unwrap_or(elem);
        if stride < elem {
            return Err(self.err(format!("{what}: byteStride {stride} is smaller than its element ({elem} bytes)")));
        }
        let need = stride.checked_mul(count - 1).and_then(|n| n.checked_add(elem)).and_then(|n| n.checked_add(offset));
        if need.is_none_or(|n| n > bytes.len()) {
            let v = view.index();
            let b = view.buffer().index();
            return Err(self.err(format!(
                "{what} points outside buffer view {v} of buffer {b}: {count} x {stride} bytes from offset {offset}, view has {} bytes",
                bytes.len()
            )));
        }
        for (i, o) in out.chunks_exact_mut(comps).take(count).enumerate() {
            let at = offset + i * stride;
            for (c, v) in o.iter_mut().enumerate() {
                *v = component(&bytes[at + c * csize..], ty);
            }
        }
        Ok(())
    }

    /// Read any accessor (dense, sparse, or view-less zeros) into f64 components.
    pub(super) fn read_raw(&self, acc: &gltf::Accessor) -> Result<Raw> {
        let what = format!("accessor {}", acc.index());
        let (count, ty) = (acc.count(), acc.data_type());
        let comps = match acc.dimensions() {
            // Only MAT4 f32 is ever read (inverse bind matrices): no column padding to handle.
            Dimensions::Mat2 | Dimensions::Mat3 => {
                return Err(self.err(format!("{what}: MAT2/MAT3 accessors are not supported")))
            }
            d => d.multiplicity(),
        };
        if count == 0 || count > MAX_ACCESSOR_COUNT {
            return Err(self.err(format!("{what}: count {count} is out of range")));
        }
        let mut data = vec![0.0; count * comps];
        if let Some(view) = acc.view() {
            self.read_strided(&what, &view, acc.offset(), count, comps, ty, &mut data)?;
        }
        if let Some(sparse) = acc.sparse() {
            self.apply_sparse(&what, &sparse, count, comps, ty, &mut data)?;
        }
        Ok(Raw { comps, ty, normalized: acc.normalized(), data })
    }

    /// Overwrite the elements a sparse accessor substitutes.
    pub(super) fn apply_sparse(
        &self,
        what: &str,
        sparse: &gltf::accessor::sparse::Sparse,
        count: usize,
        comps: usize,
        ty: DataType,
        data: &mut [f64],
    ) -> Result<()> {
        use gltf::accessor::sparse::IndexType;
        let n = sparse.count();
        if n == 0 || n > count {
            return Err(self.err(format!("{what}: sparse count {n} is out of range")));
        }
        let (ind, val) = (sparse.indices(), sparse.values());
        let ity = match ind.index_type() {
            IndexType::U8 => DataType::U8,
            IndexType::U16 => DataType::U16,
            IndexType::U32 => DataType::U32,
        };
        let mut idx = vec![0.0; n];
        let mut vals = vec![0.0; n * comps];
        let swhat = format!("{what} (sparse)");
        self.read_strided(&swhat, &ind.view(), ind.offset(), n, 1, ity, &mut idx)?;
        self.read_strided(&swhat, &val.view(), val.offset(), n, comps, ty, &mut vals)?;
        for (&i, v) in idx.iter().zip(vals.chunks_exact(comps)) {
            let i = i as usize;
            if i >= count {
                return Err(self.err(format!("{swhat}: index {i} >= count {count}")));
            }
            data[i * comps..(i + 1) * comps].copy_from_slice(v);
        }
        Ok(())
    }

    /// Float data of the given shape: f32 as is, normalised integers decoded per the spec
    /// (when `norm_ok`). Rejects non-finite values, which nothing downstream can use.
    pub(super) fn floats(&self, acc: &gltf::Accessor, dims: Dimensions, what: &str, norm_ok: bool) -> Result<Vec<f32>> {
        let raw = self.read_raw(acc)?;
        let int_ok = norm_ok && raw.normalized && raw.ty != DataType::U32;
        if acc.dimensions() != dims || (raw.ty != DataType::F32 && !int_ok) {
            let want = if norm_ok { "float or normalized integer" } else { "float" };
            return Err(self.err(format!(
                "{what}: accessor {} is {:?} {:?}{}; expected {want} {dims:?}",
                acc.index(),
                raw.ty,
                acc.dimensions(),
                if raw.normalized { " (normalized)" } else { "" }
            )));
        }
        let out: Vec<f32> = raw.data.iter().map(|&v| denormalize(v, raw.ty)).collect();
        if let Some(k) = out.iter().position(|v| !v.is_finite()) {
            let msg = format!("{what}: accessor {} has a non-finite value at element {}", acc.index(), k / raw.comps);
            return Err(self.err(msg));
        }
        Ok(out)
    }

    /// Unsigned integer data (indices, joints) of the given shape and allowed component types.
    pub(super) fn uints(
        &self,
        acc: &gltf::Accessor,
        dims: Dimensions,
        what: &str,
        allowed: &[DataType],
    ) -> Result<Vec<u32>> {
        let raw = self.read_raw(acc)?;
        if acc.dimensions() != dims || !allowed.contains(&raw.ty) {
            return Err(self.err(format!(
                "{what}: accessor {} is {:?} {:?}; expected {allowed:?} {dims:?}",
                acc.index(),
                raw.ty,
                acc.dimensions()
            )));
        }
        Ok(raw.data.iter().map(|&v| v as u32).collect())
    }
}

/// One little-endian component. `b` holds at least `ty.size()` bytes (checked by the caller).
pub(super) fn component(b: &[u8], ty: DataType) -> f64 {
    match ty {
        DataType::I8 => b[0] as i8 as f64,
        DataType::U8 => b[0] as f64,
        DataType::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
        DataType::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
        DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
    }
}

/// glTF normalised-integer decoding (spec 3.11 "Animations", table of `f = max(c / 127, -1)`
/// etc.); floats pass through.
pub(super) fn denormalize(v: f64, ty: DataType) -> f32 {
    match ty {
        DataType::I8 => (v / 127.0).max(-1.0) as f32,
        DataType::U8 => (v / 255.0) as f32,
        DataType::I16 => (v / 32767.0).max(-1.0) as f32,
        DataType::U16 => (v / 65535.0) as f32,
        _ => v as f32,
    }
}
