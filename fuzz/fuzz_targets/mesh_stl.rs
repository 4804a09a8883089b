//! Any bytes as an STL mesh (ASCII or binary): an error naming the line or byte, or a mesh
//! whose indices are valid and coordinates finite; the checks never panic.
#![no_main]

use grasp::Mesh;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(mesh) = Mesh::parse_stl(data, "fuzz.stl", 1.0) {
        assert!(mesh.vertices.iter().flatten().all(|v| v.is_finite()));
        assert!(mesh.triangles.iter().flatten().all(|&i| (i as usize) < mesh.vertices.len()));
        let _ = mesh.check();
    }
});
