//! Scene-file validation: every value checked after parsing, built-in defaults filled in,
//! character paths resolved. A child of `crowd::scene`.

use super::*;

fn bad(table: Table, key: &str, msg: impl Into<String>) -> Invalid {
    (table, key.to_string(), msg.into())
}

fn finite_all(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

pub(super) fn validate(scene: &mut Scene, base: &Path) -> Result<(), Invalid> {
    validate_top(scene)?;
    validate_camera(&scene.camera)?;
    validate_light(&scene.light)?;
    validate_terrain(&scene.terrain)?;
    validate_lod(&scene.lod)?;
    if scene.crowds.is_empty() {
        return Err(bad(Table::Top, "crowd", "at least one [[crowd]] is required"));
    }
    let half = 0.5 * scene.terrain.size;
    for (i, c) in scene.crowds.iter_mut().enumerate() {
        validate_crowd(c, Table::Crowd(i), base, half)?;
    }
    Ok(())
}

fn validate_top(s: &Scene) -> Result<(), Invalid> {
    if s.resolution.iter().any(|r| !(16..=16384).contains(r)) {
        return Err(bad(Table::Top, "resolution", "each side must be 16 to 16384"));
    }
    if s.frames < 1 {
        return Err(bad(Table::Top, "frames", "must be at least 1"));
    }
    if !(s.time_step.is_finite() && s.time_step > 0.0 && s.time_step <= 1.0) {
        return Err(bad(Table::Top, "time_step", "must be a number of seconds in (0, 1]"));
    }
    Ok(())
}

fn validate_camera(c: &CameraDesc) -> Result<(), Invalid> {
    let t = || Table::Named("camera");
    if !finite_all(&c.eye) || !finite_all(&c.target) {
        return Err(bad(t(), "eye", "eye and target must be finite"));
    }
    if !c.auto && c.eye == c.target {
        return Err(bad(t(), "target", "must differ from eye"));
    }
    if !(c.fov_y_deg.is_finite() && (1.0..=170.0).contains(&c.fov_y_deg)) {
        return Err(bad(t(), "fov_y_deg", "must be 1 to 170 degrees"));
    }
    Ok(())
}

fn validate_light(l: &LightDesc) -> Result<(), Invalid> {
    let t = || Table::Named("light");
    if !finite_all(&l.direction) || l.direction.iter().all(|&d| d == 0.0) {
        return Err(bad(t(), "direction", "must be a finite, non-zero vector"));
    }
    for (key, v) in [("color", &l.color), ("ambient", &l.ambient)] {
        if !finite_all(v) || v.iter().any(|&x| x < 0.0) {
            return Err(bad(t(), key, "components must be finite and >= 0"));
        }
    }
    if !(l.intensity.is_finite() && l.intensity >= 0.0) {
        return Err(bad(t(), "intensity", "must be finite and >= 0"));
    }
    Ok(())
}

fn validate_lod(d: &LodDesc) -> Result<(), Invalid> {
    let t = || Table::Named("lod");
    if !(d.error_px.is_finite() && d.error_px > 0.0) {
        return Err(bad(t(), "error_px", "must be a number of pixels > 0"));
    }
    if d.animation_every.iter().any(|n| !(1..=16).contains(n)) {
        return Err(bad(t(), "animation_every", "each must be 1 to 16 frames"));
    }
    if !(1..=16).contains(&d.steer_every) {
        return Err(bad(t(), "steer_every", "must be 1 to 16 frames (1: every agent steers every frame)"));
    }
    if !(d.steer_far_px.is_finite() && d.steer_far_px >= 0.0) {
        return Err(bad(t(), "steer_far_px", "must be a number of pixels >= 0"));
    }
    if let Some(p) = d.impostor_px {
        if !(p.is_finite() && p >= 0.0) {
            return Err(bad(t(), "impostor_px", "must be a number of pixels >= 0"));
        }
    }
    Ok(())
}

fn validate_terrain(d: &TerrainDesc) -> Result<(), Invalid> {
    let t = || Table::Named("terrain");
    if !(d.size.is_finite() && d.size >= 1.0 && d.size <= 100_000.0) {
        return Err(bad(t(), "size", "must be 1 to 100000 metres"));
    }
    if !(1..=4096).contains(&d.resolution) {
        return Err(bad(t(), "resolution", "must be 1 to 4096 cells per side"));
    }
    if !(d.height.is_finite() && d.height >= 0.0) {
        return Err(bad(t(), "height", "must be finite and >= 0 metres"));
    }
    if !(d.hills.is_finite() && d.hills > 0.0) {
        return Err(bad(t(), "hills", "must be finite and > 0 metres"));
    }
    Ok(())
}

fn check_range(t: &Table, key: &str, r: [f32; 2], what: &str) -> Result<(), Invalid> {
    if !finite_all(&r) || r[0] < 0.0 || r[1] < r[0] {
        return Err(bad(t.clone(), key, format!("must be [min, max] {what} with 0 <= min <= max")));
    }
    Ok(())
}

fn positive(t: &Table, key: &str, v: f32) -> Result<(), Invalid> {
    if !(v.is_finite() && v > 0.0) {
        return Err(bad(t.clone(), key, "must be a finite number > 0"));
    }
    Ok(())
}

fn validate_crowd(c: &mut CrowdDesc, t: Table, base: &Path, half: f32) -> Result<(), Invalid> {
    resolve_character(c, &t, base)?;
    if !(1..=1_000_000).contains(&c.count) {
        return Err(bad(t, "count", "must be at least 1 (and at most 1000000)"));
    }
    positive(&t, "spacing", c.spacing)?;
    positive(&t, "scale", c.scale)?;
    positive(&t, "crossfade", c.crossfade)?;
    positive(&t, "acceleration", c.acceleration)?;
    positive(&t, "turn_rate_deg", c.turn_rate_deg)?;
    positive(&t, "personal_space", c.personal_space)?;
    if let Some(r) = c.radius {
        positive(&t, "radius", r)?;
    }
    if !finite_all(&c.centre) {
        return Err(bad(t, "centre", "must be finite"));
    }
    check_range(&t, "speed", c.speed, "m/s")?;
    check_range(&t, "walk_time", c.walk_time, "seconds")?;
    check_range(&t, "stop_time", c.stop_time, "seconds")?;
    if c.walk_time[1] <= 0.0 {
        return Err(bad(t, "walk_time", "max must be > 0"));
    }
    match (c.skinning, c.explicit_from_lod) {
        (_, Some(l)) if l > 3 => return Err(bad(t, "explicit_from_lod", "must be a LOD from 0 to 3")),
        (SkinningMode::Explicit, Some(_)) => {
            let msg = "skinning = \"explicit\" already plays every LOD explicitly; for a hybrid crowd set skinning = \"lbs\" or \"dqs\" with explicit_from_lod";
            return Err(bad(t, "explicit_from_lod", msg));
        }
        _ => {}
    }
    if !(c.vertex_anim_fps.is_finite() && (1.0..=240.0).contains(&c.vertex_anim_fps)) {
        return Err(bad(t, "vertex_anim_fps", "must be 1 to 240 samples per second"));
    }
    if ![16, 32].contains(&c.vertex_anim_bits) {
        return Err(bad(t, "vertex_anim_bits", "must be 16 or 32"));
    }
    if !(c.heading_deg.is_finite()) {
        return Err(bad(t, "heading_deg", "must be a finite angle in degrees"));
    }
    if !(c.half_angle_deg.is_finite() && c.half_angle_deg > 0.0 && c.half_angle_deg <= 180.0) {
        return Err(bad(t, "half_angle_deg", "must be more than 0 and at most 180 degrees"));
    }
    if !(c.inner_radius.is_finite() && c.inner_radius >= 0.0) {
        return Err(bad(t, "inner_radius", "must be a distance in metres >= 0"));
    }
    if c.placement == Placement::Sector && c.inner_radius >= c.placement_radius() {
        return Err(bad(t, "inner_radius", format!("must be less than the radius ({:.1} m)", c.placement_radius())));
    }
    let reach = c.placement_half_extent() + c.centre[0].abs().max(c.centre[1].abs());
    if reach > half {
        let msg = format!("the start area reaches {reach:.1} m from the origin; terrain.size allows {half:.1} m");
        let key = if c.placement == Placement::Grid { "spacing" } else { "radius" };
        return Err(bad(t, key, msg));
    }
    resolve_clip_files(c, &t, base)?;
    if let Some(r) = &c.rig {
        let p = base.join(r);
        if !p.is_file() {
            return Err(bad(t.clone(), "rig", format!("no such file: {}", p.display())));
        }
        c.rig = Some(p.to_string_lossy().into_owned());
    }
    validate_clips(c, &t)?;
    validate_actions(c, &t)?;
    validate_variety(c, &t)?;
    validate_talk(c, &t, base)?;
    validate_props(c, &t, base)
}

fn validate_talk(c: &mut CrowdDesc, t: &Table, base: &Path) -> Result<(), Invalid> {
    for (k, d) in c.talk.iter_mut().enumerate() {
        let key = |f: &str| format!("talk#{k}.{f}");
        if !(d.within.is_finite() && d.within > 0.0) {
            return Err(bad(t.clone(), &key("within"), "must be a distance in metres > 0"));
        }
        if d.lines.is_empty() && d.phonemes.is_empty() && d.clips.is_empty() {
            return Err(bad(t.clone(), &key("lines"), "give lines (texts), phonemes (timing files) or clips"));
        }
        if let Some(l) = d.lines.iter().find(|l| l.trim().is_empty()) {
            return Err(bad(t.clone(), &key("lines"), format!("{l:?} is an empty line")));
        }
        for (field, list) in [("phonemes", &mut d.phonemes), ("clips", &mut d.clips)] {
            for f in list.iter_mut() {
                let p = base.join(&*f);
                if !p.is_file() {
                    return Err(bad(t.clone(), &key(field), format!("no such file: {}", p.display())));
                }
                *f = p.display().to_string();
            }
        }
        let p = d.pause;
        if !(finite_all(&p) && p[0] >= 0.0 && p[0] <= p[1]) {
            return Err(bad(t.clone(), &key("pause"), "must be [min, max] seconds with 0 <= min <= max"));
        }
        if !(d.blink_every.is_finite() && d.blink_every >= 0.0) {
            return Err(bad(t.clone(), &key("blink_every"), "must be seconds >= 0 (0: no blinks)"));
        }
    }
    Ok(())
}

fn validate_variety(c: &CrowdDesc, t: &Table) -> Result<(), Invalid> {
    let Some(v) = &c.variety else { return Ok(()) };
    for (name, list) in [("skin", &v.skin), ("shirt", &v.shirt), ("trousers", &v.trousers), ("hair", &v.hair)] {
        for s in list {
            if crate::crowd::variety::parse_hex(s).is_none() {
                return Err(bad(t.clone(), &format!("variety.{name}"), format!("'{s}' is not a #rrggbb colour")));
            }
        }
    }
    let h = v.height;
    if !(finite_all(&h) && h[0] >= 0.5 && h[1] <= 2.0 && h[0] <= h[1]) {
        return Err(bad(t.clone(), "variety.height", "must be [min, max] with 0.5 <= min <= max <= 2"));
    }
    Ok(())
}

fn validate_props(c: &mut CrowdDesc, t: &Table, base: &Path) -> Result<(), Invalid> {
    if c.props_max_lod > 4 {
        return Err(bad(t.clone(), "props_max_lod", "must be 0 to 4 (4: props at every LOD)"));
    }
    for (name, s) in &c.sockets {
        if s.joint.is_empty() {
            return Err(bad(t.clone(), &format!("sockets.{name}"), "needs a joint"));
        }
        if !finite_all(&s.offset) || !finite_all(&s.rotation_deg) {
            return Err(bad(t.clone(), &format!("sockets.{name}"), "offset and rotation_deg must be finite"));
        }
    }
    for (k, p) in c.props.iter_mut().enumerate() {
        let key = |f: &str| format!("props#{k}.{f}");
        if p.prop.is_empty() || p.socket.is_empty() {
            return Err(bad(t.clone(), &key("prop"), "a prop needs prop and socket"));
        }
        if !(p.probability.is_finite() && (0.0..=1.0).contains(&p.probability)) {
            return Err(bad(t.clone(), &key("probability"), format!("{} is outside [0, 1]", p.probability)));
        }
        if !p.prop.starts_with("builtin:") {
            let path = base.join(&p.prop);
            if !path.is_file() {
                return Err(bad(t.clone(), &key("prop"), format!("no file {}", path.display())));
            }
            p.prop = path.display().to_string();
        }
    }
    for (k, a) in c.actions.iter().enumerate() {
        for name in &a.props {
            if !c.props.iter().any(|p| &p.prop == name || p.prop.ends_with(name.as_str())) {
                let msg = format!("no prop '{name}' in this crowd's [[crowd.props]]");
                return Err(bad(t.clone(), &format!("actions#{k}.props"), msg));
            }
        }
    }
    Ok(())
}

fn validate_actions(c: &CrowdDesc, t: &Table) -> Result<(), Invalid> {
    for (k, a) in c.actions.iter().enumerate() {
        let key = |f: &str| format!("actions#{k}.{f}");
        if a.clip.is_empty() {
            return Err(bad(t.clone(), &key("clip"), "required: the clip the action plays"));
        }
        if !(a.probability.is_finite() && (0.0..=1.0).contains(&a.probability)) {
            return Err(bad(
                t.clone(),
                &key("probability"),
                format!("{} is outside [0, 1] (a chance per second)", a.probability),
            ));
        }
        let d = a.duration;
        if !(finite_all(&d) && d[0] > 0.0 && d[1] >= d[0]) {
            return Err(bad(t.clone(), &key("duration"), "must be [min, max] seconds with 0 < min <= max"));
        }
        for (f, v) in [("blend_in", a.blend_in), ("blend_out", a.blend_out)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(t.clone(), &key(f), "must be seconds >= 0"));
            }
        }
    }
    Ok(())
}

