//! `pinpoint inspect FILE.ppc`: validates a candidate store and prints its summary.

use anyhow::Result;
use grasp::CandidateStore;
use serde_json::json;
use shm_types::Gripper;
use std::path::PathBuf;

/// Arguments of `pinpoint inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// The candidate store.
    pub store: PathBuf,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Runs the subcommand: reading validates the header, sizes, values and checksum.
pub(crate) fn run(args: InspectArgs) -> Result<()> {
    let store = CandidateStore::read(&args.store)?;
    let c = &store.candidates;
    let m = &store.meta;
    let n = c.len();
    let (mut low, mut high) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in &c.position {
        for a in 0..3 {
            low[a] = low[a].min(p[a]);
            high[a] = high[a].max(p[a]);
        }
    }
    let mut sorted = c.quality.clone();
    sorted.sort_by(f32::total_cmp);
    let at = |q: f64| {
        sorted
            .get(((n.max(1) - 1) as f64 * q) as usize)
            .copied()
            .unwrap_or(0.0)
    };
    let above_half = c.quality.iter().filter(|q| **q > 0.5).count();
    let per_view: Vec<usize> = (0..m.object_from_view.len())
        .map(|k| c.view.iter().filter(|v| **v as usize == k).count())
        .collect();
    let suction = c.gripper.iter().filter(|g| **g == Gripper::Suction).count();
    let jaw_widths: Vec<f32> = (0..n)
        .filter(|&i| c.gripper[i] == Gripper::ParallelJaw)
        .map(|i| c.width[i])
        .collect();
    let (width_low, width_high) = jaw_widths
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), w| {
            (l.min(*w), h.max(*w))
        });
    let width_range = (!jaw_widths.is_empty()).then_some([width_low, width_high]);
    let mirrors = m.symmetries.iter().filter(|s| s.is_mirror()).count();
    let summary = json!({
        "file": args.store.display().to_string(),
        "object_id": m.object_id,
        "mesh_hash": format!("{:016x}", m.mesh_hash),
        "model": m.model_name,
        "model_hash": format!("{:016x}", m.model_hash),
        "density_kg_m3": (m.density_kg_m3 > 0.0).then_some(m.density_kg_m3),
        "gripper": {
            "hash": format!("{:016x}", m.gripper.hash()),
            "file": m.gripper.to_toml(),
        },
        "views": m.object_from_view.len(),
        "intrinsics": [m.intrinsics.fx, m.intrinsics.fy, m.intrinsics.cx, m.intrinsics.cy, m.intrinsics.width, m.intrinsics.height],
        "candidates": n,
        "candidates_per_view": per_view,
        "grippers": {"suction": suction, "parallel_jaw": jaw_widths.len()},
        "jaw_width_m": width_range,
        "quality": {"min": at(0.0), "median": at(0.5), "max": at(1.0), "above_0_5": above_half},
        "bounds_m": {"min": low, "max": high},
        "symmetries": {"count": m.symmetries.len(), "mirrors": mirrors},
    });
    if args.json {
        println!("{summary}");
    } else {
        println!("{}: valid", args.store.display());
        println!(
            "  part {} (mesh {:016x}), model {} ({:016x})",
            m.object_id,
            m.mesh_hash,
            m.model_name.escape_debug(),
            m.model_hash
        );
        if m.density_kg_m3 > 0.0 {
            println!(
                "  weight resistance for a part of {} kg/m³",
                m.density_kg_m3
            );
        } else {
            println!("  part density not recorded (a store written before it was)");
        }
        let (cup, jaw) = (&m.gripper.cup, &m.gripper.jaw);
        println!(
            "  gripper {:016x}: cup radius {:.1} mm, vacuum {:.0} kPa, lip stretch {:.2} mm; jaw opening {:.1} mm, grip {:.0} N",
            m.gripper.hash(),
            cup.radius_m * 1e3,
            cup.vacuum_pa * 1e-3,
            cup.max_stretch_m() * 1e3,
            jaw.max_width_m * 1e3,
            jaw.grip_force_n
        );
        println!(
            "  {} views, {n} candidates ({} to {} per view)",
            m.object_from_view.len(),
            per_view.iter().min().unwrap_or(&0),
            per_view.iter().max().unwrap_or(&0)
        );
        println!(
            "  {suction} suction, {} parallel jaw{}",
            jaw_widths.len(),
            width_range.map_or(String::new(), |[l, h]| format!(
                " (closing width {:.1} to {:.1} mm)",
                l * 1e3,
                h * 1e3
            ))
        );
        println!(
            "  quality min {:.3}, median {:.3}, max {:.3}; {above_half} above 0.5",
            at(0.0),
            at(0.5),
            at(1.0)
        );
        println!(
            "  {} symmetries of the part ({mirrors} of them mirrors): every taught grasp has as many copies on export",
            m.symmetries.len()
        );
        println!(
            "  candidates within [{:.1}, {:.1}] × [{:.1}, {:.1}] × [{:.1}, {:.1}] mm",
            low[0] * 1e3,
            high[0] * 1e3,
            low[1] * 1e3,
            high[1] * 1e3,
            low[2] * 1e3,
            high[2] * 1e3
        );
    }
    Ok(())
}
