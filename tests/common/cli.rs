//! Helpers of the command-line tests (tests/cli.rs, tests/cli_scene.rs): run the binary,
//! a scratch folder, the one-line-error check, a JSON difference.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn horde(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_horde")).args(args).env("HORDE_VALIDATE", "1").output().expect("run horde")
}

pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("horde-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run, expect failure with a one-line message containing every `needle`, and no `out` file.
pub fn expect_error(args: &[&str], needles: &[&str], out: &Path) {
    let o = horde(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} succeeded; stderr: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    let lines: Vec<_> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{args:?}: expected a one-line error, got:\n{err}");
    for n in needles {
        assert!(lines[0].contains(n), "{args:?}: error '{}' does not mention '{n}'", lines[0]);
    }
    assert!(!out.exists(), "{args:?} left an output file {}", out.display());
    let leftovers: Vec<_> = std::fs::read_dir(out.parent().unwrap()).unwrap().collect();
    assert!(leftovers.is_empty(), "{args:?} left files behind: {leftovers:?}");
}

/// Largest numeric difference between two JSON values of the same shape (the `backend` key
/// left out); any other difference fails.
pub fn max_diff(a: &serde_json::Value, b: &serde_json::Value) -> f64 {
    match (a, b) {
        (serde_json::Value::Number(x), serde_json::Value::Number(y)) => {
            (x.as_f64().unwrap() - y.as_f64().unwrap()).abs()
        }
        (serde_json::Value::Array(x), serde_json::Value::Array(y)) => {
            assert_eq!(x.len(), y.len());
            x.iter().zip(y).map(|(p, q)| max_diff(p, q)).fold(0.0, f64::max)
        }
        (serde_json::Value::Object(x), serde_json::Value::Object(y)) => {
            x.iter().filter(|(k, _)| *k != "backend").map(|(k, v)| max_diff(v, &y[k])).fold(0.0, f64::max)
        }
        (p, q) => {
            assert_eq!(p, q);
            0.0
        }
    }
}
