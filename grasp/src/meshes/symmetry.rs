//! A part's rotational and mirror symmetries: found by testing the mesh against its own
//! rotations about its principal axes and reflections across the planes normal to them
//! (`auto`), or taken from the user (`z:6`). A grasp taught once then has a copy at every
//! symmetry, which the export lists and the selector may prefer.
//!
//! The test of one candidate symmetry: area-uniform points of the surface, moved by it, must
//! all lie within the tolerance of the surface.

use crate::meshes::mesh::Mesh;
use crate::meshes::surface_sampler::SurfaceSampler;
use base::frames::Pose;
use base::rng::XorShift64Star;
use nalgebra::{Matrix3, Point3, Rotation3, SymmetricEigen, Unit, UnitQuaternion, Vector3};
use parry3d::math::Vector as ParryVector;
use parry3d::query::PointQuery;
use parry3d::shape::TriMesh;

/// One symmetry of a part: `x ↦ linear · x + translation` in the object frame (m), a
/// rotation (`linear` proper) or a reflection (`linear` of determinant −1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Symmetry {
    /// The orthogonal part.
    pub linear: Matrix3<f64>,
    /// The translation (m).
    pub translation: Vector3<f64>,
}

impl Symmetry {
    /// The identity.
    pub fn identity() -> Self {
        Self {
            linear: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// The rotation by `angle_rad` about `axis` through `centre` (m).
    pub fn rotation(axis: &Unit<Vector3<f64>>, angle_rad: f64, centre: &Point3<f64>) -> Self {
        let linear = *Rotation3::from_axis_angle(axis, angle_rad).matrix();
        Self {
            linear,
            translation: centre.coords - linear * centre.coords,
        }
    }

    /// The reflection across the plane through `centre` (m) normal to `normal`.
    pub fn mirror(normal: &Unit<Vector3<f64>>, centre: &Point3<f64>) -> Self {
        let n = normal.into_inner();
        let linear = Matrix3::identity() - 2.0 * n * n.transpose();
        Self {
            linear,
            translation: centre.coords - linear * centre.coords,
        }
    }

    /// Whether it is a reflection (it turns a right-handed frame left-handed).
    pub fn is_mirror(&self) -> bool {
        self.linear.determinant() < 0.0
    }

    /// Where it moves the point `p` (m).
    pub fn point(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.linear * p.coords + self.translation)
    }

    /// Where it turns the direction `v`.
    pub fn vector(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.linear * v
    }

    /// Where it moves the grasp frame `object_from_grasp` (object frame, m): its origin
    /// and its approach (z) and closing (x) axes moved, the frame right-handed again after
    /// a mirror (y = z × x).
    pub fn grasp_pose(&self, object_from_grasp: &Pose) -> Pose {
        let rotation = object_from_grasp.rotation;
        let z = self.vector(&(rotation * Vector3::z()));
        let x = self.vector(&(rotation * Vector3::x()));
        let moved = UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[
            x,
            z.cross(&x),
            z,
        ]));
        let origin = self.point(&Point3::from(object_from_grasp.translation.vector));
        Pose::from_parts(origin.into(), moved)
    }

    /// `self` after `other`.
    pub fn after(&self, other: &Symmetry) -> Self {
        Self {
            linear: self.linear * other.linear,
            translation: self.linear * other.translation + self.translation,
        }
    }

    /// Whether two symmetries agree to within `tolerance` (matrix entries; m).
    pub fn approx_eq(&self, other: &Symmetry, tolerance: f64) -> bool {
        (self.linear - other.linear).amax() < tolerance
            && (self.translation - other.translation).amax() < tolerance
    }
}

/// What the user asks `precompute --symmetry` for.
#[derive(Debug, Clone, PartialEq)]
pub enum SymmetrySpec {
    /// No symmetry: every grasp stands alone.
    None,
    /// Find them ([`detect`]).
    Auto,
    /// Given ones: rotations of order N about object axes through the part's centroid, and
    /// reflections across the planes through it normal to object axes.
    Given(Vec<GivenSymmetry>),
}

