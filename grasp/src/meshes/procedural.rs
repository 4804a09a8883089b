//! Procedurally generated industrial parts for training data: extruded profiles of the
//! kinds a small factory handles — L and U brackets, stepped blocks, gears standing on a
//! tooth, shafts with flats lying on the table, hexagon bars, T-slots — with random sizes
//! from a seed. Every part is watertight, in metres, resting at z = 0.

use crate::meshes::mesh::Mesh;
use crate::meshes::part::extrude;
use base::rng::XorShift64Star;

/// Families of generated parts.
pub const FAMILIES: [&str; 7] = [
    "l-bracket",
    "u-channel",
    "stepped-block",
    "gear",
    "shaft-with-flats",
    "hex-bar",
    "t-slot",
];

/// Every family of training and test parts: the extruded [`FAMILIES`], then the
/// `meshes::assemblies::ASSEMBLY_FAMILIES`.
pub fn all_families() -> impl Iterator<Item = &'static str> + Clone {
    FAMILIES
        .iter()
        .chain(crate::meshes::assemblies::ASSEMBLY_FAMILIES.iter())
        .copied()
}

/// Families no training set holds, so that a test set of them measures generalisation to
/// shapes the network never saw: a prism (flat faces meeting at 120°) and a frame (a hole,
/// thin members).
pub const HELD_OUT_FAMILIES: [&str; 2] = ["hex-bar", "frame"];

/// A part of the [`all_families`] member `family` from `seed`; `None` for another
/// name.
pub(crate) fn training_part(family: &str, seed: u64) -> Option<Mesh> {
    if let Some(index) = FAMILIES.iter().position(|f| *f == family) {
        return Some(family_part(index, seed).1);
    }
    crate::meshes::assemblies::assembly(family, seed)
}

/// A regular polygon of `n` sides and circumradius `r` centred at (cx, cz), CCW in x–z.
fn circle(n: usize, r: f64, cx: f64, cz: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let a = core::f64::consts::TAU * k as f64 / n as f64 - core::f64::consts::FRAC_PI_2;
            [cx + r * a.cos(), cz + r * a.sin()]
        })
        .collect()
}

/// Shifts a profile so that its lowest point is at z = 0 and it is centred in x.
fn rest(mut profile: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    let low = profile.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let (x0, x1) = profile
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p[0]), b.max(p[0]))
        });
    for p in &mut profile {
        p[0] -= 0.5 * (x0 + x1);
        p[1] -= low;
    }
    profile
}

