//! AFL target: the scene parser on arbitrary text.
fn main() {
    afl::fuzz!(|data: &[u8]| {
        if let Ok(text) = std::str::from_utf8(data) {
            let _ = horde::crowd::scene::parse(text, std::path::Path::new("fuzz.toml"));
        }
    });
}
