//! A scene crowd's masks, actions, sockets and props checked against its character and
//! added to it; errors name the scene file and the line of the key. A child of `runtime`.

use crate::crowd::actions::Action;
use crate::crowd::scene::Scene;
use crate::error::{usage, Result};

/// `file:line: crowd.KEY: msg` for a key recorded when the scene was parsed.
pub(super) fn scene_error(scene: &Scene, desc: &crate::crowd::CrowdDesc, key: &str, msg: String) -> crate::Error {
    let file = scene.source.as_ref().map_or("scenes/default.toml".to_string(), |p| p.display().to_string());
    let line = desc.key_lines.get(key).copied().unwrap_or(1);
    usage(format!("{file}:{line}: crowd.{}: {msg}", crate::crowd::scene::shown_key(key)))
}

/// A crowd's `[crowd.sockets]` (added to its character) and `[[crowd.props]]` (attached to
/// it); returns each prop's choice for the agents.
pub(super) fn resolve_props(
    scene: &Scene,
    desc: &crate::crowd::CrowdDesc,
    model: &mut crate::asset::Model,
) -> Result<Vec<crate::crowd::props::PropChoice>> {
    for (name, s) in &desc.sockets {
        let key = format!("sockets.{name}");
        let node = model.skeleton.find(&s.joint).ok_or_else(|| {
            scene_error(scene, desc, &key, format!("unknown joint \"{}\" in {}", s.joint, model.source))
        })?;
        let socket = crate::asset::props::socket_at(name, node, s.offset.into(), s.rotation_deg.into());
        model.sockets.retain(|x| x.name != *name);
        model.sockets.push(socket);
    }
    model.prop_lods = desc.props_max_lod;
    let mut out = Vec::new();
    for (k, p) in desc.props.iter().enumerate() {
        let mesh = crate::asset::props::load_prop(&p.prop)
            .map_err(|e| scene_error(scene, desc, &format!("props#{k}.prop"), e.to_string()))?;
        let bit = model.attach(&mesh, &p.socket).map_err(|e| {
            let msg = e.to_string();
            let msg = msg.split_once(": ").map_or(msg.clone(), |(_, m)| m.to_string());
            scene_error(scene, desc, &format!("props#{k}.socket"), msg)
        })?;
        let joint = model.skeleton.nodes[model.props[bit as usize].node as usize].parent.unwrap_or(0);
        out.push(crate::crowd::props::PropChoice { bit, joint, probability: p.probability });
    }
    Ok(out)
}

/// A crowd's `[crowd.masks]` (added to its character's masks) and `[[crowd.actions]]`,
/// checked against the character: an unknown joint, clip or mask is a `file:line` error.
pub(super) fn resolve_layers(
    scene: &Scene,
    desc: &crate::crowd::CrowdDesc,
    model: &mut crate::asset::Model,
) -> Result<Vec<Action>> {
    let at = |key: &str, msg: String| scene_error(scene, desc, key, msg);
    for (name, def) in &desc.masks {
        let key = format!("masks.{name}");
        let mask = def.resolve(&model.skeleton, name).map_err(|e| at(&key, format!("{e} in {}", model.source)))?;
        match model.mask_index(name) {
            Some(k) => model.masks[k as usize] = mask,
            None if model.masks.len() >= crate::asset::MAX_MASKS => {
                return Err(at(&key, format!("more than {} masks", crate::asset::MAX_MASKS)))
            }
            None => model.masks.push(mask),
        }
    }
    let mut out = Vec::new();
    for (k, a) in desc.actions.iter().enumerate() {
        let clip = model.find_clip(&a.clip).ok_or_else(|| {
            let names: Vec<String> = model.clips.iter().enumerate().map(|(i, c)| c.label(i)).collect();
            at(
                &format!("actions#{k}.clip"),
                format!("no clip '{}' in {} (clips: {})", a.clip, model.source, names.join(", ")),
            )
        })?;
        let mask = match a.mask.as_str() {
            "" => None,
            m => Some(model.mask_index(m).ok_or_else(|| {
                let names: Vec<&str> = model.masks.iter().map(|m| m.name.as_str()).collect();
                let have =
                    if names.is_empty() { "none; define it in [crowd.masks]".to_string() } else { names.join(", ") };
                at(&format!("actions#{k}.mask"), format!("no mask '{m}' for {} (masks: {have})", model.source))
            })?),
        };
        let mut props = 0;
        for name in &a.props {
            for p in &model.props {
                if p.source == *name || p.source.ends_with(name.as_str()) {
                    props |= 1 << p.bit;
                }
            }
        }
        out.push(Action {
            props,
            clip: clip as u32,
            clip_duration: model.clips[clip].duration,
            mask,
            probability: a.probability,
            duration: a.duration,
            blend_in: a.blend_in,
            blend_out: a.blend_out,
        });
    }
    Ok(out)
}

