//! `pinpoint grasps`: read a part's grasp library.

use crate::library::GraspLibrary;
use anyhow::Result;
use drivers::geometry::pose_from_parts;
use nalgebra::Vector3;
use serde_json::json;
use shm_types::Gripper;
use std::path::PathBuf;

/// Arguments of `pinpoint grasps`.
#[derive(Debug, clap::Args)]
pub struct GraspsArgs {
    /// What to do.
    #[command(subcommand)]
    pub action: GraspsAction,
}

/// Actions on a grasp library.
#[derive(Debug, clap::Subcommand)]
pub enum GraspsAction {
    /// Print every taught grasp, oldest first.
    List {
        /// The grasp library (`*.grasps.json`).
        #[arg(value_parser = crate::cli::existing_file)]
        library: PathBuf,
    },
    /// Write the grasps in the object frame as JSON a bin-picking system can import.
    Export {
        /// The grasp library (`*.grasps.json`).
        #[arg(value_parser = crate::cli::existing_file)]
        library: PathBuf,
        /// Output file (standard output without it).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// The export document: object frame, SI units, one entry per taught grasp.
pub fn export_json(library: &GraspLibrary) -> serde_json::Value {
    let grasps: Vec<_> = library
        .grasps
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let rotation = pose_from_parts([0.0; 3], g.quaternion_object_from_grasp).rotation;
            let approach = rotation * Vector3::z();
            let jaw = rotation * Vector3::x();
            let closing_axis =
                (g.gripper == Gripper::ParallelJaw.name()).then_some([jaw.x, jaw.y, jaw.z]);
            json!({
                "id": i,
                "gripper": g.gripper,
                "position_m": g.position_in_object,
                "quaternion_xyzw": g.quaternion_object_from_grasp,
                "approach": [approach.x, approach.y, approach.z],
                "closing_axis": closing_axis,
                "width_m": g.width_m,
                "quality": g.quality,
                "taught_unix_time_s": g.unix_time_s,
            })
        })
        .collect();
    json!({
        "format": "pinpoint-grasp-export",
        "version": 1,
        "object_id": library.object_id,
        "mesh_hash": library.mesh_hash,
        "frame": "object",
        "units": {"position": "m", "orientation": "unit quaternion [x, y, z, w], z axis = approach"},
        "grasps": grasps,
    })
}

/// Runs the subcommand.
pub fn run(args: GraspsArgs) -> Result<()> {
    match args.action {
        GraspsAction::List { library } => {
            let lib = GraspLibrary::load(&library)?;
            println!(
                "{}: part {} (mesh {}), {} taught grasps",
                library.display(),
                lib.object_id,
                lib.mesh_hash,
                lib.grasps.len()
            );
            for (i, g) in lib.grasps.iter().enumerate() {
                let p = g.position_in_object.map(|v| v * 1e3);
                let guess = g.guess_in_object.map(|v| v * 1e3);
                println!(
                    "{i:4}  {:<12} at [{:7.2} {:7.2} {:7.2}] mm  Q {:.3}  UGM {:.3}  d {:5.1} mm  guess [{:7.2} {:7.2} {:7.2}] mm  view {}",
                    g.gripper, p[0], p[1], p[2], g.quality, g.ugm, g.distance_m * 1e3, guess[0], guess[1], guess[2], g.view
                );
            }
        }
        GraspsAction::Export { library, out } => {
            if let Some(path) = &out {
                crate::output_paths::check(
                    &[crate::output_paths::PathArg::new("LIBRARY", &library)],
                    &[crate::output_paths::PathArg::new("--out", path)],
                    &[],
                )?;
            }
            let lib = GraspLibrary::load(&library)?;
            let text = serde_json::to_string_pretty(&export_json(&lib))?;
            match out {
                Some(path) => {
                    crate::atomic_file::write_atomically(&path, (text + "\n").as_bytes())?
                }
                None => println!("{text}"),
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::library::TaughtEntry;
    use crate::selector::rotation_with_z;

    #[test]
    fn export_is_in_the_object_frame_with_the_approach() {
        let mut lib = GraspLibrary::new(3, 0xabc);
        let approach = Vector3::new(0.0, -0.6, -0.8);
        let q = rotation_with_z(&approach);
        lib.grasps.push(TaughtEntry {
            t_commit_ns: 1,
            unix_time_s: 2.0,
            gripper: "suction".into(),
            position_in_object: [0.01, 0.02, 0.03],
            quaternion_object_from_grasp: [q.i, q.j, q.k, q.w],
            position_in_robot: [0.0; 3],
            quaternion_robot_from_grasp: [0.0, 0.0, 0.0, 1.0],
            width_m: 0.0,
            guess_in_object: [0.0; 3],
            quality: 0.9,
            distance_m: 0.01,
            ugm: 0.9,
            view: 1,
            pixel_uv: [0.0; 2],
        });
        let doc = export_json(&lib);
        assert_eq!(doc["frame"], "object");
        assert_eq!(doc["object_id"], 3);
        let g = &doc["grasps"][0];
        assert_eq!(g["position_m"][2], 0.03);
        for (k, want) in [0.0, -0.6, -0.8].iter().enumerate() {
            assert!((g["approach"][k].as_f64().unwrap() - want).abs() < 1e-12);
        }
    }
}
