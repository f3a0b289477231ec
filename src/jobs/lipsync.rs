//! `horde lipsync`: a spoken line (text through espeak-ng, a phoneme file, or audio alone)
//! to a clip of face-unit weights. The work is in `crate::lipsync`; this checks the flags,
//! runs it, and writes the outputs once everything has succeeded: the clip as JSON, or as a
//! GLB of the model (the built-in humanoid, or `--model`) whose one animation, `lipsync`, is
//! the clip's morph-weight channel.

use crate::error::{usage, write_atomic, Result};
use crate::lipsync::{self, espeak, phonemes, wav, Alphabet, Coarticulation, UnitMap, VisemeTable};
use std::path::PathBuf;

pub struct LipsyncArgs {
    pub text: Option<String>,
    pub phonemes: Option<PathBuf>,
    pub wav: Option<PathBuf>,
    pub out: PathBuf,
    pub wav_out: Option<PathBuf>,
    pub fps: f64,
    pub dat_fps: f64,
    pub voice: String,
    pub rate: Option<u32>,
    pub map: Option<PathBuf>,
    /// For .glb output: the model whose morph targets the clip drives (`builtin:humanoid`
    /// when `None`).
    pub model: Option<String>,
}

pub fn run(a: &LipsyncArgs) -> Result<()> {
    if !(a.fps.is_finite() && a.fps > 0.0 && a.fps <= 240.0) {
        return Err(usage(format!("--fps {}: must be more than 0 and at most 240", a.fps)));
    }
    let glb = match a.out.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
        Some("json") => false,
        Some("glb") => true,
        _ => return Err(usage(format!("{}: --out must end in .json or .glb", a.out.display()))),
    };
    if a.model.is_some() && !glb {
        return Err(usage("--model names the model a .glb clip is written with: give it with --out OUT.glb"));
    }
    if a.text.is_some() && (a.phonemes.is_some() || a.wav.is_some()) {
        return Err(usage("--text makes its own timing and audio: give it without --phonemes or --wav"));
    }
    if a.text.is_none() && a.phonemes.is_none() && a.wav.is_none() {
        return Err(usage("give --text \"...\", --phonemes FILE or --wav FILE"));
    }
    if a.wav_out.is_some() && a.text.is_none() {
        return Err(usage("--wav-out writes the audio espeak-ng synthesises: it needs --text"));
    }
    // Both outputs' folders checked first, so a missing one never leaves the other written.
    for p in std::iter::once(&a.out).chain(&a.wav_out) {
        let dir = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
        if !dir.is_dir() {
            return Err(usage(format!("{}: folder {} does not exist", p.display(), dir.display())));
        }
    }
    let map = a.map.as_deref().map(UnitMap::load).transpose()?;
    let model = match glb {
        true => Some(crate::asset::load(a.model.as_deref().unwrap_or("builtin:humanoid"))?),
        false => None,
    };
    let table = VisemeTable::builtin();
    let coart = Coarticulation::builtin();

    let mut audio_bytes = None;
    let mut clip = if let Some(text) = &a.text {
        let s = espeak::synthesize(text, &a.voice, a.rate)?;
        let mut clip = lipsync::clip_from_phonemes(
            &s.phonemes,
            Alphabet::Espeak,
            s.duration(),
            a.fps,
            &table,
            &coart,
            &format!("espeak-ng (text {text:?})"),
        )?;
        clip.source = format!("espeak-ng, voice {}", a.voice);
        audio_bytes = a.wav_out.as_ref().map(|_| wav::encode_wav(&s.samples, s.rate));
        clip
    } else if let Some(path) = &a.phonemes {
        let file = phonemes::load(path, a.dat_fps)?;
        let duration = match &a.wav {
            None => file.duration,
            Some(w) => {
                let audio = wav::read_wav(w)?;
                if file.duration > audio.duration() + 1.0 / a.fps {
                    return Err(usage(format!(
                        "{}: phonemes run to {:.3} s, past the end of {} ({:.3} s)",
                        path.display(),
                        file.duration,
                        w.display(),
                        audio.duration()
                    )));
                }
                audio.duration()
            }
        };
        let shown = path.display().to_string();
        let mut clip =
            lipsync::clip_from_phonemes(&file.phonemes, file.alphabet, duration, a.fps, &table, &coart, &shown)?;
        clip.source = format!("{shown} ({})", file.alphabet.name());
        clip
    } else {
        let w = a.wav.as_ref().expect("checked above");
        eprintln!("lipsync: no phonemes, so the amplitude fallback: jaw_drop and lips_part follow the loudness");
        wav::amplitude_clip(&wav::read_wav(w)?, a.fps)
    };
    if let Some(m) = &map {
        clip = m.apply(&clip);
    }
    let bytes = match model {
        Some(m) => glb_bytes(&clip, m)?,
        None => clip.to_json(),
    };
    if let (Some(path), Some(bytes)) = (&a.wav_out, &audio_bytes) {
        write_atomic(path, bytes)?;
    }
    write_atomic(&a.out, &bytes)?;
    println!(
        "lipsync: {:.3} s, {} viseme keys, {} weight keys ({} channels) at {} fps -> {}{}",
        clip.duration,
        clip.visemes.len(),
        clip.times.len(),
        clip.names.len(),
        clip.fps,
        a.out.display(),
        a.wav_out.as_ref().map_or(String::new(), |p| format!(", audio -> {}", p.display()))
    );
    Ok(())
}

/// The GLB of `model` (mesh, skin, materials, textures) with one animation, `lipsync`: the
/// clip's morph-weight channel on the mesh whose targets the clip names. The model's own
/// clips are left out, so a viewer plays the lip sync.
fn glb_bytes(clip: &lipsync::Clip, mut model: crate::asset::Model) -> Result<Vec<u8>> {
    let anim = lipsync::morph_clip(clip, &mut model, "lipsync")?;
    model.clips = vec![anim];
    model.validate()?;
    Ok(crate::asset::export::to_glb_bytes(&model))
}
