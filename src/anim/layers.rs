//! Layer stacks written by hand: the TOML file `horde pose --layers` and `horde render
//! --layers` read, turned into [`Layer`]s on a model (its masks and additive reference poses
//! added as needed). The blend itself is [`super::blend::sample_layered`].
//!
//! ```toml
//! [masks.arms]                       # optional: masks of this file (asset::mask::MaskDef)
//! include = ["shoulder.L", "shoulder.R"]
//!
//! [[layer]]
//! clip = "walk"                      # name, or #index
//! time = 0.3                         # seconds, wraps (default 0)
//! weight = 1.0                       # default 1
//! mask = "lower"                     # the model's or this file's; default: every node
//!
//! [[layer]]
//! clip = "lean_left"
//! time = 1.0
//! weight = 0.5
//! additive = true                    # delta against a reference pose:
//! reference = { clip = "idle", time = 0.0 }   # default: the model's pose of that name
//!                                             # (the built-in's additive clips), else the
//!                                             # clip's own first key
//! ```

use super::blend::{additive_reference, Layer, MAX_LAYERS};
use crate::asset::mask::MaskDef;
use crate::asset::{Model, MAX_ADDITIVE_POSES, MAX_MASKS};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;
use toml::Spanned;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayersFile {
    #[serde(default)]
    pub masks: BTreeMap<String, MaskDef>,
    #[serde(default, rename = "layer")]
    pub layers: Vec<LayerDesc>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerDesc {
    pub clip: Spanned<String>,
    #[serde(default = "zero")]
    pub time: Spanned<f64>,
    #[serde(default = "one")]
    pub weight: Spanned<f32>,
    pub mask: Option<Spanned<String>>,
    #[serde(default)]
    pub additive: bool,
    pub reference: Option<Spanned<RefDesc>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RefDesc {
    pub clip: String,
    #[serde(default)]
    pub time: f64,
}

fn zero() -> Spanned<f64> {
    Spanned::new(0..0, 0.0)
}

fn one() -> Spanned<f32> {
    Spanned::new(0..0, 1.0)
}

/// 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// `file:line: message`.
fn at(path: &Path, text: &str, offset: usize, msg: impl std::fmt::Display) -> String {
    format!("{}:{}: {msg}", path.display(), line_of(text, offset))
}

/// Read and check a layers file, and resolve it on `model`: its masks and any additive
/// reference poses it needs are added to the model, and the layers returned, their times
/// wrapped into each clip's duration. Errors are one line, `file:line: what`.
pub fn load(path: &Path, model: &mut Model) -> Result<Vec<Layer>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    resolve(&text, path, model)
}

/// [`load`] on text already read (`path` names it in errors).
pub fn resolve(text: &str, path: &Path, model: &mut Model) -> Result<Vec<Layer>, String> {
    let file: LayersFile = toml::from_str(text).map_err(|e| {
        let off = e.span().map_or(0, |s| s.start);
        at(path, text, off, e.message().trim().replace('\n', " "))
    })?;
    if file.layers.is_empty() {
        return Err(format!("{}: no [[layer]]: a layers file needs at least one", path.display()));
    }
    if file.layers.len() > MAX_LAYERS {
        return Err(format!("{}: {} layers; at most {MAX_LAYERS}", path.display(), file.layers.len()));
    }
    for (name, def) in &file.masks {
        let header = text.find(&format!("[masks.{name}]")).or_else(|| text.find(name.as_str())).unwrap_or(0);
        let mask = def.resolve(&model.skeleton, name).map_err(|e| {
            // The line of the offending name, else the mask's header.
            let needle = match &e {
                crate::asset::mask::MaskError::UnknownJoint(j) => format!("\"{j}\""),
                _ => String::new(),
            };
            let off = (!needle.is_empty()).then(|| text[header..].find(&needle).map(|o| header + o)).flatten();
            at(path, text, off.unwrap_or(header), format!("masks.{name}: {e}"))
        })?;
        match model.mask_index(name) {
            Some(i) => model.masks[i as usize] = mask,
            None if model.masks.len() >= MAX_MASKS => {
                return Err(at(path, text, header, format!("masks.{name}: more than {MAX_MASKS} masks")))
            }
            None => model.masks.push(mask),
        }
    }
    let mut out = Vec::new();
    for l in &file.layers {
        let clip_at = l.clip.span().start;
        let clip = model.find_clip(l.clip.get_ref()).ok_or_else(|| {
            let names: Vec<String> = model.clips.iter().enumerate().map(|(i, c)| c.label(i)).collect();
            at(path, text, clip_at, format!("layer.clip: no clip '{}' (clips: {})", l.clip.get_ref(), names.join(", ")))
        })?;
        let dur = model.clips[clip].duration;
        let time = super::wrap_time(*l.time.get_ref(), dur).ok_or_else(|| {
            at(path, text, l.time.span().start, format!("layer.time: {} must be finite and >= 0", l.time.get_ref()))
        })?;
        let weight = *l.weight.get_ref();
        if !(weight.is_finite() && weight >= 0.0) {
            return Err(at(
                path,
                text,
                l.weight.span().start,
                format!("layer.weight: {weight} must be finite and >= 0"),
            ));
        }
        let mask = match &l.mask {
            None => None,
            Some(m) => Some(model.mask_index(m.get_ref()).ok_or_else(|| {
                let names: Vec<&str> = model.masks.iter().map(|m| m.name.as_str()).collect();
                at(
                    path,
                    text,
                    m.span().start,
                    format!("layer.mask: no mask '{}' (masks: {})", m.get_ref(), names.join(", ")),
                )
            })?),
        };
        if let (Some(r), false) = (&l.reference, l.additive) {
            let off = r.span().start;
            return Err(at(path, text, off, "layer.reference: only an additive layer has a reference pose"));
        }
        let additive = if l.additive {
            let label = model.clips[clip].label(clip);
            let (name, pose) = match &l.reference {
                None => match model.additive_index(&label) {
                    Some(_) => (label.clone(), None),
                    None => (label.clone(), Some(additive_reference(&model.skeleton, &model.clips[clip], 0.0, &label))),
                },
                Some(r) => {
                    let off = r.span().start;
                    let r = r.get_ref();
                    let rc = model
                        .find_clip(&r.clip)
                        .ok_or_else(|| at(path, text, off, format!("layer.reference.clip: no clip '{}'", r.clip)))?;
                    let rt = super::wrap_time(r.time, model.clips[rc].duration).ok_or_else(|| {
                        at(path, text, off, format!("layer.reference.time: {} must be finite and >= 0", r.time))
                    })?;
                    let name = format!("{label}@{}@{rt}", model.clips[rc].label(rc));
                    let pose = additive_reference(&model.skeleton, &model.clips[rc], rt, &name);
                    (name, Some(pose))
                }
            };
            if let Some(pose) = pose {
                if model.additive_index(&name).is_none() {
                    if model.additive.len() >= MAX_ADDITIVE_POSES {
                        return Err(at(path, text, clip_at, format!("more than {MAX_ADDITIVE_POSES} additive poses")));
                    }
                    model.additive.push(pose);
                }
            }
            model.additive_index(&name)
        } else {
            None
        };
        out.push(Layer { clip: clip as u32, time, weight, mask, additive });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::asset::builtin::build_humanoid;

    fn run(text: &str) -> Result<(Model, Vec<Layer>), String> {
        let mut m = build_humanoid();
        let l = resolve(text, Path::new("l.toml"), &mut m)?;
        Ok((m, l))
    }

    #[test]
    fn resolves_masks_clips_and_references() {
        let text = "[masks.arms]\ninclude = [\"shoulder.L\", \"shoulder.R\"]\n\n[[layer]]\nclip = \"walk\"\ntime = 0.3\nmask = \"lower\"\n\n[[layer]]\nclip = \"aim\"\nmask = \"arms\"\n\n[[layer]]\nclip = \"lean_left\"\ntime = 1.0\nweight = 0.5\nadditive = true\n\n[[layer]]\nclip = \"wave\"\nadditive = true\nreference = { clip = \"idle\", time = 0.5 }\n";
        let (m, l) = run(text).unwrap();
        assert_eq!(l.len(), 4);
        assert_eq!(l[0].mask, m.mask_index("lower"));
        assert_eq!(l[1].mask, m.mask_index("arms"));
        assert_eq!(l[2].additive, m.additive_index("lean_left"), "the built-in's own reference");
        assert_eq!(m.additive.len(), 5, "one new pose, for wave against idle at 0.5");
        assert_eq!(l[3].additive, Some(4));
        assert!((l[0].time - 0.3).abs() < 1e-6 && l[2].weight == 0.5);
    }

    #[test]
    fn errors_name_the_line() {
        let e = run("[[layer]]\nclip = \"walk\"\n\n[[layer]]\nclip = \"moonwalk\"\n").unwrap_err();
        assert!(e.starts_with("l.toml:5: layer.clip: no clip 'moonwalk'"), "{e}");
        let e = run("[masks.m]\ninclude = [\"spine\",\n  \"tail\"]\n[[layer]]\nclip = \"walk\"\n").unwrap_err();
        assert_eq!(e, "l.toml:3: masks.m: unknown joint \"tail\"");
        let e = run("[[layer]]\nclip = \"walk\"\nmask = \"legs\"\n").unwrap_err();
        assert!(e.starts_with("l.toml:3: layer.mask: no mask 'legs'"), "{e}");
        let e = run("[[layer]]\nclip = \"walk\"\nweight = -1\n").unwrap_err();
        assert!(e.starts_with("l.toml:3: layer.weight"), "{e}");
        let e = run("[[layer]]\nclip = \"walk\"\nspeed = 1\n").unwrap_err();
        assert!(e.starts_with("l.toml:3: unknown field `speed`"), "{e}");
        assert!(run("").unwrap_err().contains("at least one"));
        let nine = "[[layer]]\nclip = \"walk\"\n".repeat(9);
        assert!(run(&nine).unwrap_err().contains("at most 8"));
    }
}
