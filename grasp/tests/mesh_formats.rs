//! STL and PLY readers: the bundled test block written in every variant reads back as the
//! same watertight solid; damaged files get errors with a line or byte offset.

use grasp::TestBlock;
use grasp::{Mesh, MeshError};

fn block() -> Mesh {
    TestBlock::default().mesh()
}

fn corners(mesh: &Mesh, t: &[u32; 3]) -> [[f64; 3]; 3] {
    t.map(|i| mesh.vertices[i as usize])
}

fn stl_ascii(mesh: &Mesh, scale: f64) -> Vec<u8> {
    let mut s = String::from("solid block\n");
    for t in &mesh.triangles {
        s.push_str(" facet normal 0 0 0\n  outer loop\n");
        for p in corners(mesh, t) {
            s.push_str(&format!(
                "   vertex {} {} {}\n",
                p[0] * scale,
                p[1] * scale,
                p[2] * scale
            ));
        }
        s.push_str("  endloop\n endfacet\n");
    }
    s.push_str("endsolid block\n");
    s.into_bytes()
}

fn stl_binary(mesh: &Mesh) -> Vec<u8> {
    // Starts with "solid" like some exporters' binary files: the size must decide.
    let mut out = b"solid but binary".to_vec();
    out.resize(80, b' ');
    out.extend_from_slice(&(mesh.triangles.len() as u32).to_le_bytes());
    for t in &mesh.triangles {
        out.extend_from_slice(&[0u8; 12]);
        for p in corners(mesh, t) {
            for v in p {
                out.extend_from_slice(&(v as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

fn ply(mesh: &Mesh, format: &str) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat {format} 1.0\ncomment written by a test\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        mesh.vertices.len(),
        mesh.triangles.len()
    )
    .into_bytes();
    let big = format == "binary_big_endian";
    let put = |out: &mut Vec<u8>, bytes: &[u8]| {
        let mut b = bytes.to_vec();
        if big {
            b.reverse();
        }
        out.extend_from_slice(&b);
    };
    for p in &mesh.vertices {
        if format == "ascii" {
            out.extend_from_slice(format!("{} {} {} 200\n", p[0], p[1], p[2]).as_bytes());
        } else {
            for v in p {
                put(&mut out, &(*v as f32).to_le_bytes());
            }
            out.push(200);
        }
    }
    for t in &mesh.triangles {
        if format == "ascii" {
            out.extend_from_slice(format!("3 {} {} {}\n", t[0], t[1], t[2]).as_bytes());
        } else {
            out.push(3);
            for i in t {
                put(&mut out, &(*i as i32).to_le_bytes());
            }
        }
    }
    out
}

fn write(name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("pinpoint-mesh-formats-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn every_format_reads_back_the_same_watertight_block() {
    let reference = block();
    let (low, high) = reference.bounds();
    let variants: Vec<(&str, Vec<u8>, f64)> = vec![
        ("block.stl", stl_ascii(&reference, 1.0), 1.0),
        ("block_mm.stl", stl_ascii(&reference, 1000.0), 0.001),
        ("binary.stl", stl_binary(&reference), 1.0),
        ("ascii.ply", ply(&reference, "ascii"), 1.0),
        ("le.ply", ply(&reference, "binary_little_endian"), 1.0),
        ("be.ply", ply(&reference, "binary_big_endian"), 1.0),
        ("no_extension", ply(&reference, "ascii"), 1.0),
    ];
    for (name, bytes, scale) in variants {
        let mesh =
            Mesh::load(&write(name, &bytes), scale).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(mesh.triangles.len(), reference.triangles.len(), "{name}");
        let report = mesh.check();
        assert!(report.watertight, "{name}: welded STL shares its edges");
        assert_eq!(report.degenerate_triangles, 0, "{name}");
        let (l, h) = mesh.bounds();
        for a in 0..3 {
            assert!(
                (l[a] - low[a]).abs() < 1e-6 && (h[a] - high[a]).abs() < 1e-6,
                "{name}"
            );
        }
        assert!(!report.implausible_size, "{name}");
    }
    // A millimetre file read without --scale is flagged.
    let mm = Mesh::load(&write("mm.stl", &stl_ascii(&reference, 1000.0)), 1.0).unwrap();
    assert!(mm.check().implausible_size);
}

#[test]
fn damaged_files_get_errors_with_their_position() {
    let reference = block();
    let mut truncated = stl_binary(&reference);
    truncated.truncate(truncated.len() - 30);
    let e = Mesh::load(&write("cut.stl", &truncated), 1.0).unwrap_err();
    assert!(matches!(e, MeshError::Binary { offset: 80, .. }), "{e}");
    // A header that counts fewer facets than the file holds: refused where its count ends,
    // not read short.
    let mut undercounted = stl_binary(&reference);
    let facets = u32::from_le_bytes([
        undercounted[80],
        undercounted[81],
        undercounted[82],
        undercounted[83],
    ]);
    undercounted[80..84].copy_from_slice(&(facets - 2).to_le_bytes());
    let e = Mesh::load(&write("under.stl", &undercounted), 1.0).unwrap_err();
    let offset = 84 + 50 * (facets as usize - 2);
    assert!(
        matches!(e, MeshError::Binary { offset: o, .. } if o == offset),
        "{e}"
    );
    assert!(e.to_string().contains("100 more"), "{e}");
    // A count of four billion facets in a tiny file: refused, nothing allocated.
    let mut huge = vec![0u8; 84];
    huge[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
    let e = Mesh::load(&write("huge.stl", &huge), 1.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("facets"), "{e}");
    let bad_vertex = String::from_utf8(stl_ascii(&reference, 1.0))
        .unwrap()
        .replacen("vertex ", "vertex nan ", 1);
    let e = Mesh::load(&write("nan.stl", bad_vertex.as_bytes()), 1.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("nan.stl:4"), "{e}");
    let ply_text = String::from_utf8(ply(&reference, "ascii")).unwrap();
    let e = Mesh::load(
        &write(
            "count.ply",
            ply_text
                .replacen("element vertex", "element vertex 99999999999", 1)
                .as_bytes(),
        ),
        1.0,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("count.ply:4"), "{e}");
    // The first face line after the header, its last index made out of range.
    let header_lines = ply_text.lines().position(|l| l == "end_header").unwrap() + 1;
    let first_face = header_lines + reference.vertices.len();
    let out_of_range: String = ply_text
        .lines()
        .enumerate()
        .map(|(i, line)| {
            if i == first_face {
                assert!(line.starts_with("3 "), "{line}");
                let (head, _) = line.rsplit_once(' ').unwrap();
                format!("{head} 999\n")
            } else {
                format!("{line}\n")
            }
        })
        .collect();
    assert_ne!(out_of_range, ply_text);
    let e = Mesh::load(&write("index.ply", out_of_range.as_bytes()), 1.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("face index 999"), "{e}");
    let mut be = ply(&reference, "binary_big_endian");
    be.truncate(be.len() - 7);
    let e = Mesh::load(&write("cut.ply", &be), 1.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("cut.ply: byte") && e.contains("ends"), "{e}");
    let e = Mesh::load(&write("empty.ply", b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n"), 1.0).unwrap_err();
    assert!(matches!(e, MeshError::Empty { .. }), "{e}");
    let e = Mesh::load(&write("what.bin", b"\x00\x01\x02 nothing"), 1.0).unwrap_err();
    assert!(matches!(e, MeshError::UnknownFormat { .. }), "{e}");
    let e = Mesh::load(std::path::Path::new("/nonexistent/part.stl"), 1.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/part.stl"), "{e}");
}