/// One symmetry the user names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GivenSymmetry {
    /// `x:N`, `y:N`, `z:N`: rotations by multiples of 360°/N about that object axis.
    Rotation {
        /// 0 x, 1 y, 2 z.
        axis: usize,
        /// N ≥ 2.
        order: u32,
    },
    /// `mirror-x`, …: the reflection across the plane normal to that object axis.
    Mirror {
        /// 0 x, 1 y, 2 z.
        axis: usize,
    },
}

/// Most copies of a grasp a symmetry group may make (a 64-tooth gear with its mirrors
/// makes 255).
pub const MAX_GROUP: usize = 256;

/// Highest rotation order `auto` tests about an axis.
pub const MAX_ORDER: u32 = 64;

impl SymmetrySpec {
    /// Parses `auto`, `none`, or a comma-separated list of `x:N`, `y:N`, `z:N` (N in
    /// 2..=64) and `mirror-x`, `mirror-y`, `mirror-z`.
    pub fn parse(text: &str) -> Result<Self, String> {
        match text.trim() {
            "auto" => return Ok(Self::Auto),
            "none" => return Ok(Self::None),
            _ => {}
        }
        let axis_of = |name: &str| match name {
            "x" => Some(0),
            "y" => Some(1),
            "z" => Some(2),
            _ => None,
        };
        let mut given = Vec::new();
        for item in text.split(',').map(str::trim) {
            let parsed = if let Some(name) = item.strip_prefix("mirror-") {
                axis_of(name).map(|axis| GivenSymmetry::Mirror { axis })
            } else if let Some((name, order)) = item.split_once(':') {
                match (axis_of(name), order.parse::<u32>()) {
                    (Some(axis), Ok(order)) if (2..=MAX_ORDER).contains(&order) => {
                        Some(GivenSymmetry::Rotation { axis, order })
                    }
                    _ => None,
                }
            } else {
                None
            };
            given.push(parsed.ok_or_else(|| {
                format!("`{item}`: expected auto, none, or a list of x:N, y:N, z:N (N 2–{MAX_ORDER}) and mirror-x, mirror-y, mirror-z")
            })?);
        }
        Ok(Self::Given(given))
    }
}

/// A rotation axis or mirror plane found or given, for the report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SymmetryElement {
    /// Rotations of order `order` about `axis` through the centroid.
    Axis {
        /// Unit axis (object frame).
        axis: Vector3<f64>,
        /// N: rotations by multiples of 360°/N.
        order: u32,
    },
    /// The reflection across the plane through the centroid normal to `normal`.
    Plane {
        /// Unit normal (object frame).
        normal: Vector3<f64>,
    },
}

/// A part's symmetries: the elements found (or given) and the whole group they generate.
#[derive(Debug, Clone, PartialEq)]
pub struct SymmetryGroup {
    /// The centroid of the part's surface every symmetry keeps (m, object frame).
    pub centre: Point3<f64>,
    /// The axes and planes, as found.
    pub elements: Vec<SymmetryElement>,
    /// Every symmetry but the identity, each once, in a fixed order.
    pub symmetries: Vec<Symmetry>,
}

impl SymmetryGroup {
    /// No symmetry.
    pub fn none() -> Self {
        Self {
            centre: Point3::origin(),
            elements: Vec::new(),
            symmetries: Vec::new(),
        }
    }

    /// The group of the given symmetries (closed under composition, at most [`MAX_GROUP`]).
    pub fn from_symmetries(symmetries: &[Symmetry]) -> Self {
        Self {
            centre: Point3::origin(),
            elements: Vec::new(),
            symmetries: closure(symmetries),
        }
    }

