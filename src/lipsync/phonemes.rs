//! Timed phonemes from files: horde's plain timing file and Papagayo/Moho switch files.
//!
//! Timing file (`.txt`, or any name not ending in `.dat`), one phoneme a line:
//!
//! ```text
//! # anything after '#' is a comment; blank lines are skipped
//! alphabet arpabet        # optional, before the first phoneme: arpabet (default), espeak, blair or viseme
//! 0.00  0.12  HH          # START END PHONEME, in seconds
//! 0.12  0.31  AH0
//! ```
//!
//! Times are finite, `0 <= START < END`, and each phoneme starts at or after the previous
//! one's end (a gap is silence). The clip lasts until the last END.
//!
//! Papagayo/Moho switch file (`.dat`): the first line is `MohoSwitch1`, then `FRAME PHONEME`
//! lines, FRAME counted from 1 at a stated rate (`--dat-fps`, default 24): the phoneme
//! starts at (FRAME - 1) / fps and holds until the next line's frame. The last line's phoneme
//! holds one frame (Papagayo ends with `rest`). Phonemes are Preston Blair names.

use super::{err, Result};
use std::path::Path;

/// Which names a phoneme file uses (the sections of `data/lipsync/visemes.toml`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Alphabet {
    /// ARPAbet as in the CMU dictionary (AA, AH0, HH, ...).
    Arpabet,
    /// espeak-ng's mnemonics (h, @, l, oU, _:, ...).
    Espeak,
    /// Preston Blair's mouth shapes (AI, E, O, U, etc, L, WQ, MBP, FV, rest): Papagayo, Moho.
    Blair,
    /// The viseme names themselves (sil, PP, FF, ...).
    Viseme,
}

impl Alphabet {
    pub const NAMES: [&'static str; 4] = ["arpabet", "espeak", "blair", "viseme"];

    pub fn parse(s: &str) -> Option<Alphabet> {
        Some(match s {
            "arpabet" => Alphabet::Arpabet,
            "espeak" => Alphabet::Espeak,
            "blair" => Alphabet::Blair,
            "viseme" => Alphabet::Viseme,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Alphabet::Arpabet => "arpabet",
            Alphabet::Espeak => "espeak",
            Alphabet::Blair => "blair",
            Alphabet::Viseme => "viseme",
        }
    }
}

/// One phoneme and its time span, in seconds.
#[derive(Clone, Debug, PartialEq)]
pub struct Phoneme {
    pub name: String,
    pub start: f64,
    pub end: f64,
    /// The line it came from (1-based), or 0 where it was not read from a file.
    pub line: usize,
}

/// A phoneme file's contents: its alphabet, its phonemes, and how long it lasts.
#[derive(Clone, Debug, PartialEq)]
pub struct PhonemeFile {
    pub alphabet: Alphabet,
    pub phonemes: Vec<Phoneme>,
    pub duration: f64,
}

/// Read a phoneme file: a switch file when the name ends in `.dat`, else a timing file.
pub fn load(path: &Path, dat_fps: f64) -> Result<PhonemeFile> {
    let text = std::fs::read_to_string(path).map_err(|e| super::LipsyncError(format!("{}: {e}", path.display())))?;
    let shown = path.display().to_string();
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("dat")) {
        parse_moho(&text, &shown, dat_fps)
    } else {
        parse_timing(&text, &shown)
    }
}

/// Parse a timing file's text; `file` names it in errors.
pub fn parse_timing(text: &str, file: &str) -> Result<PhonemeFile> {
    let mut alphabet = None;
    let mut phonemes: Vec<Phoneme> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let content = raw.split('#').next().unwrap_or("").trim();
        if content.is_empty() {
            continue;
        }
        let fields: Vec<&str> = content.split_whitespace().collect();
        if fields[0] == "alphabet" {
            if fields.len() != 2 {
                return err(format!("{file}:{line}: expected 'alphabet NAME' ({})", Alphabet::NAMES.join(", ")));
            }
            if alphabet.is_some() || !phonemes.is_empty() {
                return err(format!("{file}:{line}: 'alphabet' must come once, before the first phoneme"));
            }
            alphabet = Some(Alphabet::parse(fields[1]).ok_or_else(|| {
                super::LipsyncError(format!(
                    "{file}:{line}: unknown alphabet '{}' (known: {})",
                    fields[1],
                    Alphabet::NAMES.join(", ")
                ))
            })?);
            continue;
        }
        if fields.len() != 3 {
            return err(format!("{file}:{line}: expected 'START END PHONEME' (seconds), got '{content}'"));
        }
        let time = |s: &str, what: &str| -> Result<f64> {
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
                _ => err(format!("{file}:{line}: {what} '{s}' is not a time in seconds (finite, >= 0)")),
            }
        };
        let (start, end) = (time(fields[0], "start")?, time(fields[1], "end")?);
        if end <= start {
            return err(format!("{file}:{line}: end {end} is not after start {start}"));
        }
        if let Some(prev) = phonemes.last() {
            if start < prev.end - 1e-9 {
                return err(format!(
                    "{file}:{line}: starts at {start}, before the previous phoneme ends ({}, line {})",
                    prev.end, prev.line
                ));
            }
        }
        phonemes.push(Phoneme { name: fields[2].to_string(), start, end, line });
    }
    let Some(last) = phonemes.last() else {
        return err(format!("{file}: no phonemes (expected 'START END PHONEME' lines)"));
    };
    let duration = last.end;
    Ok(PhonemeFile { alphabet: alphabet.unwrap_or(Alphabet::Arpabet), phonemes, duration })
}