/// Builtin names stay as they are; paths are made relative to the scene folder and must exist.
fn resolve_character(c: &mut CrowdDesc, t: &Table, base: &Path) -> Result<(), Invalid> {
    if c.character.is_empty() {
        return Err(bad(t.clone(), "character", format!("required ('{BUILTIN_HUMANOID}' or a .glb/.gltf path)")));
    }
    if let Some(name) = c.character.strip_prefix("builtin:") {
        if !builtin::NAMES.contains(&name) {
            let known = builtin::NAMES.join(", ");
            return Err(bad(t.clone(), "character", format!("unknown built-in '{name}' (known: {known})")));
        }
        return Ok(());
    }
    let p = base.join(&c.character);
    if !p.is_file() {
        return Err(bad(t.clone(), "character", format!("no such file: {}", p.display())));
    }
    c.character = p.to_string_lossy().into_owned();
    Ok(())
}

/// Clips taken from other files: the path made relative to the scene folder and checked; the
/// role's name becomes the retargeted clip's, `<clip>@<file name>`.
fn resolve_clip_files(c: &mut CrowdDesc, t: &Table, base: &Path) -> Result<(), Invalid> {
    for (role, d) in [("idle", &mut c.clips.idle), ("walk", &mut c.clips.walk), ("run", &mut c.clips.run)] {
        let Some(f) = &d.file else {
            if d.clip.is_some() {
                return Err(bad(
                    t.clone(),
                    &format!("clips.{role}.clip"),
                    "needs a file (clip names a clip of that file)",
                ));
            }
            continue;
        };
        let p = base.join(f);
        if !p.is_file() {
            return Err(bad(t.clone(), &format!("clips.{role}.file"), format!("no such file: {}", p.display())));
        }
        let clip = d.clip.clone().unwrap_or_else(|| "#0".into());
        let file_name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        d.name = format!("{clip}@{file_name}");
        d.file = Some(p.to_string_lossy().into_owned());
        d.clip = Some(clip);
    }
    Ok(())
}