    /// The rotation axes' orders, highest first: `[4, 2, 2]` for a square bar.
    pub fn rotation_orders(&self) -> Vec<u32> {
        let mut orders: Vec<u32> = self
            .elements
            .iter()
            .filter_map(|e| match e {
                SymmetryElement::Axis { order, .. } => Some(*order),
                SymmetryElement::Plane { .. } => None,
            })
            .collect();
        orders.sort_unstable_by(|a, b| b.cmp(a));
        orders
    }

    /// One line per element, for `precompute`'s report.
    pub fn describe(&self) -> Vec<String> {
        // Components that print as zero print without a sign.
        let tidy =
            |v: Vector3<f64>, scale: f64| v.map(|x| if (x * scale).abs() < 5e-4 { 0.0 } else { x });
        let c = tidy(self.centre.coords * 1e3, 10.0);
        let mut lines: Vec<String> = self
            .elements
            .iter()
            .map(|e| match e {
                SymmetryElement::Axis { axis, order } => {
                    let a = tidy(*axis, 1.0);
                    format!(
                        "C{order} about [{:.3} {:.3} {:.3}] through [{:.1} {:.1} {:.1}] mm",
                        a.x, a.y, a.z, c.x, c.y, c.z
                    )
                }
                SymmetryElement::Plane { normal } => {
                    let n = tidy(*normal, 1.0);
                    format!(
                        "mirror plane normal to [{:.3} {:.3} {:.3}] through [{:.1} {:.1} {:.1}] mm",
                        n.x, n.y, n.z, c.x, c.y, c.z
                    )
                }
            })
            .collect();
        lines.push(format!(
            "{} symmetric copies of every grasp",
            self.symmetries.len()
        ));
        if self.symmetries.len() + 1 >= MAX_GROUP {
            lines.push(format!(
                "the group reached its limit of {MAX_GROUP} without closing: the symmetries found do not agree with each other; give them with --symmetry"
            ));
        }
        lines
    }
}

/// Matrix entries and translations (m) within which two products of generators are the
/// same symmetry. A mesh written with 6 decimals gives axes a few 1e-6 off, and products of
/// such generators drift apart by as much; two distinct symmetries of a finite group differ
/// by at least a 64th of a turn (entries ~0.1 apart).
const SAME_SYMMETRY: f64 = 1e-3;

/// The non-identity elements of the group `generators` generate, each once (to
/// [`SAME_SYMMETRY`]), at most [`MAX_GROUP`] − 1 of them.
fn closure(generators: &[Symmetry]) -> Vec<Symmetry> {
    let identity = Symmetry::identity();
    let mut group = vec![identity];
    let mut frontier = vec![identity];
    while let Some(g) = frontier.pop() {
        for s in generators {
            let next = s.after(&g);
            if group.iter().all(|h| !h.approx_eq(&next, SAME_SYMMETRY)) && group.len() < MAX_GROUP {
                group.push(next);
                frontier.push(next);
            }
        }
    }
    group.remove(0);
    group
}

/// The part's surface, ready for the test of a candidate symmetry.
struct SurfaceTest {
    trimesh: TriMesh,
    points: Vec<Point3<f64>>,
    tolerance_m: f64,
}

impl SurfaceTest {
    fn new(mesh: &Mesh, samples: usize, tolerance_m: f64) -> Option<Self> {
        let sampler = SurfaceSampler::new(mesh)?;
        let mut rng = XorShift64Star::new(0x5eed_5e77);
        let points = (0..samples)
            .map(|_| {
                sampler
                    .point(
                        rng.uniform(0.0, 1.0),
                        rng.uniform(0.0, 1.0),
                        rng.uniform(0.0, 1.0),
                    )
                    .0
            })
            .collect();
        let vertices = mesh
            .vertices
            .iter()
            .map(|v| ParryVector::new(v[0] as f32, v[1] as f32, v[2] as f32))
            .collect();
        let trimesh = TriMesh::new(vertices, mesh.triangles.clone()).ok()?;
        Some(Self {
            trimesh,
            points,
            tolerance_m,
        })
    }

