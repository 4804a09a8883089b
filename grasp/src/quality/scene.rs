//! The part on its table as parry3d sees it: ray casts on the mesh and the table plane,
//! distances to the surface, the output-grid hits of a view and the part's mass. Every
//! quality model (the suction cup, the parallel jaw, the weight checks) asks this scene.

use crate::meshes::mesh::Mesh;
use crate::quality::weight::{WeightWrench, DEFAULT_DENSITY_KG_M3};
use crate::rendering::views::View;
use base::rng::XorShift64;
use nalgebra::{Point3, Vector3};
use parry3d::math::Vector as ParryVector;
use parry3d::query::{PointQuery, Ray, RayCast};
use parry3d::shape::TriMesh;

/// An output-grid pixel of a view whose ray meets the part (object frame unless named).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridHit {
    /// Pixel (u, v) in the view (px).
    pub pixel: [f32; 2],
    /// Unit ray through the pixel in the view's camera frame.
    pub ray_in_view: Vector3<f64>,
    /// Depth of the hit along the camera's optical axis (m).
    pub depth_m: f64,
    /// The surface point hit (m).
    pub point: Point3<f64>,
    /// Unit surface normal there, facing the camera.
    pub normal: Vector3<f64>,
}

/// The part and its table, ready for ray casting.
pub struct Scene {
    trimesh: TriMesh,
    table_z: f64,
    centre_of_mass: Point3<f64>,
    density_kg_m3: f64,
    volume_m3: f64,
}

/// Errors building a scene.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// parry3d refused the mesh.
    #[error("mesh cannot be ray cast: {0}")]
    Mesh(String),
}

impl Scene {
    /// The part, of [`DEFAULT_DENSITY_KG_M3`], resting on a table plane at its lowest z.
    pub fn new(mesh: &Mesh) -> Result<Self, SceneError> {
        Self::with_density(mesh, DEFAULT_DENSITY_KG_M3)
    }

    /// The part, of uniform density `density_kg_m3` (kg/m³), resting on a table plane at
    /// its lowest z. A mesh that encloses no volume weighs nothing.
    pub fn with_density(mesh: &Mesh, density_kg_m3: f64) -> Result<Self, SceneError> {
        let vertices = mesh
            .vertices
            .iter()
            .map(|v| ParryVector::new(v[0] as f32, v[1] as f32, v[2] as f32))
            .collect();
        let trimesh = TriMesh::new(vertices, mesh.triangles.clone())
            .map_err(|e| SceneError::Mesh(format!("{e:?}")))?;
        let (lo, _) = mesh.bounds();
        let (volume_m3, centre_of_mass) = mesh.mass_properties();
        Ok(Self {
            trimesh,
            table_z: lo[2],
            centre_of_mass,
            density_kg_m3: density_kg_m3.max(0.0),
            volume_m3: volume_m3.abs(),
        })
    }

    /// The part's unit normal at `p` (m, object frame) as `view` sees it, facing the
    /// camera: `Some` when the ray from the camera meets the part first at `p` (within
    /// 0.5 mm), `None` when something nearer hides it or the ray misses.
    pub fn seen_from(&self, view: &View, p: &Point3<f64>) -> Option<Vector3<f64>> {
        let origin = Point3::from(view.object_from_view.translation.vector);
        let to = p - origin;
        let distance = to.norm();
        let (t, normal) = self.cast_part(&origin, &(to / distance), distance + 1e-3)?;
        ((t - distance).abs() < 5e-4).then_some(normal)
    }

    /// First hit of a ray on the part: distance (m) and unit normal facing the ray origin.
    pub fn cast_part(
        &self,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
        max_m: f64,
    ) -> Option<(f64, Vector3<f64>)> {
        let ray = Ray::new(
            ParryVector::new(origin.x as f32, origin.y as f32, origin.z as f32),
            ParryVector::new(dir.x as f32, dir.y as f32, dir.z as f32),
        );
        let hit = self
            .trimesh
            .cast_local_ray_and_get_normal(&ray, max_m as f32, true)?;
        let mut normal = Vector3::new(
            f64::from(hit.normal.x),
            f64::from(hit.normal.y),
            f64::from(hit.normal.z),
        );
        if normal.dot(dir) > 0.0 {
            normal = -normal;
        }
        Some((f64::from(hit.time_of_impact), normal.normalize()))
    }

    /// Distance (m) from `point` (m, object frame) to the part's surface, inside or out.
    pub fn distance_to_surface(&self, point: &Point3<f64>) -> f64 {
        let p = ParryVector::new(point.x as f32, point.y as f32, point.z as f32);
        f64::from(self.trimesh.distance_to_local_point(p, false))
    }

    /// Height of the table plane (m, object z): the part's lowest point.
    pub fn table_z(&self) -> f64 {
        self.table_z
    }

    /// Centre of mass of the part (m, object frame), for uniform density.
    pub fn centre_of_mass(&self) -> Point3<f64> {
        self.centre_of_mass
    }

    /// Density of the part (kg/m³).
    pub fn density_kg_m3(&self) -> f64 {
        self.density_kg_m3
    }

    /// Mass of the part (kg): density × enclosed volume.
    pub fn mass_kg(&self) -> f64 {
        self.density_kg_m3 * self.volume_m3
    }

    /// The part's weight seen at `point` (m, object frame).
    pub fn weight_at(&self, point: &Point3<f64>) -> WeightWrench {
        WeightWrench::at(point, &self.centre_of_mass, self.mass_kg())
    }

