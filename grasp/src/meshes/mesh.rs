//! Triangle meshes: OBJ reading and writing, and the checks a user wants to hear about.

use std::collections::HashMap;

/// A triangle mesh in the object frame (m).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mesh {
    /// Vertex positions (m).
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// Errors reading a mesh file.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// OS error.
        source: std::io::Error,
    },
    /// A line could not be parsed.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// File path.
        path: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong and what to do.
        message: String,
    },
    /// The file holds no triangles.
    #[error("{path}: no faces found (is this a mesh?)")]
    Empty {
        /// File path.
        path: String,
    },
    /// A binary file is malformed at a byte offset.
    #[error("{path}: byte {offset}: {message}")]
    Binary {
        /// File path.
        path: String,
        /// Byte offset of the problem.
        offset: usize,
        /// What is wrong.
        message: String,
    },
    /// The file's kind could not be told from its name or content.
    #[error("{path}: not an OBJ, STL or PLY mesh (by extension or content)")]
    UnknownFormat {
        /// File path.
        path: String,
    },
}

/// What the mesh checks found.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshReport {
    /// Every edge is shared by exactly two triangles.
    pub watertight: bool,
    /// Triangles with (near) zero area.
    pub degenerate_triangles: usize,
    /// Axis-aligned extent (m).
    pub extent_m: [f64; 3],
    /// Whether the size looks like millimetres read as metres (largest extent > 2 m) or
    /// like metres read as too small (< 5 mm).
    pub implausible_size: bool,
}

impl MeshError {
    /// A [`MeshError::Parse`] of line `line` (1-based) of the file `path`.
    pub(crate) fn at_line(path: &str, line: usize, message: String) -> Self {
        Self::Parse {
            path: path.to_string(),
            line,
            message,
        }
    }
}

/// The records of a line-based mesh text (OBJ, ASCII STL): for each line that is not
/// blank, its 1-based number, its first word and the words after it.
pub(crate) fn text_records(
    text: &str,
) -> impl Iterator<Item = (usize, &str, std::str::SplitWhitespace<'_>)> {
    text.lines().enumerate().filter_map(|(number, raw)| {
        let mut fields = raw.split_whitespace();
        fields.next().map(|keyword| (number + 1, keyword, fields))
    })
}

/// A polygon fan-triangulated as its corners arrive: each corner after the second closes
/// the triangle (first, previous, this).
#[derive(Debug, Default)]
pub(crate) struct Fan {
    first: u32,
    previous: u32,
    corners: usize,
}

impl Fan {
    /// Adds the corner of vertex `index`, pushing the triangle it closes to `triangles`.
    pub(crate) fn push(&mut self, index: u32, triangles: &mut Vec<[u32; 3]>) {
        match self.corners {
            0 => self.first = index,
            1 => {}
            _ => triangles.push([self.first, self.previous, index]),
        }
        self.previous = index;
        self.corners += 1;
    }

    /// How many corners were added.
    pub(crate) fn corners(&self) -> usize {
        self.corners
    }
}

/// Three finite coordinates from a text record's fields, scaled (OBJ `v`, STL `vertex`);
/// the error says what is wrong.
pub(crate) fn parse_vertex<'a>(
    fields: &mut impl Iterator<Item = &'a str>,
    scale: f64,
) -> Result<[f64; 3], String> {
    let mut p = [0.0; 3];
    for (axis, slot) in p.iter_mut().enumerate() {
        let field = fields
            .next()
            .ok_or_else(|| format!("vertex has {axis} coordinates, needs 3"))?;
        let value: f64 = field
            .parse()
            .map_err(|_| format!("vertex coordinate `{field}` is not a number"))?;
        if !value.is_finite() {
            return Err(format!("vertex coordinate `{field}` is not finite"));
        }
        *slot = value * scale;
    }
    Ok(p)
}

impl Mesh {
    /// Parses OBJ text (`v` and `f` records; polygons are fan-triangulated; negative and
    /// `v/vt/vn` indices are accepted), scaling positions by `scale` (0.001 for mm files);
    /// `name` is used in error messages.
    pub fn parse_obj(text: &str, name: &str, scale: f64) -> Result<Self, MeshError> {
        let mut mesh = Mesh::default();
        let err = |line: usize, message: String| MeshError::at_line(name, line, message);
        for (line, keyword, mut fields) in text_records(text) {
            match keyword {
                "v" => {
                    let p = parse_vertex(&mut fields, scale).map_err(|m| err(line, m))?;
                    mesh.vertices.push(p);
                }
                "f" => {
                    let mut fan = Fan::default();
                    for field in fields {
                        let index = parse_face_index(field, mesh.vertices.len()).ok_or_else(|| {
                            err(line, format!("face index `{field}` does not name one of the {} vertices so far", mesh.vertices.len()))
                        })?;
                        fan.push(index, &mut mesh.triangles);
                    }
                    let count = fan.corners();
                    if count < 3 {
                        return Err(err(
                            line,
                            format!("face has {count} corners, needs at least 3"),
                        ));
                    }
                }
                _ => {}
            }
        }
        if mesh.triangles.is_empty() {
            return Err(MeshError::Empty {
                path: name.to_string(),
            });
        }
        Ok(mesh)
    }

