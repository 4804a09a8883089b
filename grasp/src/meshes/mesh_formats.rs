//! STL (ASCII and binary) and PLY (ASCII and binary, either byte order) readers, and
//! [`Mesh::load`], which picks the reader by extension or content. Facet-soup formats (STL)
//! are welded by exact position so that the watertightness check sees shared edges.
//! Counts are checked against the file size before anything is allocated.

use crate::meshes::mesh::{Mesh, MeshError};
use std::collections::HashMap;
use std::path::Path;

/// Welds positions into shared vertices (exact equality of the scaled coordinates).
#[derive(Default)]
struct Welder {
    mesh: Mesh,
    index: HashMap<[u64; 3], u32>,
}

impl Welder {
    fn vertex(&mut self, p: [f64; 3]) -> u32 {
        let key = p.map(f64::to_bits);
        if let Some(&i) = self.index.get(&key) {
            return i;
        }
        let i = self.mesh.vertices.len() as u32;
        self.mesh.vertices.push(p);
        self.index.insert(key, i);
        i
    }

    fn triangle(&mut self, corners: [[f64; 3]; 3]) {
        let t = corners.map(|p| self.vertex(p));
        self.mesh.triangles.push(t);
    }
}

impl Mesh {
    /// Reads an OBJ, STL or PLY file, scaling positions by `scale` (0.001 for mm files).
    /// The format comes from the extension, else from the content.
    pub fn load(path: &Path, scale: f64) -> Result<Self, MeshError> {
        let name = path.display().to_string();
        let io = |source| MeshError::Io {
            path: name.clone(),
            source,
        };
        let extension = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        // A `.ply` must start with its magic: checked before the file is read whole.
        let bytes = if extension.as_deref() == Some("ply") {
            files::read_bounded_if_magic(path, b"ply", files::DATA_LIMIT)
        } else {
            files::read_bounded(path, files::DATA_LIMIT)
        }
        .map_err(io)?;
        match extension.as_deref() {
            Some("obj") => Self::parse_obj(&text(&bytes, &name)?, &name, scale),
            Some("stl") => Self::parse_stl(&bytes, &name, scale),
            Some("ply") => Self::parse_ply(&bytes, &name, scale),
            _ if bytes.starts_with(b"ply") => Self::parse_ply(&bytes, &name, scale),
            _ if looks_like_stl(&bytes) => Self::parse_stl(&bytes, &name, scale),
            _ if bytes.windows(2).any(|w| w == b"v ") => {
                Self::parse_obj(&text(&bytes, &name)?, &name, scale)
            }
            _ => Err(MeshError::UnknownFormat { path: name }),
        }
    }

    /// Parses STL bytes, ASCII (`solid` … `facet` … `vertex`) or binary (80-byte header,
    /// u32 count, 50 bytes per facet); `name` is used in errors.
    pub fn parse_stl(bytes: &[u8], name: &str, scale: f64) -> Result<Self, MeshError> {
        let binary_size = binary_stl_size(bytes);
        // An ASCII file starts with "solid"; some binary exporters do too, so a size that
        // matches the binary layout exactly, or a NUL byte early on, means binary.
        let has_nul = bytes[..bytes.len().min(1024)].contains(&0);
        let ascii = bytes.starts_with(b"solid") && binary_size != Some(bytes.len()) && !has_nul;
        let mesh = if ascii {
            parse_stl_ascii(&text(bytes, name)?, name, scale)?
        } else {
            parse_stl_binary(bytes, name, scale)?
        };
        if mesh.triangles.is_empty() {
            return Err(MeshError::Empty {
                path: name.to_string(),
            });
        }
        Ok(mesh)
    }

    /// Parses PLY bytes (`format ascii 1.0`, `binary_little_endian 1.0` or
    /// `binary_big_endian 1.0`) with a `vertex` element (`x`, `y`, `z` of any numeric
    /// type, other properties skipped) and a `face` element (a `vertex_indices` or
    /// `vertex_index` list); polygons are fan-triangulated.
    pub fn parse_ply(bytes: &[u8], name: &str, scale: f64) -> Result<Self, MeshError> {
        crate::meshes::ply::parse(bytes, name, scale)
    }
}

fn text(bytes: &[u8], name: &str) -> Result<String, MeshError> {
    String::from_utf8(bytes.to_vec()).map_err(|e| MeshError::Binary {
        path: name.to_string(),
        offset: e.utf8_error().valid_up_to(),
        message: "text mesh file is not UTF-8".into(),
    })
}

/// The size a binary STL with this header's facet count has (84 + 50 per facet), if the
/// header is there.
fn binary_stl_size(bytes: &[u8]) -> Option<usize> {
    bytes
        .get(80..84)
        .map(|c| 84 + 50 * u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as usize)
}

fn looks_like_stl(bytes: &[u8]) -> bool {
    bytes.starts_with(b"solid") || binary_stl_size(bytes) == Some(bytes.len())
}

fn parse_stl_ascii(text: &str, name: &str, scale: f64) -> Result<Mesh, MeshError> {
    let mut welder = Welder::default();
    let mut corners = Vec::with_capacity(3);
    let err = |line: usize, message: String| MeshError::at_line(name, line, message);
    for (line, keyword, mut fields) in crate::meshes::mesh::text_records(text) {
        match keyword {
            "vertex" => {
                let p = crate::meshes::mesh::parse_vertex(&mut fields, scale)
                    .map_err(|m| err(line, m))?;
                corners.push(p);
            }
            "endloop" => {
                if corners.len() < 3 {
                    return Err(err(
                        line,
                        format!("facet has {} vertices, needs 3", corners.len()),
                    ));
                }
                for i in 1..corners.len() - 1 {
                    welder.triangle([corners[0], corners[i], corners[i + 1]]);
                }
                corners.clear();
            }
            _ => {}
        }
    }
    Ok(welder.mesh)
}

fn parse_stl_binary(bytes: &[u8], name: &str, scale: f64) -> Result<Mesh, MeshError> {
    let err = |offset: usize, message: String| MeshError::Binary {
        path: name.to_string(),
        offset,
        message,
    };
    let count_bytes = bytes.get(80..84).ok_or_else(|| {
        err(
            bytes.len(),
            "shorter than the 84-byte binary STL header".into(),
        )
    })?;
    let count = u32::from_le_bytes([
        count_bytes[0],
        count_bytes[1],
        count_bytes[2],
        count_bytes[3],
    ]) as usize;
    let needed = 84 + 50 * count;
    if bytes.len() < needed {
        return Err(err(
            80,
            format!(
                "header promises {count} facets ({needed} bytes); the file has {} bytes",
                bytes.len()
            ),
        ));
    }
    if bytes.len() > needed {
        // Facets the header does not count would be dropped without a word.
        return Err(err(
            needed,
            format!(
                "the header counts {count} facets ({needed} bytes), but the file has {} bytes: {} more after them",
                bytes.len(),
                bytes.len() - needed
            ),
        ));
    }
    let mut welder = Welder::default();
    for facet in 0..count {
        let base = 84 + 50 * facet + 12;
        let mut corners = [[0.0; 3]; 3];
        for (c, corner) in corners.iter_mut().enumerate() {
            for (axis, slot) in corner.iter_mut().enumerate() {
                let at = base + 12 * c + 4 * axis;
                let v =
                    f32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
                if !v.is_finite() {
                    return Err(err(at, format!("facet {facet}: coordinate is not finite")));
                }
                *slot = f64::from(v) * scale;
            }
        }
        welder.triangle(corners);
    }
    Ok(welder.mesh)
}