    /// Distance (m) along a ray to the table plane, if it reaches it.
    pub fn cast_table(&self, origin: &Point3<f64>, dir: &Vector3<f64>) -> Option<f64> {
        let t = (self.table_z - origin.z) / dir.z;
        (dir.z.abs() > 1e-12 && t > 0.0).then_some(t)
    }

    /// Depth (m, along the optical axis) of pixel `(u, v)` in `view`, 0 where nothing is hit.
    pub fn depth(&self, view: &View, u: f64, v: f64) -> f64 {
        let ray_in_view = view.intrinsics.ray(u, v);
        let origin = Point3::from(view.object_from_view.translation.vector);
        let dir = view.object_from_view.rotation * ray_in_view;
        let part = self.cast_part(&origin, &dir, 10.0).map(|(t, _)| t);
        let table = self.cast_table(&origin, &dir);
        let t = match (part, table) {
            (Some(a), Some(b)) => a.min(b),
            (a, b) => a.or(b).unwrap_or(0.0),
        };
        t * ray_in_view.z
    }

    /// Every pixel of the output grid of `view` (stride `stride_px`, first pixel `first_px`)
    /// whose ray meets the part before the table, in row order.
    pub fn grid_hits(&self, view: &View, stride_px: u32, first_px: u32) -> Vec<GridHit> {
        let k = view.intrinsics;
        let origin = Point3::from(view.object_from_view.translation.vector);
        let mut out = Vec::new();
        let mut v_px = first_px;
        while v_px + first_px <= k.height {
            let mut u_px = first_px;
            while u_px + first_px <= k.width {
                let ray_in_view = k.ray(f64::from(u_px), f64::from(v_px));
                let dir = view.object_from_view.rotation * ray_in_view;
                if let Some((t, normal)) = self.cast_part(&origin, &dir, 10.0) {
                    if self
                        .cast_table(&origin, &dir)
                        .is_none_or(|t_table| t <= t_table)
                    {
                        out.push(GridHit {
                            pixel: [u_px as f32, v_px as f32],
                            depth_m: t * ray_in_view.z,
                            ray_in_view,
                            point: origin + t * dir,
                            normal,
                        });
                    }
                }
                u_px += stride_px;
            }
            v_px += stride_px;
        }
        out
    }
}

/// The pose error a robust score samples: `samples` perturbations, deterministic from
/// `seed`, each moving the grasp up to `shift_m` (m) and tilting it up to `tilt_rad` (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Perturbation {
    /// Largest shift of the contact or centre (m).
    pub shift_m: f64,
    /// Largest tilt of the approach (rad).
    pub tilt_rad: f64,
    /// Perturbations drawn (0 counts as 1).
    pub samples: usize,
    /// Seed of the draws.
    pub seed: u64,
}

impl Perturbation {
    /// `samples` perturbations from `seed` within `(shift_m, tilt_rad)` (m, rad).
    pub fn new((shift_m, tilt_rad): (f64, f64), samples: usize, seed: u64) -> Self {
        Self {
            shift_m,
            tilt_rad,
            samples,
            seed,
        }
    }

    /// The fraction of the draws for which `holds` is true. Each draw is one call of
    /// `holds` with the generator, which it reads uniform numbers in [−1, 1] from; the
    /// generator's sequence runs on across the draws.
    pub fn fraction_held(&self, holds: impl FnMut(&mut XorShift64) -> bool) -> f64 {
        self.fraction_held_unless_first_fail(self.samples, holds)
    }

    /// [`Perturbation::fraction_held`], but 0 as soon as none of the first `first` draws
    /// holds (the remaining draws are not made): the same value whenever one of them
    /// holds.
    pub fn fraction_held_unless_first_fail(
        &self,
        first: usize,
        mut holds: impl FnMut(&mut XorShift64) -> bool,
    ) -> f64 {
        let mut random = XorShift64::new(self.seed);
        let draws = self.samples.max(1);
        let mut held = 0;
        for i in 0..draws {
            if i == first && held == 0 {
                return 0.0;
            }
            if holds(&mut random) {
                held += 1;
            }
        }
        held as f64 / draws as f64
    }
}

/// Two unit vectors that with the unit normal `n` form a right-handed orthonormal frame
/// (u × v = n).
pub(crate) fn tangent_basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = n.cross(&helper).normalize();
    (u, n.cross(&u))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fraction_stops_early_only_when_none_of_the_first_draws_holds() {
        let perturbation = Perturbation::new((0.002, 0.03), 16, 7);
        // Holds on the fifth draw only: with 4 first draws the count stops at 0; with all
        // 16 it is 1 of 16.
        let fifth_only = || {
            let mut draw = 0;
            move |_: &mut XorShift64| {
                draw += 1;
                draw == 5
            }
        };
        assert_eq!(
            perturbation.fraction_held_unless_first_fail(4, fifth_only()),
            0.0
        );
        assert_eq!(perturbation.fraction_held(fifth_only()), 1.0 / 16.0);
        // Holding on the third draw, the early stop changes nothing: every draw is made.
        let mut made = 0;
        let third = perturbation.fraction_held_unless_first_fail(4, |_| {
            made += 1;
            made == 3
        });
        assert_eq!((third, made), (1.0 / 16.0, 16));
        // The draws are the same generator's either way.
        let mut seen_early = Vec::new();
        perturbation.fraction_held_unless_first_fail(16, |r| {
            seen_early.push(r.unit());
            false
        });
        let mut seen = Vec::new();
        perturbation.fraction_held(|r| {
            seen.push(r.unit());
            false
        });
        assert_eq!(seen_early, seen);
    }
}
