//! Facial expressions and visemes as weighted sums of the built-in face's muscle units
//! ([`crate::asset::builtin::face::UNITS`]), defined in data: `data/face.toml` (embedded), or
//! any file of the same shape:
//!
//! ```toml
//! [expressions]
//! smile = { lip_corner_puller_left = 1.0, lip_corner_puller_right = 1.0, cheek_raiser = 0.7 }
//! [visemes]
//! aa = { jaw_drop = 0.9, lips_part = 0.5 }
//! ```
//!
//! Weights lie in [0, 1]; units not named are 0. `[visemes]`, when present, must define
//! exactly the 15 of [`VISEMES`]. Errors are one line naming the file, the line and the
//! unknown unit, viseme or bad weight.

use super::builtin::face::UNITS;
use super::{AssetError, Result};
use std::path::Path;
use std::sync::OnceLock;

/// The 15-viseme set common in game engines (Oculus / Meta naming).
pub const VISEMES: [&str; 15] =
    ["sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "ih", "oh", "ou"];

/// The built-in table, `data/face.toml`.
pub const BUILTIN_TOML: &str = include_str!("../../data/face.toml");

/// A named shape: (unit index into [`UNITS`], weight) for each unit it names, in name order.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    pub name: String,
    pub units: Vec<(usize, f32)>,
}

impl Shape {
    /// One weight per unit of [`UNITS`] (0 for units the shape does not name).
    pub fn weights(&self) -> Vec<f32> {
        let mut w = vec![0.0; UNITS.len()];
        for &(u, x) in &self.units {
            w[u] = x;
        }
        w
    }
}

/// Expressions and visemes, each list in name order.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct FaceTable {
    pub expressions: Vec<Shape>,
    pub visemes: Vec<Shape>,
}

