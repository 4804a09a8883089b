//! Any text as an OBJ mesh: an error naming the line, or a mesh whose indices are valid and
//! coordinates finite; the checks never panic.
#![no_main]

use grasp::Mesh;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(mesh) = Mesh::parse_obj(text, "fuzz.obj", 1.0) {
            assert!(mesh.vertices.iter().flatten().all(|v| v.is_finite()));
            assert!(mesh.triangles.iter().flatten().all(|&i| (i as usize) < mesh.vertices.len()));
            let _ = mesh.check();
            let _ = mesh.centre_of_mass();
        }
    }
});
