//! Training parts beyond extruded profiles: random assemblies of boxes, cylinders and
//! spheres (curved and freeform surfaces, thin walls, small features, holes between
//! members, a wide spread of scales). Each member is a closed mesh; members overlap, so
//! the part is their union as ray casting sees it. Used only for training and test data
//! ([`crate::quality::dataset`]), never as bundled parts.

use crate::meshes::mesh::Mesh;
use crate::meshes::part::extrude;
use base::rng::Rng;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// Families of assemblies, listed after the extruded families in `procedural::all_families`.
pub(crate) const ASSEMBLY_FAMILIES: [&str; 4] = ["primitive-soup", "frame", "crossed-bars", "dome"];

/// A box of full sides `x`, `y`, `z` (m) centred on the origin.
pub(crate) fn cuboid(x: f64, y: f64, z: f64) -> Mesh {
    let (a, c) = (x / 2.0, z / 2.0);
    extrude(&[[-a, -c], [a, -c], [a, c], [-a, c]], y)
}

/// A cylinder of `radius` and `length` (m) along y, centred on the origin, with `sides`
/// facets.
pub(crate) fn cylinder(radius: f64, length: f64, sides: usize) -> Mesh {
    let profile: Vec<[f64; 2]> = (0..sides.max(3))
        .map(|k| {
            let a = core::f64::consts::TAU * k as f64 / sides.max(3) as f64;
            [radius * a.cos(), radius * a.sin()]
        })
        .collect();
    extrude(&profile, length)
}

/// A UV sphere of `radius` (m) centred on the origin: `rings` latitude bands of `sides`
/// facets, outward-facing triangles.
pub(crate) fn sphere(radius: f64, rings: usize, sides: usize) -> Mesh {
    let (rings, sides) = (rings.max(2), sides.max(3));
    let mut mesh = Mesh::default();
    mesh.vertices.push([0.0, 0.0, radius]);
    for i in 1..rings {
        let polar = core::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..sides {
            let a = core::f64::consts::TAU * j as f64 / sides as f64;
            mesh.vertices.push([
                radius * polar.sin() * a.cos(),
                radius * polar.sin() * a.sin(),
                radius * polar.cos(),
            ]);
        }
    }
    mesh.vertices.push([0.0, 0.0, -radius]);
    let bottom = (mesh.vertices.len() - 1) as u32;
    let at = |i: usize, j: usize| (1 + (i - 1) * sides + j % sides) as u32;
    for j in 0..sides {
        mesh.triangles.push([0, at(1, j), at(1, j + 1)]);
        mesh.triangles
            .push([bottom, at(rings - 1, j + 1), at(rings - 1, j)]);
    }
    for i in 1..rings - 1 {
        for j in 0..sides {
            let (a, b, c, d) = (at(i, j), at(i, j + 1), at(i + 1, j), at(i + 1, j + 1));
            mesh.triangles.push([a, c, d]);
            mesh.triangles.push([a, d, b]);
        }
    }
    mesh
}

/// Appends `member` moved by `pose` to `part`.
fn place(part: &mut Mesh, member: &Mesh, pose: &Isometry3<f64>) {
    let offset = part.vertices.len() as u32;
    part.vertices.extend(member.vertices.iter().map(|v| {
        let p = pose * Point3::new(v[0], v[1], v[2]);
        [p.x, p.y, p.z]
    }));
    part.triangles
        .extend(member.triangles.iter().map(|t| t.map(|i| i + offset)));
}

/// Centres the part in x and y and rests its lowest point on z = 0.
fn rest(part: &mut Mesh) {
    let (low, high) = part.bounds();
    let shift = [
        -0.5 * (low[0] + high[0]),
        -0.5 * (low[1] + high[1]),
        -low[2],
    ];
    for v in &mut part.vertices {
        for k in 0..3 {
            v[k] += shift[k];
        }
    }
}

/// A random member: a box, a cylinder or a sphere, of sizes between `small` and `large`
/// (m).
fn member(draw: &mut Rng, small: f64, large: f64) -> Mesh {
    match draw.pick(3) {
        0 => cuboid(
            draw.uniform(small, large),
            draw.uniform(small, large),
            draw.uniform(small, large),
        ),
        1 => cylinder(
            0.5 * draw.uniform(small, large),
            draw.uniform(small, large),
            12 + draw.pick(20),
        ),
        _ => sphere(
            0.5 * draw.uniform(small, large),
            8 + draw.pick(8),
            12 + draw.pick(12),
        ),
    }
}