    /// Whether every sample, moved by `symmetry`, lies on the surface (within tolerance).
    fn holds(&self, symmetry: &Symmetry) -> bool {
        self.points.iter().all(|p| {
            let q = symmetry.point(p);
            let q = ParryVector::new(q.x as f32, q.y as f32, q.z as f32);
            f64::from(self.trimesh.distance_to_local_point(q, false)) <= self.tolerance_m
        })
    }
}

/// Surface points the test moves.
const SAMPLES: usize = 2_000;

/// Distance (m) a moved surface point may lie off the surface: 0.2 % of the part's
/// diagonal, at least 0.1 mm.
fn tolerance_m(mesh: &Mesh) -> f64 {
    let (lo, hi) = mesh.bounds();
    let diagonal = (Vector3::from(hi) - Vector3::from(lo)).norm();
    (0.002 * diagonal).max(1e-4)
}

/// The centroid and principal axes of the surface (its area moments, exact for the
/// triangles), with their spreads (variances, m²), largest first.
fn principal_axes(mesh: &Mesh) -> (Point3<f64>, [(Vector3<f64>, f64); 3]) {
    let (mut area, mut first, mut second) = (0.0, Vector3::zeros(), Matrix3::zeros());
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| Vector3::from(mesh.vertices[i as usize]));
        let da = 0.5 * (b - a).cross(&(c - a)).norm();
        let sum = a + b + c;
        area += da;
        first += da * sum / 3.0;
        // ∫ x xᵀ dA over a triangle = A/12 · (Σ vᵢvᵢᵀ + (Σ vᵢ)(Σ vᵢ)ᵀ).
        second += da / 12.0
            * (a * a.transpose() + b * b.transpose() + c * c.transpose() + sum * sum.transpose());
    }
    let area = area.max(f64::MIN_POSITIVE);
    let centre = first / area;
    let covariance = second / area - centre * centre.transpose();
    let eigen = SymmetricEigen::new(covariance);
    let mut axes: Vec<(Vector3<f64>, f64)> = (0..3)
        .map(|k| {
            (
                eigen.eigenvectors.column(k).into_owned(),
                eigen.eigenvalues[k],
            )
        })
        .collect();
    axes.sort_by(|a, b| b.1.total_cmp(&a.1));
    (Point3::from(centre), [axes[0], axes[1], axes[2]])
}

/// Axes to try: the principal axes; and where two spreads agree within 2 % (a regular
/// or round cross-section, whose principal axes in that plane are arbitrary) the
/// directions in that plane towards the mesh's vertices and halfway between them, where a
/// prism's two-fold axes and mirror planes lie.
fn candidate_axes(
    mesh: &Mesh,
    centre: &Point3<f64>,
    axes: &[(Vector3<f64>, f64); 3],
) -> (Vec<Axis>, Vec<Axis>) {
    let principal = axes.iter().map(|(v, _)| Unit::new_normalize(*v)).collect();
    let mut in_plane = Vec::new();
    for (i, j) in [(0, 1), (1, 2), (0, 2)] {
        let (a, b) = (axes[i].1, axes[j].1);
        if (a - b).abs() > 0.02 * a.max(b) {
            continue;
        }
        let (u, v) = (axes[i].0, axes[j].0);
        // Directions modulo 180° (an axis and a plane normal read the same either way).
        let mut angles: Vec<f64> = mesh
            .vertices
            .iter()
            .filter_map(|p| {
                let d = Point3::from(*p) - centre;
                let (x, y) = (d.dot(&u), d.dot(&v));
                (x.hypot(y) > 1e-9).then(|| y.atan2(x).rem_euclid(core::f64::consts::PI))
            })
            .collect();
        angles.sort_by(f64::total_cmp);
        angles.dedup_by(|a, b| (*a - *b).abs() < 0.5f64.to_radians());
        angles.truncate(MAX_PLANE_DIRECTIONS);
        let halfway: Vec<f64> = angles
            .iter()
            .zip(angles.iter().cycle().skip(1))
            .map(|(a, b)| {
                let b = if b <= a {
                    b + core::f64::consts::PI
                } else {
                    *b
                };
                0.5 * (a + b)
            })
            .collect();
        for angle in angles.into_iter().chain(halfway) {
            in_plane.push(Unit::new_normalize(angle.cos() * u + angle.sin() * v));
        }
    }
    (principal, in_plane)
}