/// A random part of `family` (index into [`FAMILIES`], taken modulo) from `seed`; returns
/// its name and mesh.
pub fn family_part(family: usize, seed: u64) -> (String, Mesh) {
    let mut r = XorShift64Star::new(seed ^ (family as u64) << 32);
    let family = family % FAMILIES.len();
    let depth = r.uniform(0.02, 0.08);
    let profile = match FAMILIES[family] {
        "l-bracket" => {
            let (w, h, t) = (
                r.uniform(0.03, 0.08),
                r.uniform(0.02, 0.06),
                r.uniform(0.004, 0.012),
            );
            vec![[0.0, 0.0], [w, 0.0], [w, t], [t, t], [t, h], [0.0, h]]
        }
        "u-channel" => {
            let (w, h, t) = (
                r.uniform(0.03, 0.08),
                r.uniform(0.015, 0.04),
                r.uniform(0.004, 0.01),
            );
            vec![
                [0.0, 0.0],
                [w, 0.0],
                [w, h],
                [w - t, h],
                [w - t, t],
                [t, t],
                [t, h],
                [0.0, h],
            ]
        }
        "stepped-block" => {
            let (l, h) = (r.uniform(0.04, 0.09), r.uniform(0.02, 0.05));
            let (sl, sh) = (r.uniform(0.3, 0.6) * l, r.uniform(0.3, 0.7) * h);
            let c = r.uniform(0.0, 0.3) * (h - sh).min(l - sl);
            vec![
                [0.0, 0.0],
                [l, 0.0],
                [l, sh],
                [l - sl, sh],
                [l - sl, h],
                [c, h],
                [0.0, h - c],
            ]
        }
        "gear" => {
            let teeth = 8 + r.pick(12);
            let radius = r.uniform(0.02, 0.045);
            let tooth = r.uniform(0.1, 0.2) * radius;
            let mut p = Vec::new();
            for k in 0..teeth {
                for (f, dr) in [(0.0, -tooth), (0.2, tooth), (0.5, tooth), (0.7, -tooth)] {
                    let a = core::f64::consts::TAU * (k as f64 + f) / teeth as f64;
                    p.push([(radius + dr) * a.cos(), (radius + dr) * a.sin()]);
                }
            }
            p
        }
        "shaft-with-flats" => {
            let radius = r.uniform(0.008, 0.025);
            let flat = r.uniform(0.6, 0.9) * radius;
            circle(32, radius, 0.0, 0.0)
                .into_iter()
                .map(|[x, z]| [x, z.clamp(-flat, flat)])
                .fold(Vec::<[f64; 2]>::new(), |mut acc, q| {
                    if acc
                        .last()
                        .is_none_or(|l| (l[0] - q[0]).hypot(l[1] - q[1]) > 1e-6)
                    {
                        acc.push(q);
                    }
                    acc
                })
        }
        "hex-bar" => circle(6, r.uniform(0.01, 0.03), 0.0, 0.0),
        _ => {
            let (w, h) = (r.uniform(0.03, 0.07), r.uniform(0.02, 0.05));
            let (slot_w, slot_h) = (r.uniform(0.3, 0.5) * w, r.uniform(0.3, 0.6) * h);
            let (x0, x1) = (0.5 * (w - slot_w), 0.5 * (w + slot_w));
            vec![
                [0.0, 0.0],
                [w, 0.0],
                [w, h],
                [x1, h],
                [x1, h - slot_h],
                [x0, h - slot_h],
                [x0, h],
                [0.0, h],
            ]
        }
    };
    let mut profile = rest(profile);
    // The closing duplicate of a clamped circle would make a zero-length edge.
    if profile.len() > 3 {
        let (first, last) = (profile[0], profile[profile.len() - 1]);
        if (first[0] - last[0]).hypot(first[1] - last[1]) < 1e-6 {
            profile.pop();
        }
    }
    (
        format!("{}-{seed}", FAMILIES[family]),
        extrude(&profile, depth),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn training_families_are_the_extruded_then_the_assemblies() {
        let all: Vec<&str> = all_families().collect();
        assert_eq!(all.len(), 11);
        assert_eq!(&all[..FAMILIES.len()], &FAMILIES[..]);
        assert_eq!(
            &all[FAMILIES.len()..],
            &crate::meshes::assemblies::ASSEMBLY_FAMILIES[..]
        );
        for family in &all {
            assert!(training_part(family, 3).is_some(), "{family}");
        }
        assert!(HELD_OUT_FAMILIES.iter().all(|f| all.contains(f)));
        assert_eq!(training_part("l-bracket", 4), Some(family_part(0, 4).1));
    }

    #[test]
    fn every_family_is_watertight_and_plausible() {
        for family in 0..FAMILIES.len() {
            for seed in 0..5 {
                let (name, mesh) = family_part(family, seed);
                let report = mesh.check();
                assert!(report.watertight, "{name}");
                assert_eq!(report.degenerate_triangles, 0, "{name}");
                assert!(!report.implausible_size, "{name}");
                let (low, high) = mesh.bounds();
                assert!(low[2].abs() < 1e-12, "{name} rests on z = 0");
                assert!(
                    high.iter()
                        .zip(&low)
                        .all(|(h, l)| h - l > 0.005 && h - l < 0.2),
                    "{name}"
                );
                assert_eq!(family_part(family, seed).1, mesh, "deterministic");
            }
        }
    }
}