/// The assembly of `family` (an [`ASSEMBLY_FAMILIES`] name) from `seed`, resting on z = 0;
/// `None` for another name.
pub(crate) fn assembly(family: &str, seed: u64) -> Option<Mesh> {
    let mut draw = Rng::new(seed ^ 0xA55E_4B1E);
    // Scale spread: a part's members are drawn relative to a size of 3–10 cm.
    let scale = draw.uniform(0.03, 0.10);
    let mut part = Mesh::default();
    match family {
        "primitive-soup" => {
            for _ in 0..2 + draw.pick(4) {
                let m = member(&mut draw, 0.1 * scale, 0.7 * scale);
                let at = Vector3::new(
                    draw.uniform(-0.3, 0.3) * scale,
                    draw.uniform(-0.3, 0.3) * scale,
                    draw.uniform(0.0, 0.3) * scale,
                );
                let pose = Isometry3::from_parts(Translation3::from(at), draw.rotation());
                place(&mut part, &m, &pose);
            }
        }
        "frame" => {
            // Four bars around a hole, lying flat, maybe with a boss on one bar.
            let (outer_x, outer_y) = (scale, draw.uniform(0.5, 1.0) * scale);
            let bar = draw.uniform(0.08, 0.3) * outer_y;
            let thickness = draw.uniform(0.003, 0.02);
            for (x, y, sx, sy) in [
                (0.0, 0.5 * (outer_y - bar), outer_x, bar),
                (0.0, -0.5 * (outer_y - bar), outer_x, bar),
                (0.5 * (outer_x - bar), 0.0, bar, outer_y),
                (-0.5 * (outer_x - bar), 0.0, bar, outer_y),
            ] {
                let pose = Isometry3::translation(x, y, 0.5 * thickness);
                place(&mut part, &cuboid(sx, sy, thickness), &pose);
            }
            if draw.pick(2) == 0 {
                let r = 0.4 * bar;
                let pose = Isometry3::from_parts(
                    Translation3::new(0.5 * (outer_x - bar), 0.0, thickness + 0.5 * r),
                    UnitQuaternion::from_axis_angle(
                        &Vector3::x_axis(),
                        core::f64::consts::FRAC_PI_2,
                    ),
                );
                place(&mut part, &cylinder(r, r, 16), &pose);
            }
        }
        "crossed-bars" => {
            // Two or three long thin bars stacked across each other.
            let mut z = 0.0;
            for _ in 0..2 + draw.pick(2) {
                let (w, h) = (draw.uniform(0.006, 0.02), draw.uniform(0.004, 0.015));
                let length = draw.uniform(0.6, 1.2) * scale;
                let bar = if draw.pick(2) == 0 {
                    cuboid(length, w, h)
                } else {
                    let mut round = cylinder(0.5 * h.max(w), length, 16);
                    let turn = UnitQuaternion::from_axis_angle(
                        &Vector3::z_axis(),
                        core::f64::consts::FRAC_PI_2,
                    );
                    for v in &mut round.vertices {
                        let p = turn * Point3::new(v[0], v[1], v[2]);
                        *v = [p.x, p.y, p.z];
                    }
                    round
                };
                let (_, high) = bar.bounds();
                let pose = Isometry3::from_parts(
                    Translation3::new(0.0, 0.0, z + high[2]),
                    UnitQuaternion::from_axis_angle(
                        &Vector3::z_axis(),
                        draw.uniform(0.0, core::f64::consts::PI),
                    ),
                );
                z += 0.8 * 2.0 * high[2];
                place(&mut part, &bar, &pose);
            }
        }
        "dome" => {
            // A sphere sunk into a plinth, or a capsule on its side: doubly curved faces.
            let r = draw.uniform(0.2, 0.5) * scale;
            if draw.pick(2) == 0 {
                let plinth = draw.uniform(0.005, 0.02);
                place(
                    &mut part,
                    &cuboid(2.4 * r, 2.4 * r, plinth),
                    &Isometry3::translation(0.0, 0.0, 0.5 * plinth),
                );
                place(
                    &mut part,
                    &sphere(r, 12, 24),
                    &Isometry3::translation(0.0, 0.0, plinth - draw.uniform(0.2, 0.6) * r),
                );
            } else {
                let length = draw.uniform(1.0, 3.0) * r;
                place(
                    &mut part,
                    &cylinder(r, length, 24),
                    &Isometry3::translation(0.0, 0.0, r),
                );
                for end in [-0.5, 0.5] {
                    place(
                        &mut part,
                        &sphere(r, 12, 24),
                        &Isometry3::translation(0.0, end * length, r),
                    );
                }
            }
        }
        _ => return None,
    }
    rest(&mut part);
    Some(part)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_enclose_their_analytic_volume() {
        let (v, _) = cuboid(0.01, 0.02, 0.03).mass_properties();
        assert!((v - 6e-6).abs() < 1e-12, "{v}");
        let (v, _) = cylinder(0.01, 0.05, 64).mass_properties();
        let exact = core::f64::consts::PI * 1e-4 * 0.05;
        assert!((v - exact).abs() / exact < 0.01, "{v}");
        let s = sphere(0.02, 32, 64);
        let (v, centre) = s.mass_properties();
        let exact = 4.0 / 3.0 * core::f64::consts::PI * 8e-6;
        assert!((v - exact).abs() / exact < 0.01, "{v} vs {exact}");
        assert!(centre.coords.norm() < 1e-9);
        assert!(s.check().watertight && s.check().degenerate_triangles == 0);
    }

    #[test]
    fn assemblies_rest_on_the_table_are_plausible_and_deterministic() {
        for family in ASSEMBLY_FAMILIES {
            for seed in 0..6 {
                let part = assembly(family, seed).unwrap();
                let (low, high) = part.bounds();
                assert!(low[2].abs() < 1e-12, "{family} {seed} rests on z = 0");
                let extent: Vec<f64> = (0..3).map(|k| high[k] - low[k]).collect();
                assert!(
                    extent.iter().all(|e| *e > 0.002 && *e < 0.25),
                    "{family} {seed}: {extent:?}"
                );
                assert!(part.check().degenerate_triangles == 0, "{family} {seed}");
                assert_eq!(assembly(family, seed), Some(part), "deterministic");
            }
        }
        assert_eq!(assembly("no-such-family", 1), None);
    }
}
