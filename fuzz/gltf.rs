//! AFL target: the glTF importer on arbitrary bytes, without the panic guard users get, so
//! that a panic anywhere below it is a crash AFL keeps.
fn main() {
    afl::fuzz!(|data: &[u8]| {
        let _ = horde::asset::gltf_import::import_bytes(std::path::Path::new("fuzz.glb"), data);
    });
}
