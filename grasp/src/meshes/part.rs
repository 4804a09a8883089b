//! Procedurally generated parts, written by the project's own code.
//!
//! The bundled test block is the paper's kind of test part: a 75 × 30 × 40 mm block with a
//! step and a chamfer, built as an extruded profile so the mesh is watertight.

use crate::meshes::mesh::Mesh;

/// Parameters of the stepped test block (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TestBlock {
    /// Length along x.
    pub length: f64,
    /// Depth along y (the extrusion).
    pub depth: f64,
    /// Height along z.
    pub height: f64,
    /// Length of the lower step at +x.
    pub step_length: f64,
    /// Height of the lower step.
    pub step_height: f64,
    /// Size of the 45° chamfer on the top edge at −x.
    pub chamfer: f64,
}

impl Default for TestBlock {
    fn default() -> Self {
        Self {
            length: 0.075,
            depth: 0.030,
            height: 0.040,
            step_length: 0.025,
            step_height: 0.025,
            chamfer: 0.005,
        }
    }
}

impl TestBlock {
    /// The profile in the x–z plane, counter-clockwise seen from −y (m). Object frame:
    /// origin at the centre of the bottom face, z up.
    pub fn profile(&self) -> Vec<[f64; 2]> {
        let x0 = -self.length / 2.0;
        let x1 = self.length / 2.0;
        let xs = x1 - self.step_length;
        vec![
            [x0, 0.0],
            [x1, 0.0],
            [x1, self.step_height],
            [xs, self.step_height],
            [xs, self.height],
            [x0 + self.chamfer, self.height],
            [x0, self.height - self.chamfer],
        ]
    }

    /// The watertight mesh of the block (m, object frame).
    pub fn mesh(&self) -> Mesh {
        extrude(&self.profile(), self.depth)
    }
}

/// Extrudes a simple polygon given in the x–z plane (counter-clockwise seen from −y) along
/// y from −depth/2 to +depth/2 into a closed mesh with outward normals.
pub(crate) fn extrude(profile: &[[f64; 2]], depth: f64) -> Mesh {
    let n = profile.len() as u32;
    let mut mesh = Mesh::default();
    for &y in &[-depth / 2.0, depth / 2.0] {
        for p in profile {
            mesh.vertices.push([p[0], y, p[1]]);
        }
    }
    for [a, b, c] in ear_clip(profile) {
        // Front cap (y = −depth/2) faces −y: the profile's CCW order seen from −y is outward.
        mesh.triangles.push([a, b, c]);
        mesh.triangles.push([c + n, b + n, a + n]);
    }
    for i in 0..n {
        let j = (i + 1) % n;
        mesh.triangles.push([i, i + n, j + n]);
        mesh.triangles.push([i, j + n, j]);
    }
    mesh
}

/// Triangulates a simple polygon (counter-clockwise, x–z coordinates) by ear clipping.
fn ear_clip(polygon: &[[f64; 2]]) -> Vec<[u32; 3]> {
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut remaining: Vec<u32> = (0..polygon.len() as u32).collect();
    let mut triangles = Vec::new();
    while remaining.len() > 3 {
        let m = remaining.len();
        let ear = (0..m).find(|&i| {
            let (ia, ib, ic) = (
                remaining[(i + m - 1) % m],
                remaining[i],
                remaining[(i + 1) % m],
            );
            let (a, b, c) = (
                polygon[ia as usize],
                polygon[ib as usize],
                polygon[ic as usize],
            );
            if cross(a, b, c) <= 0.0 {
                return false;
            }
            remaining
                .iter()
                .filter(|&&k| k != ia && k != ib && k != ic)
                .all(|&k| {
                    let p = polygon[k as usize];
                    !(cross(a, b, p) >= 0.0 && cross(b, c, p) >= 0.0 && cross(c, a, p) >= 0.0)
                })
        });
        let Some(i) = ear else { break };
        triangles.push([
            remaining[(i + m - 1) % m],
            remaining[i],
            remaining[(i + 1) % m],
        ]);
        remaining.remove(i);
    }
    if remaining.len() == 3 {
        triangles.push([remaining[0], remaining[1], remaining[2]]);
    }
    triangles
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_is_watertight_with_the_right_volume() {
        let block = TestBlock::default();
        let mesh = block.mesh();
        let report = mesh.check();
        assert!(report.watertight);
        assert_eq!(report.degenerate_triangles, 0);
        for (got, want) in report.extent_m.iter().zip([0.075, 0.030, 0.040]) {
            assert!((got - want).abs() < 1e-12);
        }
        // Profile area: full rectangle minus the step notch minus the chamfer triangle.
        let area = 0.075 * 0.040 - 0.025 * 0.015 - 0.5 * 0.005 * 0.005;
        let v = mesh.mass_properties().0;
        assert!(
            (v - area * 0.030).abs() < 1e-12,
            "volume {v}, outward normals give a positive volume"
        );
    }
}
