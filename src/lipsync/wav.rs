//! WAV in and out, and the amplitude fallback: with audio alone (no phonemes), the jaw and
//! lips open with the loudness.

use super::clip::Clip;
use super::{err, LipsyncError, Result, UNITS};

/// Decoded audio: mono (channels averaged), samples in [-1, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct Audio {
    pub rate: u32,
    pub samples: Vec<f32>,
}

impl Audio {
    pub fn duration(&self) -> f64 {
        self.samples.len() as f64 / self.rate as f64
    }
}

/// A mono 16-bit PCM WAV file's bytes (the 44-byte canonical header, then the samples).
pub fn encode_wav(samples: &[i16], rate: u32) -> Vec<u8> {
    let data_len = (samples.len() * 2) as u32;
    let mut b = Vec::with_capacity(44 + samples.len() * 2);
    b.extend_from_slice(b"RIFF");
    b.extend_from_slice(&(36 + data_len).to_le_bytes());
    b.extend_from_slice(b"WAVEfmt ");
    b.extend_from_slice(&16u32.to_le_bytes()); // fmt chunk size
    b.extend_from_slice(&1u16.to_le_bytes()); // PCM
    b.extend_from_slice(&1u16.to_le_bytes()); // mono
    b.extend_from_slice(&rate.to_le_bytes());
    b.extend_from_slice(&(rate * 2).to_le_bytes()); // bytes per second
    b.extend_from_slice(&2u16.to_le_bytes()); // block align
    b.extend_from_slice(&16u16.to_le_bytes()); // bits per sample
    b.extend_from_slice(b"data");
    b.extend_from_slice(&data_len.to_le_bytes());
    for s in samples {
        b.extend_from_slice(&s.to_le_bytes());
    }
    b
}

/// Decode a WAV file's bytes: PCM 8, 16, 24 or 32 bits, or 32-bit float, any channel count.
/// `file` names it in errors.
pub fn decode_wav(bytes: &[u8], file: &str) -> Result<Audio> {
    let bad = |msg: &str| LipsyncError(format!("{file}: {msg}"));
    if bytes.len() < 12 || &bytes[0..4] != b"RIFF" || &bytes[8..12] != b"WAVE" {
        return Err(bad("not a WAV file (no RIFF/WAVE header)"));
    }
    let u16_at = |o: usize| u16::from_le_bytes([bytes[o], bytes[o + 1]]);
    let u32_at = |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let (mut fmt, mut data) = (None, None);
    let mut at = 12;
    while at + 8 <= bytes.len() {
        let (id, len) = (&bytes[at..at + 4], u32_at(at + 4) as usize);
        let body = at + 8;
        let end = body.checked_add(len).filter(|&e| e <= bytes.len());
        match id {
            b"fmt " => {
                let end = end.ok_or_else(|| bad("truncated fmt chunk"))?;
                if len < 16 {
                    return Err(bad("fmt chunk shorter than 16 bytes"));
                }
                let mut format = u16_at(body);
                if format == 0xFFFE && len >= 26 {
                    format = u16_at(body + 24); // WAVE_FORMAT_EXTENSIBLE: the sub-format's tag
                }
                fmt = Some((format, u16_at(body + 2), u32_at(body + 4), u16_at(body + 14)));
                at = end;
            }
            b"data" => {
                // A streamed file may leave the length too large: take what is there.
                let end = end.unwrap_or(bytes.len());
                data = Some(&bytes[body..end]);
                at = end;
            }
            _ => at = end.unwrap_or(bytes.len()),
        }
        at += at & 1; // chunks are padded to even lengths
    }
    let (format, channels, rate, bits) = fmt.ok_or_else(|| bad("no fmt chunk"))?;
    let data = data.ok_or_else(|| bad("no data chunk"))?;
    if channels == 0 || rate == 0 {
        return Err(bad(&format!("{channels} channels at {rate} Hz")));
    }
    let width = match (format, bits) {
        (1, 8) | (1, 16) | (1, 24) | (1, 32) | (3, 32) => bits as usize / 8,
        _ => {
            return Err(bad(&format!("unsupported sample format (tag {format}, {bits} bits): use PCM or 32-bit float")))
        }
    };
    let sample = |c: &[u8]| -> f32 {
        match (format, width) {
            (1, 1) => (c[0] as f32 - 128.0) / 128.0,
            (1, 2) => i16::from_le_bytes([c[0], c[1]]) as f32 / 32768.0,
            (1, 3) => (i32::from_le_bytes([0, c[0], c[1], c[2]]) >> 8) as f32 / 8_388_608.0,
            (1, _) => i32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f32 / 2_147_483_648.0,
            _ => f32::from_le_bytes([c[0], c[1], c[2], c[3]]),
        }
    };
    let frame = width * channels as usize;
    let samples: Vec<f32> = data
        .chunks_exact(frame)
        .map(|f| f.chunks_exact(width).map(sample).sum::<f32>() / channels as f32)
        .map(|s| if s.is_finite() { s.clamp(-1.0, 1.0) } else { 0.0 })
        .collect();
    if samples.is_empty() {
        return err(format!("{file}: no samples"));
    }
    Ok(Audio { rate, samples })
}