    /// The mesh as OBJ text (positions in m, 1-based indices).
    pub fn to_obj(&self, header: &str) -> String {
        let mut out = String::new();
        for line in header.lines() {
            out.push_str("# ");
            out.push_str(line);
            out.push('\n');
        }
        for v in &self.vertices {
            out.push_str(&format!("v {:.6} {:.6} {:.6}\n", v[0], v[1], v[2]));
        }
        for t in &self.triangles {
            out.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
        }
        out
    }

    /// Axis-aligned bounding box (min, max) in m.
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for v in &self.vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        (lo, hi)
    }

    /// A 64-bit FNV-1a hash of the vertex and triangle data (identifies the part in `.ppc`).
    pub fn content_hash(&self) -> u64 {
        let mut hash = base::hash::Fnv1a::default();
        let mut eat = |bytes: &[u8]| hash.write(bytes);
        for v in &self.vertices {
            for c in v {
                eat(&c.to_le_bytes());
            }
        }
        for t in &self.triangles {
            for i in t {
                eat(&i.to_le_bytes());
            }
        }
        hash.finish()
    }

    /// Enclosed volume (m³, positive when the triangles face outward, negative when they
    /// face inward) and its centroid (m): the centre of mass for uniform density. A mesh
    /// that encloses no volume (open, or flat) gives 0 and its vertex mean.
    pub fn mass_properties(&self) -> (f64, nalgebra::Point3<f64>) {
        let (mut volume, mut moment) = (0.0, [0.0; 3]);
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.vertices[i as usize]);
            let v = (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0;
            volume += v;
            for k in 0..3 {
                moment[k] += v * (a[k] + b[k] + c[k]) / 4.0;
            }
        }
        if volume.abs() < 1e-15 {
            let n = self.vertices.len().max(1) as f64;
            let mut mean = [0.0; 3];
            for p in &self.vertices {
                for k in 0..3 {
                    mean[k] += p[k] / n;
                }
            }
            return (0.0, nalgebra::Point3::from(mean));
        }
        let centroid =
            nalgebra::Point3::new(moment[0] / volume, moment[1] / volume, moment[2] / volume);
        (volume, centroid)
    }

    /// Centre of mass of the enclosed volume (m), assuming uniform density
    /// ([`Mesh::mass_properties`]).
    pub fn centre_of_mass(&self) -> nalgebra::Point3<f64> {
        self.mass_properties().1
    }

    /// Runs the checks: watertightness, degenerate triangles, size plausibility.
    pub fn check(&self) -> MeshReport {
        let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
        let mut degenerate = 0;
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.vertices[i as usize]);
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let cross = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            if (cross[0].powi(2) + cross[1].powi(2) + cross[2].powi(2)).sqrt() < 1e-12 {
                degenerate += 1;
            }
            for (p, q) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *edges.entry((p.min(q), p.max(q))).or_default() += 1;
            }
        }
        let (lo, hi) = self.bounds();
        let extent_m = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let largest = extent_m.iter().cloned().fold(0.0, f64::max);
        MeshReport {
            watertight: edges.values().all(|&n| n == 2),
            degenerate_triangles: degenerate,
            extent_m,
            implausible_size: !(0.005..=2.0).contains(&largest),
        }
    }
}

fn parse_face_index(field: &str, vertex_count: usize) -> Option<u32> {
    let first = field.split('/').next()?;
    let index: i64 = first.parse().ok()?;
    let zero_based = if index < 0 {
        vertex_count as i64 + index
    } else {
        index - 1
    };
    (0..vertex_count as i64)
        .contains(&zero_based)
        .then_some(zero_based as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TETRA: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n";

    #[test]
    fn parses_and_checks_a_tetrahedron() {
        let mesh = Mesh::parse_obj(TETRA, "t.obj", 0.01).unwrap();
        assert_eq!(mesh.triangles.len(), 4);
        let report = mesh.check();
        assert!(report.watertight);
        assert_eq!(report.degenerate_triangles, 0);
        assert_eq!(report.extent_m, [0.01, 0.01, 0.01]);
        assert!(!report.implausible_size);
    }

    #[test]
    fn quads_fan_and_negative_indices_work() {
        let mesh = Mesh::parse_obj(
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4/1 -3/2 -2/3 -1/4\n",
            "q.obj",
            1.0,
        )
        .unwrap();
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert!(!mesh.check().watertight);
    }

    #[test]
    fn errors_name_file_and_line() {
        let e = Mesh::parse_obj("v 0 0 0\nv 1 x 0\n", "bad.obj", 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("bad.obj:2:"), "{e}");
        let e = Mesh::parse_obj("v 0 0 0\nf 1 2 3\n", "bad.obj", 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("bad.obj:2:") && e.contains("`2`"), "{e}");
        let e = Mesh::parse_obj("v nan 0 0\n", "n.obj", 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not finite"), "{e}");
    }

    #[test]
    fn obj_round_trips() {
        let mesh = Mesh::parse_obj(TETRA, "t.obj", 0.05).unwrap();
        let back = Mesh::parse_obj(&mesh.to_obj("hello"), "b.obj", 1.0).unwrap();
        assert_eq!(back, mesh);
    }
}
