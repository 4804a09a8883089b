//! Points drawn uniformly by area over a mesh's surface: a triangle with probability
//! proportional to its area, then a uniform point inside it (the square-root barycentric
//! rule). The evaluation draws its simulated initial guesses this way, as the paper did.

use crate::meshes::mesh::Mesh;
use nalgebra::{Point3, Vector3};

/// A sampler over one mesh.
#[derive(Debug, Clone)]
pub(crate) struct SurfaceSampler<'a> {
    mesh: &'a Mesh,
    /// Cumulative triangle areas (m²).
    cumulative: Vec<f64>,
}

impl<'a> SurfaceSampler<'a> {
    /// A sampler over `mesh`; `None` when its surface has no area.
    pub(crate) fn new(mesh: &'a Mesh) -> Option<Self> {
        let mut total = 0.0;
        let cumulative = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| Point3::from(mesh.vertices[i as usize]));
                total += 0.5 * (b - a).cross(&(c - a)).norm();
                total
            })
            .collect();
        (total > 0.0).then_some(Self { mesh, cumulative })
    }

    /// Total area (m²).
    pub(crate) fn area(&self) -> f64 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }

    /// The point for three uniform numbers in [0, 1): the triangle by `pick`, the position in
    /// it by `(s, t)`; returns the point (m) and its triangle's unit normal.
    pub(crate) fn point(&self, pick: f64, s: f64, t: f64) -> (Point3<f64>, Vector3<f64>) {
        let target = pick.clamp(0.0, 1.0) * self.area();
        let index = self
            .cumulative
            .partition_point(|&c| c <= target)
            .min(self.cumulative.len() - 1);
        let [a, b, c] =
            self.mesh.triangles[index].map(|i| Point3::from(self.mesh.vertices[i as usize]));
        let r = s.clamp(0.0, 1.0).sqrt();
        let p = a + r * (1.0 - t) * (b - a) + r * t * (c - a);
        let normal = (b - a)
            .cross(&(c - a))
            .try_normalize(0.0)
            .unwrap_or_else(Vector3::z);
        (p, normal)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3 × 2 × 1 box (m) as 12 triangles.
    fn box_mesh() -> Mesh {
        let (a, b, c) = (1.5, 1.0, 1.0);
        crate::meshes::part::extrude(&[[-a, 0.0], [a, 0.0], [a, c], [-a, c]], 2.0 * b)
    }

    #[test]
    fn points_are_uniform_by_area() {
        let mesh = box_mesh();
        let sampler = SurfaceSampler::new(&mesh).unwrap();
        assert!((sampler.area() - 22.0).abs() < 1e-12);
        // Faces: bottom, top (6 m² each), y faces (3 m² each), x faces (2 m² each).
        let mut state = 12345u64;
        let mut uniform = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 66_000;
        let mut counts = [0usize; 6];
        let mut halves = [0usize; 2];
        for _ in 0..n {
            let (p, _) = sampler.point(uniform(), uniform(), uniform());
            let face = if p.z.abs() < 1e-9 {
                0
            } else if (p.z - 1.0).abs() < 1e-9 {
                1
            } else if (p.y + 1.0).abs() < 1e-9 {
                2
            } else if (p.y - 1.0).abs() < 1e-9 {
                3
            } else if (p.x - 1.5).abs() < 1e-9 {
                4
            } else {
                5
            };
            counts[face] += 1;
            // Within the top face, uniform: as many points left of x = 0 as right.
            if face == 1 {
                halves[usize::from(p.x > 0.0)] += 1;
            }
        }
        let expected = [6.0, 6.0, 3.0, 3.0, 2.0, 2.0].map(|a: f64| n as f64 * a / 22.0);
        let chi2: f64 = counts
            .iter()
            .zip(expected)
            .map(|(&o, e)| (o as f64 - e).powi(2) / e)
            .sum();
        // 5 degrees of freedom: chi-square 20.5 has p = 0.001.
        assert!(chi2 < 20.5, "chi-square {chi2}, counts {counts:?}");
        let top = (halves[0] + halves[1]) as f64;
        let chi2_halves = 2.0 * (halves[0] as f64 - top / 2.0).powi(2) / (top / 2.0);
        assert!(chi2_halves < 10.8, "{halves:?}");
    }
}