impl FaceTable {
    /// The built-in table (parsed once; a test checks it parses).
    pub fn builtin() -> &'static FaceTable {
        static T: OnceLock<FaceTable> = OnceLock::new();
        T.get_or_init(|| FaceTable::parse(BUILTIN_TOML, Path::new("data/face.toml")).expect("data/face.toml is valid"))
    }

    /// Read a table from a file.
    pub fn load(path: &Path) -> Result<FaceTable> {
        let text =
            std::fs::read_to_string(path).map_err(|source| AssetError::Io { path: path.to_path_buf(), source })?;
        FaceTable::parse(&text, path)
    }

    /// Parse a table; `origin` names the file in errors.
    pub fn parse(text: &str, origin: &Path) -> Result<FaceTable> {
        let err = |line: usize, msg: String| AssetError::invalid(origin, format!("line {line}: {msg}"));
        // The line of the first `key =` at or after line `from` (1-based), for messages.
        let line_of = |key: &str, from: usize| {
            text.lines()
                .enumerate()
                .skip(from.saturating_sub(1))
                .find(|(_, l)| {
                    let t = l.trim_start().trim_start_matches('"');
                    t.starts_with(key) && t[key.len()..].trim_start().starts_with(['=', '"'])
                })
                .map_or(from, |(i, _)| i + 1)
        };
        let doc: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            let line = e.span().map_or(0, |s| text[..s.start.min(text.len())].lines().count().max(1));
            err(line, e.message().trim().replace('\n', ": "))
        })?;
        let mut out = FaceTable::default();
        for (section, v) in &doc {
            let sline = text.lines().position(|l| l.trim() == format!("[{section}]")).map_or(1, |i| i + 1);
            let Some(tab) = v.as_table() else {
                return Err(err(sline, format!("'{section}' must be a table")));
            };
            let list = match section.as_str() {
                "expressions" => &mut out.expressions,
                "visemes" => &mut out.visemes,
                _ => {
                    return Err(err(sline, format!("unknown table [{section}] (expected [expressions] and [visemes])")))
                }
            };
            for (name, shape) in tab {
                let l = line_of(name, sline);
                if section == "visemes" && !VISEMES.contains(&name.as_str()) {
                    return Err(err(l, format!("unknown viseme '{name}' (visemes: {})", VISEMES.join(", "))));
                }
                let Some(units) = shape.as_table() else {
                    return Err(err(l, format!("{name} must be a table of unit = weight")));
                };
                let mut s = Shape { name: name.clone(), units: Vec::new() };
                for (unit, w) in units {
                    let ul = l; // inline tables: the shape's line
                    let u = UNITS.iter().position(|x| x == unit).ok_or_else(|| {
                        err(ul, format!("{name}: unknown unit '{unit}' (units: {})", UNITS.join(", ")))
                    })?;
                    let x = w
                        .as_float()
                        .or_else(|| w.as_integer().map(|i| i as f64))
                        .ok_or_else(|| err(ul, format!("{name}.{unit} must be a number")))?;
                    if !(0.0..=1.0).contains(&x) {
                        return Err(err(ul, format!("{name}.{unit} = {x}: weights lie in [0, 1]")));
                    }
                    s.units.push((u, x as f32));
                }
                list.push(s);
            }
            if section == "visemes" {
                if let Some(m) = VISEMES.iter().find(|v| !list.iter().any(|s| s.name == **v)) {
                    return Err(err(
                        sline,
                        format!("[visemes] lacks '{m}' (it must define all of {})", VISEMES.join(", ")),
                    ));
                }
            }
        }
        Ok(out)
    }

    /// An expression's weights per unit, or None for an unknown name.
    pub fn expression(&self, name: &str) -> Option<Vec<f32>> {
        self.expressions.iter().find(|s| s.name == name).map(Shape::weights)
    }

    /// A viseme's weights per unit, or None for an unknown name.
    pub fn viseme(&self, name: &str) -> Option<Vec<f32>> {
        self.visemes.iter().find(|s| s.name == name).map(Shape::weights)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_table_parses_with_expressions_and_all_visemes() {
        let t = FaceTable::builtin();
        for e in ["smile", "frown", "surprise", "anger"] {
            let w = t.expression(e).unwrap_or_else(|| panic!("{e}"));
            assert_eq!(w.len(), UNITS.len());
            assert!(w.iter().any(|&x| x > 0.0), "{e} moves something");
        }
        let names: Vec<&str> = t.visemes.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names.len(), 15);
        for v in VISEMES {
            assert!(names.contains(&v), "{v}");
        }
        // Silence and bilabials keep the mouth closed: no opening unit.
        let open = ["lips_part", "jaw_drop", "lip_funneler", "upper_lip_raiser"];
        for v in ["sil", "PP"] {
            let w = t.viseme(v).unwrap();
            for u in open {
                assert_eq!(w[UNITS.iter().position(|x| *x == u).unwrap()], 0.0, "{v} {u}");
            }
        }
        assert_eq!(t.expression("nonesuch"), None);
        let smile = t.expression("smile").unwrap();
        let l = UNITS.iter().position(|x| *x == "lip_corner_puller_left").unwrap();
        assert_eq!(smile[l], 1.0);
    }

    #[test]
    fn errors_are_one_line_with_file_and_line() {
        let p = Path::new("my_face.toml");
        let cases = [
            (
                "[expressions]\nsmile = { lip_corner_puller_lft = 1.0 }\n",
                "line 2",
                "unknown unit 'lip_corner_puller_lft'",
            ),
            ("[expressions]\nsmile = { jaw_drop = 1.5 }\n", "line 2", "weights lie in [0, 1]"),
            ("[expressions]\nsmile = { jaw_drop = \"x\" }\n", "line 2", "must be a number"),
            ("[expressions]\nsmile = 3\n", "line 2", "must be a table"),
            ("[faces]\n", "line 1", "unknown table [faces]"),
            ("[visemes]\nzz = {}\n", "line 2", "unknown viseme 'zz'"),
            ("[visemes]\nsil = {}\n", "line 1", "lacks 'PP'"),
            ("[expressions\n", "line 1", ""),
        ];
        for (text, line, what) in cases {
            let e = FaceTable::parse(text, p).unwrap_err().to_string();
            assert!(!e.contains('\n'), "{e}");
            assert!(e.contains("my_face.toml") && e.contains(line) && e.contains(what), "{text:?} -> {e}");
        }
        let e = FaceTable::load(Path::new("/no/such/face.toml")).unwrap_err().to_string();
        assert!(e.contains("/no/such/face.toml"), "{e}");
    }
}
