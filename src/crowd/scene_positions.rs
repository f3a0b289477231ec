//! Scene-file errors with positions: the line (and column) of a key, from toml's spans or
//! by finding the key in the text. A child of `crowd::scene`.

use super::*;

/// 1-based (line, column) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// The `[table]` or `[[table]]` header in force at `offset`, as written (e.g. `[[crowd]]`).
fn header_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    text[..offset]
        .lines()
        .map(str::trim)
        .rfind(|l| l.starts_with('['))
        .map(|l| l.split('#').next().unwrap_or(l).trim().to_string())
}

/// The table path of a header: `[[crowd]]` -> `crowd`, `[crowd.clips]` -> `crowd.clips`.
fn header_path(h: &str) -> String {
    h.trim_matches(|c| c == '[' || c == ']').trim().to_string()
}

/// The key on the line holding `offset` (the text before `=`), if any.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next().unwrap_or("");
    let (k, _) = line.split_once('=')?;
    let k = k.trim();
    (!k.is_empty() && !k.starts_with('[')).then(|| k.trim_matches('"').to_string())
}

/// Turn toml/serde's error into ours: position from the span, key from the text there.
pub(super) fn syntax_error(text: &str, path: &Path, e: &toml::de::Error) -> SceneError {
    let offset = e.span().map_or(0, |s| s.start);
    let (line, col) = line_col(text, offset);
    let raw = e.message().trim().replace('\n', " ");
    let header = header_at(text, offset);
    let msg = if let Some(rest) = raw.strip_prefix("unknown field `") {
        let name = rest.split('`').next().unwrap_or(rest);
        let table = header.unwrap_or_else(|| "the top level".into());
        format!("unknown key '{name}' in {table}")
    } else if let Some(key) = key_at(text, offset) {
        let table = header.map(|h| header_path(&h) + ".").unwrap_or_default();
        format!("{table}{key}: {raw}")
    } else {
        raw
    };
    SceneError::At { path: path.to_path_buf(), line, col: Some(col), msg }
}

/// A key path as errors show it: `actions#2.clip` (the 3rd `[[crowd.actions]]`) is shown as
/// `actions[2].clip`.
pub fn shown_key(key: &str) -> String {
    key.split('.')
        .map(|p| match p.split_once('#') {
            Some((n, k)) => format!("{n}[{k}]"),
            None => p.to_string(),
        })
        .collect::<Vec<_>>()
        .join(".")
}

/// Which table a validation error is about.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Table {
    Top,
    Named(&'static str),
    Crowd(usize),
}

pub(super) type Invalid = (Table, String, String);

/// The line of `key` (dotted path inside `table`) in the text, and the key as shown
/// (`crowd.count`). Falls back to the table's header line, then line 1.
pub(super) fn locate(text: &str, table: &Table, key: &str) -> (usize, String) {
    let (_, section) = section(text, table);
    let shown = match table {
        Table::Top => key.to_string(),
        Table::Named(t) => format!("{t}.{key}"),
        Table::Crowd(_) => format!("crowd.{key}"),
    };
    let shown = shown_key(&shown);
    let Some((start, end)) = section else {
        return (1, shown);
    };
    let mut at = start;
    for part in key.split('.') {
        // `actions#K`: the K-th `[[crowd.actions]]` of this crowd.
        if let Some((name, k)) = part.split_once('#') {
            let header = format!("[[crowd.{name}]]");
            let k: usize = k.parse().unwrap_or(0);
            match text[at..end].match_indices(&header).nth(k) {
                Some((i, _)) => at += i,
                None => break,
            }
            continue;
        }
        match find_key(&text[at..end], part) {
            Some(i) => at += i,
            None => break,
        }
    }
    (line_col(text, at).0, shown)
}

/// Byte range of a table's section: from its header to the next header of another table.
/// Top level: up to the first header.
fn section(text: &str, table: &Table) -> (String, Option<(usize, usize)>) {
    let mut starts = Vec::new();
    let mut pos = 0;
    for line in text.split_inclusive('\n') {
        let t = line.trim();
        if t.starts_with('[') {
            starts.push((pos, header_path(t.split('#').next().unwrap_or(t).trim())));
        }
        pos += line.len();
    }
    let end_after = |s: usize, name: &str| {
        starts.iter().find(|(p, h)| *p > s && !(h.starts_with(name) && h != name)).map_or(text.len(), |(p, _)| *p)
    };
    match table {
        Table::Top => (String::new(), Some((0, starts.first().map_or(text.len(), |s| s.0)))),
        Table::Named(name) => {
            let s = starts.iter().find(|(_, h)| h == name).map(|s| s.0);
            (name.to_string(), s.map(|s| (s, end_after(s, name))))
        }
        Table::Crowd(i) => {
            let s = starts.iter().filter(|(_, h)| h == "crowd").nth(*i).map(|s| s.0);
            ("crowd".into(), s.map(|s| (s, end_after(s, "crowd"))))
        }
    }
}

/// Offset of `key` used as a key in `s` (followed by `=`, `.` or `]` after spaces).
fn find_key(s: &str, key: &str) -> Option<usize> {
    let bytes = s.as_bytes();
    let mut from = 0;
    while let Some(i) = s[from..].find(key).map(|i| i + from) {
        let before_ok = i == 0 || matches!(bytes[i - 1], b' ' | b'\t' | b'\n' | b'{' | b',' | b'.' | b'[');
        let after = s[i + key.len()..].trim_start_matches([' ', '\t']);
        let after_ok = after.starts_with('=') || after.starts_with('.') || after.starts_with(']');
        if before_ok && after_ok {
            return Some(i);
        }
        from = i + key.len();
    }
    None
}
