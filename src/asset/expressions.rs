//! Facial expressions as weighted sums of the built-in face's muscle units
//! ([`crate::asset::builtin::face::UNITS`]), defined in data: `data/face.toml` (embedded), or
//! any file of the same shape:
//!
//! ```toml
//! [expressions]
//! smile = { lip_corner_puller_left = 1.0, lip_corner_puller_right = 1.0, cheek_raiser = 0.7 }
//! ```
//!
//! Weights lie in [0, 1]; units not named are 0. Errors are one line naming the file, the
//! line and the unknown unit or bad weight. The visemes are not here: lip sync's table,
//! `data/lipsync/units.toml` ([`crate::lipsync::coart`]), is the one viseme-to-unit table.

use super::builtin::face::UNITS;
use super::{AssetError, Result};
use std::path::Path;
use std::sync::OnceLock;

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

/// Expressions, in name order.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct FaceTable {
    pub expressions: Vec<Shape>,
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
                "visemes" => {
                    let msg = "[visemes] belong in lip sync's table (data/lipsync/units.toml), not in a face file";
                    return Err(err(sline, msg.into()));
                }
                _ => return Err(err(sline, format!("unknown table [{section}] (expected [expressions])"))),
            };
            for (name, shape) in tab {
                let l = line_of(name, sline);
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
        }
        Ok(out)
    }

    /// An expression's weights per unit, or None for an unknown name.
    pub fn expression(&self, name: &str) -> Option<Vec<f32>> {
        self.expressions.iter().find(|s| s.name == name).map(Shape::weights)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_table_parses_with_its_expressions() {
        let t = FaceTable::builtin();
        for e in ["smile", "frown", "surprise", "anger"] {
            let w = t.expression(e).unwrap_or_else(|| panic!("{e}"));
            assert_eq!(w.len(), UNITS.len());
            assert!(w.iter().any(|&x| x > 0.0), "{e} moves something");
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
            ("[visemes]\nsil = {}\n", "line 1", "belong in lip sync's table (data/lipsync/units.toml)"),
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