/// A unit direction (object frame).
type Axis = Unit<Vector3<f64>>;

/// Most vertex directions tried in a plane of equal spread.
const MAX_PLANE_DIRECTIONS: usize = 128;

/// Finds the part's symmetries: about each candidate axis the highest rotation order N
/// (≤ [`MAX_ORDER`]) whose rotation by 360°/N holds, and each mirror plane normal to a
/// candidate axis that holds; the group they generate. `None` for a mesh without area.
pub fn detect(mesh: &Mesh) -> Option<SymmetryGroup> {
    let test = SurfaceTest::new(mesh, SAMPLES, tolerance_m(mesh))?;
    let (centre, axes) = principal_axes(mesh);
    let (principal, in_plane) = candidate_axes(mesh, &centre, &axes);
    let mut elements: Vec<SymmetryElement> = Vec::new();
    let mut generators = Vec::new();
    let known = |elements: &[SymmetryElement], v: &Vector3<f64>, plane: bool| {
        elements.iter().any(|e| match e {
            SymmetryElement::Axis { axis, .. } => !plane && axis.dot(v).abs() > 0.999,
            SymmetryElement::Plane { normal } => plane && normal.dot(v).abs() > 0.999,
        })
    };
    // About a principal axis any order; about a direction in a plane of equal spread only
    // a half turn (a prism's cross axes).
    let tries = principal
        .iter()
        .map(|a| (a, MAX_ORDER))
        .chain(in_plane.iter().map(|a| (a, 2)));
    for (axis, highest) in tries {
        if known(&elements, axis, false) {
            continue;
        }
        let turn =
            |n: u32| Symmetry::rotation(axis, core::f64::consts::TAU / f64::from(n), &centre);
        if let Some(order) = (2..=highest).rev().find(|&n| test.holds(&turn(n))) {
            elements.push(SymmetryElement::Axis {
                axis: canonical(axis.into_inner()),
                order,
            });
            generators.push(turn(order));
        }
    }
    for normal in principal.iter().chain(&in_plane) {
        let mirror = Symmetry::mirror(normal, &centre);
        if !known(&elements, normal, true) && test.holds(&mirror) {
            elements.push(SymmetryElement::Plane {
                normal: canonical(normal.into_inner()),
            });
            generators.push(mirror);
        }
    }
    Some(SymmetryGroup {
        centre,
        elements,
        symmetries: closure(&generators),
    })
}

/// The symmetries the user gives, about the part's surface centroid; each is checked
/// against the mesh and one that does not hold is an error naming it.
pub fn given(mesh: &Mesh, given: &[GivenSymmetry]) -> Result<SymmetryGroup, String> {
    let test = SurfaceTest::new(mesh, SAMPLES, tolerance_m(mesh))
        .ok_or_else(|| "the mesh has no surface".to_string())?;
    let (centre, _) = principal_axes(mesh);
    let mut elements = Vec::new();
    let mut generators = Vec::new();
    for g in given {
        let (symmetry, element, name) = match *g {
            GivenSymmetry::Rotation { axis, order } => {
                let a = Unit::new_normalize(Vector3::ith(axis, 1.0));
                (
                    Symmetry::rotation(&a, core::f64::consts::TAU / f64::from(order), &centre),
                    SymmetryElement::Axis {
                        axis: a.into_inner(),
                        order,
                    },
                    format!("{}:{order}", ["x", "y", "z"][axis]),
                )
            }
            GivenSymmetry::Mirror { axis } => {
                let n = Unit::new_normalize(Vector3::ith(axis, 1.0));
                (
                    Symmetry::mirror(&n, &centre),
                    SymmetryElement::Plane {
                        normal: n.into_inner(),
                    },
                    format!("mirror-{}", ["x", "y", "z"][axis]),
                )
            }
        };
        if !test.holds(&symmetry) {
            return Err(format!(
                "`{name}` is not a symmetry of the mesh (about its centroid, tolerance {:.2} mm); `--symmetry auto` finds the ones it has",
                test.tolerance_m * 1e3
            ));
        }
        elements.push(element);
        generators.push(symmetry);
    }
    Ok(SymmetryGroup {
        centre,
        elements,
        symmetries: closure(&generators),
    })
}