pub fn read_wav(path: &std::path::Path) -> Result<Audio> {
    let bytes = std::fs::read(path).map_err(|e| LipsyncError(format!("{}: {e}", path.display())))?;
    decode_wav(&bytes, &path.display().to_string())
}

/// How far the amplitude fallback opens each unit at full loudness.
pub const FALLBACK_UNITS: [(&str, f32); 2] = [("jaw_drop", 0.6), ("lips_part", 0.8)];

/// The amplitude fallback: at each frame (and the end) the RMS over one frame's window around
/// it, relative to the 95th percentile of those RMS values; below 10% of that the mouth is
/// shut, above it opens linearly to full at 100%: jaw_drop 0.6, lips_part 0.8 at most.
pub fn amplitude_clip(audio: &Audio, fps: f64) -> Clip {
    let duration = audio.duration();
    let mut times: Vec<f64> = (0..).map(|k| k as f64 / fps).take_while(|&t| t < duration - 1e-6).collect();
    times.push(duration);
    let rate = audio.rate as f64;
    let half = 0.5 / fps;
    let rms: Vec<f64> = times
        .iter()
        .map(|&t| {
            let a = (((t - half) * rate).floor().max(0.0) as usize).min(audio.samples.len());
            let b = (((t + half) * rate).ceil() as usize).clamp(a, audio.samples.len());
            let w = &audio.samples[a..b];
            if w.is_empty() {
                0.0
            } else {
                (w.iter().map(|&s| (s as f64) * (s as f64)).sum::<f64>() / w.len() as f64).sqrt()
            }
        })
        .collect();
    let mut sorted = rms.clone();
    sorted.sort_by(f64::total_cmp);
    let reference = sorted[((sorted.len() - 1) as f64 * 0.95).round() as usize];
    let cols: Vec<(usize, f32)> =
        FALLBACK_UNITS.iter().map(|&(n, w)| (UNITS.iter().position(|&u| u == n).expect("a unit"), w)).collect();
    let weights = rms
        .iter()
        .map(|&r| {
            let level = if reference > 0.0 { (r / reference).min(1.0) } else { 0.0 };
            let open = ((level - 0.1) / 0.9).max(0.0) as f32;
            let mut row = vec![0.0f32; UNITS.len()];
            for &(c, w) in &cols {
                row[c] = w * open;
            }
            row
        })
        .collect();
    Clip {
        names: UNITS.iter().map(|s| s.to_string()).collect(),
        times,
        weights,
        duration,
        fps,
        visemes: Vec::new(),
        source: "amplitude fallback (no phonemes: jaw_drop and lips_part follow the loudness)".into(),
    }
}