/// Parse a Papagayo/Moho switch file's text at `fps` frames per second; `file` names it.
pub fn parse_moho(text: &str, file: &str, fps: f64) -> Result<PhonemeFile> {
    if !(fps.is_finite() && fps > 0.0) {
        return err(format!("{file}: frame rate {fps} must be finite and > 0"));
    }
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim() == "MohoSwitch1" => {}
        Some((_, h)) => {
            return err(format!("{file}:1: expected the header 'MohoSwitch1', got '{}'", h.trim()));
        }
        None => return err(format!("{file}: empty (expected the header 'MohoSwitch1')")),
    }
    // (frame, phoneme, line) per switch; a later switch at the same frame replaces it.
    let mut switches: Vec<(u64, String, usize)> = Vec::new();
    for (i, raw) in lines {
        let line = i + 1;
        let content = raw.trim();
        if content.is_empty() {
            continue;
        }
        let fields: Vec<&str> = content.split_whitespace().collect();
        if fields.len() != 2 {
            return err(format!("{file}:{line}: expected 'FRAME PHONEME', got '{content}'"));
        }
        let frame: u64 = match fields[0].parse() {
            Ok(f) if f >= 1 => f,
            Ok(_) => return err(format!("{file}:{line}: frame 0: Moho frames count from 1")),
            Err(_) => return err(format!("{file}:{line}: frame '{}' is not a whole number >= 1", fields[0])),
        };
        if let Some(&(prev, _, prev_line)) = switches.last() {
            if frame < prev {
                return err(format!(
                    "{file}:{line}: frame {frame} comes before the previous switch's frame {prev} (line {prev_line})"
                ));
            }
            if frame == prev {
                switches.pop();
            }
        }
        switches.push((frame, fields[1].to_string(), line));
    }
    if switches.is_empty() {
        return err(format!("{file}: no switches after the header (expected 'FRAME PHONEME' lines)"));
    }
    let at = |frame: u64| (frame - 1) as f64 / fps;
    let phonemes: Vec<Phoneme> = switches
        .iter()
        .enumerate()
        .map(|(k, (frame, name, line))| {
            let end_frame = switches.get(k + 1).map_or(frame + 1, |next| next.0);
            Phoneme { name: name.clone(), start: at(*frame), end: at(end_frame), line: *line }
        })
        .collect();
    let duration = phonemes.last().map_or(0.0, |p| p.end);
    Ok(PhonemeFile { alphabet: Alphabet::Blair, phonemes, duration })
}