/// Fill a crowd's walk and run clips' missing (or `"auto"`) speeds with measured ones (world
/// m/s: model units times `scale`), and the run's phase offset from the strikes of the first foot
/// that strikes in both clips when it has none; a measured clip gets its feet planted at its speed (unless
/// `plant_feet = false`), and an empty `feet` the feet it was measured with. Errors say which
/// clip could not be measured.
pub fn resolve_speeds(
    model: &mut crate::asset::Model,
    map: &crate::asset::rig::RigMap,
    desc: &mut crate::crowd::scene::CrowdDesc,
) -> std::result::Result<(), String> {
    use crate::retarget::locomotion;
    let c = &desc.clips;
    let need = c.walk.speed.is_none() || (!c.run.name.is_empty() && (c.run.speed.is_none() || c.run.phase.is_none()));
    if !need && !desc.feet.is_empty() {
        return Ok(());
    }
    let feet = locomotion::feet_of(model, Some(map), &desc.feet);
    if desc.feet.is_empty() {
        if let Ok(f) = &feet {
            desc.feet = f.joints().iter().map(|&j| model.skeleton.nodes[j as usize].name.clone()).collect();
        }
    }
    if !need {
        return Ok(());
    }
    let feet = feet.map_err(|e| format!("cannot measure clip speeds: {e} (give speed = ... per clip, or feet)"))?;
    let measure = |model: &crate::asset::Model, name: &str| {
        let ci = model.find_clip(name).ok_or_else(|| format!("no clip '{name}'"))?;
        let a = locomotion::analyse(model, ci, &feet).ok_or_else(|| {
            format!("cannot measure the speed of clip '{name}': no foot contacts found (give its speed)")
        })?;
        std::result::Result::<_, String>::Ok((ci, a))
    };
    // Only an in-place cycle is planted as a loop: a clip with root motion (a mocap take
    // retargeted on load, already cleaned up) does not come back to where it started.
    let plant = |model: &mut crate::asset::Model, ci: usize, a: &locomotion::Locomotion| {
        if desc.plant_feet && !a.root_motion {
            if let Some(clip) = locomotion::plant_clip(model, ci, &feet) {
                model.clips[ci] = clip;
            }
        }
    };
    let (wi, walk) = measure(model, &desc.clips.walk.name)?;
    if desc.clips.walk.speed.is_none() {
        desc.clips.walk.speed = Some(walk.speed * desc.scale);
        plant(model, wi, &walk);
    }
    if !desc.clips.run.name.is_empty() {
        let (ri, run) = measure(model, &desc.clips.run.name)?;
        if desc.clips.run.speed.is_none() {
            desc.clips.run.speed = Some(run.speed * desc.scale);
            if ri != wi {
                plant(model, ri, &run);
            }
        }
        if desc.clips.run.phase.is_none() {
            // The first foot that strikes in both clips strikes at the same crowd phase.
            let both = walk.strike.iter().zip(&run.strike).find_map(|(w, r)| Some((w.as_ref()?, r.as_ref()?)));
            if let Some((sw, sr)) = both {
                let pw = desc.clips.walk.phase.unwrap_or(0.0);
                desc.clips.run.phase = Some((sr - sw + pw).rem_euclid(1.0));
            }
        }
        let (ws, rs) = (desc.clips.walk.speed.unwrap_or(0.0), desc.clips.run.speed.unwrap_or(0.0));
        if rs <= ws {
            return Err(format!("the run ({rs:.2} m/s) is not faster than the walk ({ws:.2} m/s): give their speeds"));
        }
    }
    model.validate().map_err(|e| e.to_string())
}

/// Retarget every role clip a crowd takes from another file onto its character (adjusted, with
/// contact cleanup) and add it as the role's clip (`<clip>@<file>`, named by the scene loader).
/// Retargeting runs in a fraction of a second, so it is done on every load, not cached on disk.
pub fn retarget_clip_files(
    model: &mut crate::asset::Model,
    map: &crate::asset::rig::RigMap,
    desc: &mut crate::crowd::scene::CrowdDesc,
) -> std::result::Result<(), String> {
    use crate::asset::rig;
    let roles = [desc.clips.idle.clone(), desc.clips.walk.clone(), desc.clips.run.clone()];
    if roles.iter().all(|r| r.file.is_none()) {
        return Ok(());
    }
    let tmap = map.clone().require_humanoid(model).map_err(|e| format!("cannot take clips from other files: {e}"))?;
    for r in roles.iter() {
        let (Some(file), Some(clip)) = (&r.file, &r.clip) else { continue };
        if model.find_clip(&r.name).is_some() {
            continue;
        }
        let src = crate::runtime::load_asset(file).map_err(|e| e.to_string())?;
        let smap = rig::map(&src).require_humanoid(&src).map_err(|e| e.to_string())?;
        let ci = src.find_clip(clip).ok_or_else(|| format!("{file}: no clip '{clip}'"))?;
        let s = crate::retarget::Rigged { model: &src, map: &smap };
        let t = crate::retarget::Rigged { model, map: &tmap };
        let c = crate::retarget::retarget_clip(&s, ci, &t, crate::retarget::Mode::Adjusted, true, r.name.clone());
        model.clips.push(c);
    }
    model.validate().map_err(|e| e.to_string())
}

/// A crowd character's humanoid mapping: found from the skeleton, with the crowd's `rig`
/// override file applied (its errors name that file and line).
pub fn crowd_rig(
    model: &crate::asset::Model,
    desc: &crate::crowd::scene::CrowdDesc,
) -> Result<crate::asset::rig::RigMap> {
    Ok(crate::asset::rig::map_with(model, desc.rig.as_deref().map(std::path::Path::new))?)
}
