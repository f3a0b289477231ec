//! Phonemes to visemes: the 15-viseme set and the table in `data/lipsync/visemes.toml`.

use super::{err, Alphabet, LipsyncError, Phoneme, Result};
use std::collections::BTreeMap;

/// The reduced viseme set common in game engines (Oculus/Meta's 15).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Viseme {
    Sil,
    PP,
    FF,
    TH,
    DD,
    Kk,
    CH,
    SS,
    Nn,
    RR,
    Aa,
    E,
    Ih,
    Oh,
    Ou,
}

impl Viseme {
    pub const ALL: [Viseme; 15] = [
        Viseme::Sil,
        Viseme::PP,
        Viseme::FF,
        Viseme::TH,
        Viseme::DD,
        Viseme::Kk,
        Viseme::CH,
        Viseme::SS,
        Viseme::Nn,
        Viseme::RR,
        Viseme::Aa,
        Viseme::E,
        Viseme::Ih,
        Viseme::Oh,
        Viseme::Ou,
    ];

    pub fn name(self) -> &'static str {
        ["sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "ih", "oh", "ou"][self as usize]
    }

    pub fn parse(s: &str) -> Option<Viseme> {
        Viseme::ALL.into_iter().find(|v| v.name() == s)
    }
}

/// What a phoneme shows: a viseme, or the previous phoneme's ("prev" in the table).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shows {
    Viseme(Viseme),
    Prev,
}

/// A viseme held over a span of time, with the phonemes it came from (space-separated).
#[derive(Clone, Debug, PartialEq)]
pub struct VisemeKey {
    pub start: f64,
    pub end: f64,
    pub viseme: Viseme,
    pub phonemes: String,
}

/// The phoneme-to-viseme table, one map per alphabet.
#[derive(Clone, Debug)]
pub struct VisemeTable {
    pub espeak: BTreeMap<String, Shows>,
    pub arpabet: BTreeMap<String, Shows>,
    pub blair: BTreeMap<String, Shows>,
}

/// The table shipped in `data/lipsync/visemes.toml`.
pub const BUILTIN_TABLE: &str = include_str!("../../data/lipsync/visemes.toml");

impl VisemeTable {
    /// The shipped table.
    pub fn builtin() -> VisemeTable {
        VisemeTable::parse(BUILTIN_TABLE, "data/lipsync/visemes.toml").expect("the shipped viseme table is valid")
    }

    /// Parse a table in the format of `data/lipsync/visemes.toml`; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<VisemeTable> {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Raw {
            espeak: BTreeMap<String, String>,
            arpabet: BTreeMap<String, String>,
            blair: BTreeMap<String, String>,
        }
        let raw: Raw =
            toml::from_str(text).map_err(|e| LipsyncError(format!("{file}: {}", e.message().replace('\n', " "))))?;
        let section = |name: &str, m: BTreeMap<String, String>| -> Result<BTreeMap<String, Shows>> {
            m.into_iter()
                .map(|(k, v)| {
                    let shows = match v.as_str() {
                        "prev" => Shows::Prev,
                        _ => Shows::Viseme(Viseme::parse(&v).ok_or_else(|| {
                            LipsyncError(format!(
                                "{file}: [{name}] '{k}' = '{v}': not a viseme ({}) nor \"prev\"",
                                Viseme::ALL.map(Viseme::name).join(", ")
                            ))
                        })?),
                    };
                    Ok((k, shows))
                })
                .collect()
        };
        Ok(VisemeTable {
            espeak: section("espeak", raw.espeak)?,
            arpabet: section("arpabet", raw.arpabet)?,
            blair: section("blair", raw.blair)?,
        })
    }

    /// What `name` shows in `alphabet`, by the lookup rules at the top of the table's file.
    pub fn lookup(&self, name: &str, alphabet: Alphabet) -> Option<Shows> {
        match alphabet {
            Alphabet::Viseme => Viseme::parse(name).map(Shows::Viseme),
            Alphabet::Arpabet => {
                let upper = name.to_ascii_uppercase();
                self.arpabet.get(&upper).or_else(|| self.arpabet.get(upper.trim_end_matches(['0', '1', '2']))).copied()
            }
            Alphabet::Blair => self
                .blair
                .get(name)
                .or_else(|| self.blair.iter().find(|(k, _)| k.eq_ignore_ascii_case(name)).map(|(_, v)| v))
                .copied(),
            Alphabet::Espeak => {
                if name.starts_with('_') {
                    return Some(Shows::Viseme(Viseme::Sil));
                }
                // The longest prefix (on character boundaries) that the table has.
                let mut end = name.len();
                while end > 0 {
                    if let Some(s) = self.espeak.get(&name[..end]) {
                        return Some(*s);
                    }
                    end = name[..end].char_indices().last().map_or(0, |(i, _)| i);
                }
                None
            }
        }
    }

    /// Timed phonemes to viseme keys covering `[0, duration]`: gaps and the tail are `sil`,
    /// neighbours showing the same viseme merge into one key, and "prev" phonemes lengthen
    /// the key before them. Keys past `duration` are cut there. `source` names the input in
    /// errors (with the phoneme's line where it has one).
    pub fn keys(
        &self,
        phonemes: &[Phoneme],
        alphabet: Alphabet,
        duration: f64,
        source: &str,
    ) -> Result<Vec<VisemeKey>> {
        const EPS: f64 = 1e-9;
        let mut keys: Vec<VisemeKey> = Vec::new();
        let push = |keys: &mut Vec<VisemeKey>, start: f64, end: f64, viseme: Viseme, phoneme: &str| {
            if let Some(last) = keys.last_mut() {
                if last.viseme == viseme && (last.end - start).abs() < EPS {
                    last.end = end;
                    last.phonemes.push(' ');
                    last.phonemes.push_str(phoneme);
                    return;
                }
            }
            keys.push(VisemeKey { start, end, viseme, phonemes: phoneme.to_string() });
        };
        let mut cursor = 0.0f64;
        for p in phonemes {
            if p.end <= p.start + EPS || p.start >= duration - EPS {
                continue;
            }
            let shows = self.lookup(&p.name, alphabet).ok_or_else(|| {
                let at = if p.line > 0 { format!("{source}:{}", p.line) } else { source.to_string() };
                LipsyncError(format!(
                    "{at}: phoneme '{}' is not in the {} table (data/lipsync/visemes.toml)",
                    p.name,
                    alphabet.name()
                ))
            })?;
            if p.start > cursor + EPS {
                push(&mut keys, cursor, p.start, Viseme::Sil, "");
            }
            let start = p.start.max(cursor);
            let end = p.end.min(duration);
            match shows {
                Shows::Viseme(v) => push(&mut keys, start, end, v, &p.name),
                Shows::Prev => match keys.last_mut() {
                    Some(last) if (last.end - start).abs() < EPS => {
                        last.end = end;
                        last.phonemes.push(' ');
                        last.phonemes.push_str(&p.name);
                    }
                    _ => push(&mut keys, start, end, Viseme::Sil, &p.name),
                },
            }
            cursor = end;
        }
        if duration > cursor + EPS {
            push(&mut keys, cursor, duration, Viseme::Sil, "");
        }
        if keys.is_empty() {
            return err(format!("{source}: nothing to animate (duration {duration} s)"));
        }
        for k in &mut keys {
            k.phonemes = k.phonemes.split_whitespace().collect::<Vec<_>>().join(" ");
        }
        Ok(keys)
    }
}