/// `v` with its largest component positive, so that an axis reads the same either way.
fn canonical(v: Vector3<f64>) -> Vector3<f64> {
    let k = v.iamax();
    if v[k] < 0.0 {
        -v
    } else {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meshes::part::extrude;
    use crate::meshes::procedural::family_part;

    fn axes_of(group: &SymmetryGroup) -> Vec<(Vector3<f64>, u32)> {
        group
            .elements
            .iter()
            .filter_map(|e| match e {
                SymmetryElement::Axis { axis, order } => Some((*axis, *order)),
                SymmetryElement::Plane { .. } => None,
            })
            .collect()
    }

    fn family(name: &str) -> Mesh {
        let index = crate::meshes::procedural::FAMILIES
            .iter()
            .position(|f| *f == name)
            .unwrap();
        // The bundled parts' seed (`assets/parts/*.obj`).
        family_part(index, 7).1
    }

    #[test]
    fn a_square_bar_has_a_four_fold_long_axis() {
        // 20 × 20 mm, 80 mm long along y.
        let bar = extrude(
            &[[-0.01, 0.0], [0.01, 0.0], [0.01, 0.02], [-0.01, 0.02]],
            0.08,
        );
        let group = detect(&bar).unwrap();
        let axes = axes_of(&group);
        let long = axes.iter().find(|(a, _)| a.y.abs() > 0.999).unwrap();
        assert_eq!(long.1, 4, "{axes:?}");
        // D4h: the four-fold axis, four two-fold axes across, five mirror planes; 15
        // non-identity symmetries.
        assert_eq!(group.rotation_orders(), vec![4, 2, 2, 2, 2], "{axes:?}");
        assert_eq!(group.symmetries.len(), 15);
        assert!((group.centre - Point3::new(0.0, 0.0, 0.01)).norm() < 1e-3);
    }

    #[test]
    fn a_rectangular_block_has_three_two_fold_axes() {
        let block = extrude(
            &[[-0.02, 0.0], [0.02, 0.0], [0.02, 0.03], [-0.02, 0.03]],
            0.06,
        );
        let group = detect(&block).unwrap();
        let axes = axes_of(&group);
        assert_eq!(group.rotation_orders(), vec![2, 2, 2], "{axes:?}");
        for k in 0..3 {
            assert!(axes.iter().any(|(a, _)| a[k].abs() > 0.999), "{axes:?}");
        }
        // With the three mirror planes: D2h, 7 non-identity symmetries.
        assert_eq!(group.symmetries.len(), 7);
    }

    #[test]
    fn the_bundled_gear_has_its_tooth_count_and_the_hex_bar_six() {
        let gear = family("gear");
        // Four profile points per tooth, two caps.
        let teeth = (gear.vertices.len() / 8) as u32;
        assert!((8..20).contains(&teeth));
        let orders = detect(&gear).unwrap().rotation_orders();
        assert_eq!(orders[0], teeth, "{orders:?}");
        let hex = detect(&family("hex-bar")).unwrap();
        assert_eq!(hex.rotation_orders()[0], 6, "{:?}", hex.elements);
        // D6h: 6 two-fold axes across the six-fold one.
        assert_eq!(hex.rotation_orders(), vec![6, 2, 2, 2, 2, 2, 2]);
        assert_eq!(hex.symmetries.len(), 23);
    }

    #[test]
    fn the_bundled_obj_files_rounded_to_micrometres_give_the_same_groups() {
        for (text, orders, count) in [
            (
                include_str!("../../../assets/parts/hex-bar.obj"),
                vec![6, 2, 2, 2, 2, 2, 2],
                23,
            ),
            (
                include_str!("../../../assets/parts/u-channel.obj"),
                vec![2],
                3,
            ),
        ] {
            let mesh = Mesh::parse_obj(text, "part.obj", 1.0).unwrap();
            let group = detect(&mesh).unwrap();
            assert_eq!(group.rotation_orders(), orders, "{:?}", group.elements);
            assert_eq!(group.symmetries.len(), count);
        }
        let gear = Mesh::parse_obj(
            include_str!("../../../assets/parts/gear.obj"),
            "gear.obj",
            1.0,
        )
        .unwrap();
        let teeth = gear.vertices.len() / 8;
        // D_Nh: N two-fold axes across the N-fold one, N + 1 mirror planes; 4N − 1.
        assert_eq!(detect(&gear).unwrap().symmetries.len(), 4 * teeth - 1);
    }

    #[test]
    fn the_l_bracket_has_no_rotation_only_the_mirror_of_its_extrusion() {
        let group = detect(&family("l-bracket")).unwrap();
        assert!(group.rotation_orders().is_empty(), "{:?}", group.elements);
        assert_eq!(group.elements.len(), 1, "{:?}", group.elements);
        assert!(
            matches!(group.elements[0], SymmetryElement::Plane { normal } if normal.y.abs() > 0.999)
        );
        assert_eq!(group.symmetries.len(), 1);
        assert!(group.symmetries[0].is_mirror());
    }

    #[test]
    fn given_symmetries_are_checked_and_parsed() {
        assert_eq!(SymmetrySpec::parse("auto").unwrap(), SymmetrySpec::Auto);
        assert_eq!(SymmetrySpec::parse("none").unwrap(), SymmetrySpec::None);
        assert_eq!(
            SymmetrySpec::parse("y:4, mirror-z").unwrap(),
            SymmetrySpec::Given(vec![
                GivenSymmetry::Rotation { axis: 1, order: 4 },
                GivenSymmetry::Mirror { axis: 2 }
            ])
        );
        for bad in ["q:4", "z:1", "z:65", "mirror-w", "z"] {
            let e = SymmetrySpec::parse(bad).unwrap_err();
            assert!(e.contains(bad), "{e}");
        }
        let bar = extrude(
            &[[-0.01, 0.0], [0.01, 0.0], [0.01, 0.02], [-0.01, 0.02]],
            0.08,
        );
        let group = given(&bar, &[GivenSymmetry::Rotation { axis: 1, order: 4 }]).unwrap();
        assert_eq!(group.symmetries.len(), 3);
        let e = given(&bar, &[GivenSymmetry::Rotation { axis: 0, order: 4 }]).unwrap_err();
        assert!(e.contains("x:4") && e.contains("not a symmetry"), "{e}");
    }

    #[test]
    fn every_symmetry_maps_the_surface_onto_itself_and_the_group_is_closed() {
        let group = detect(&family("hex-bar")).unwrap();
        let mesh = family("hex-bar");
        let test = SurfaceTest::new(&mesh, 500, tolerance_m(&mesh)).unwrap();
        for s in &group.symmetries {
            assert!(test.holds(s));
            for t in &group.symmetries {
                let st = s.after(t);
                assert!(
                    st.approx_eq(&Symmetry::identity(), 1e-6)
                        || group.symmetries.iter().any(|u| u.approx_eq(&st, 1e-6))
                );
            }
        }
    }
}
