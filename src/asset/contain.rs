//! Panics from a dependency reading a malformed file, contained at the import boundary as an
//! [`AssetError`] that names the file, with the panic's own message kept off stderr.
//!
//! horde checks what it knows the `gltf` crate trusts ([`super::gltf_check`], bounds-checked
//! accessor reads), but a fuzzer or a new kind of bad file can still reach an `unwrap` in a
//! dependency; that must be a one-line error, not a crash.

use super::{AssetError, Result};
use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::Once;

thread_local! {
    /// Depth of [`contain_panics`] calls on this thread: while above 0, panics are not printed.
    static GUARDED: Cell<u32> = const { Cell::new(0) };
}

static HOOK: Once = Once::new();

/// Wrap the process's panic hook once, so that panics inside [`contain_panics`] are silent
/// (they become errors) while every other panic is reported as before.
fn install_hook() {
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if GUARDED.with(|g| g.get()) == 0 {
                previous(info);
            }
        }));
    });
}

/// Run `f`; a panic inside it becomes `AssetError::Invalid` for `path`.
pub fn contain_panics<T>(path: &Path, f: impl FnOnce() -> Result<T>) -> Result<T> {
    install_hook();
    GUARDED.with(|g| g.set(g.get() + 1));
    let r = catch_unwind(AssertUnwindSafe(f));
    GUARDED.with(|g| g.set(g.get() - 1));
    r.unwrap_or_else(|payload| {
        let msg = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        Err(AssetError::invalid(path, format!("malformed file: the glTF reader failed ({msg})")))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_an_error_naming_the_file() {
        let e = contain_panics::<()>(Path::new("x.glb"), || panic!("index out of bounds")).unwrap_err();
        let s = e.to_string();
        assert!(s.starts_with("x.glb: ") && s.contains("index out of bounds"), "{s}");
        // Nested and repeated guards keep working, and results pass through.
        assert_eq!(contain_panics(Path::new("y"), || contain_panics(Path::new("z"), || Ok(3))).unwrap(), 3);
    }
}