fn validate_clips(c: &mut CrowdDesc, t: &Table) -> Result<(), Invalid> {
    if c.is_builtin() {
        // Roles taken from other files keep their own (measured) speeds.
        if c.clips.idle.file.is_none() {
            fill_builtin(&mut c.clips.idle, "idle", 0.0, 0.0);
        }
        if c.clips.walk.file.is_none() {
            fill_builtin(&mut c.clips.walk, "walk", builtin::WALK_SPEED_MPS * c.scale, 0.0);
        }
        let (run_speed, run_phase) = (builtin::RUN_SPEED_MPS * c.scale, BUILTIN_RUN_PHASE);
        if c.clips.run.file.is_none() {
            fill_builtin(&mut c.clips.run, "run", run_speed, run_phase);
        }
        if c.feet.is_empty() {
            c.feet = vec!["toe.L".into(), "toe.R".into()];
        }
    }
    let (idle, walk, run) = (&c.clips.idle, &c.clips.walk, &c.clips.run);
    for (role, d) in [("idle", idle), ("walk", walk)] {
        if d.name.is_empty() {
            return Err(bad(t.clone(), &format!("clips.{role}"), "a clip name is required for a glTF character"));
        }
    }
    for (role, d) in [("idle", idle), ("walk", walk), ("run", run)] {
        if d.phase.is_some_and(|p| !(p.is_finite() && (0.0..=1.0).contains(&p))) {
            return Err(bad(t.clone(), &format!("clips.{role}.phase"), "must be 0 to 1"));
        }
    }
    let g = c.clips.gait_blend;
    if !(g > 0.0 && g <= 1.0) {
        return Err(bad(t.clone(), "clips.gait_blend", "must be above 0 and at most 1"));
    }
    if idle.speed.is_some_and(|s| s != 0.0) {
        return Err(bad(t.clone(), "clips.idle.speed", "must be 0 (idle stands still)"));
    }
    // A missing speed is measured when the scene loads (runtime::resolve_speeds).
    if let Some(ws) = walk.speed {
        if !(ws.is_finite() && ws > 0.0) {
            return Err(bad(t.clone(), "clips.walk.speed", "a speed in m/s > 0, or \"auto\""));
        }
    }
    if let (false, Some(rs)) = (run.name.is_empty(), run.speed) {
        if !(rs.is_finite() && rs > walk.speed.unwrap_or(0.0)) {
            return Err(bad(t.clone(), "clips.run.speed", "a speed in m/s above the walk's, or \"auto\""));
        }
    }
    Ok(())
}

fn fill_builtin(d: &mut ClipDesc, name: &str, speed: f32, phase: f32) {
    if d.name.is_empty() && d.phase.is_none() {
        d.phase = Some(phase);
    }
    if d.name.is_empty() {
        d.name = name.into();
    }
    if d.speed.is_none() {
        d.speed = Some(speed);
    }
}
