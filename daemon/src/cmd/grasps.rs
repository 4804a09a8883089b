//! `pinpoint grasps`: read a part's grasp library.

use crate::library::{ApproachRetreat, GraspLibrary};
use anyhow::Result;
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
    /// Print every taught grasp, oldest first, with its id and priority.
    List {
        /// The grasp library (`*.grasps.json`).
        #[arg(value_parser = crate::options::existing_file)]
        library: PathBuf,
    },
    /// Write the grasps in the object frame as JSON a bin-picking system can import.
    Export {
        /// The grasp library (`*.grasps.json`).
        #[arg(value_parser = crate::options::existing_file)]
        library: PathBuf,
        /// Output file (standard output without it).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Distance of every pre-grasp position behind its grasp on the approach (m); by
        /// default each grasp's from its commit (the cell's `approach_distance_m`; 0.1 m for
        /// grasps taught before it was recorded).
        #[arg(long, value_parser = distance_m)]
        approach_distance_m: Option<f64>,
        /// Distance of every retreat position behind its grasp (m); by default each grasp's
        /// from its commit, as for `--approach-distance-m`.
        #[arg(long, value_parser = distance_m)]
        retreat_distance_m: Option<f64>,
        /// The part's candidate store, whose symmetries (`precompute --symmetry`) give every
        /// grasp its symmetric copies; by default the store beside the library
        /// (`NAME.ppc` for `NAME.grasps.json`) when there is one.
        #[arg(long, value_parser = crate::options::existing_file)]
        candidates: Option<PathBuf>,
    },
    /// Set the priority of one grasp (lower is tried first; new grasps go last).
    SetPriority {
        /// The grasp library (`*.grasps.json`).
        #[arg(value_parser = crate::options::existing_file)]
        library: PathBuf,
        /// The grasp's id (`pinpoint grasps list`).
        id: u64,
        /// Its new priority, 0 to 1 000 000 (`library::MAX_PRIORITY`; a new grasp gets one
        /// more than the largest).
        #[arg(value_parser = crate::options::count32(0, crate::library::MAX_PRIORITY))]
        priority: u32,
    },
}

/// Runs the subcommand.
pub(crate) fn run(args: GraspsArgs) -> Result<()> {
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
            for g in &lib.grasps {
                let p = g.position_in_object.map(|v| v * 1e3);
                let guess = g.guess_in_object.map(|v| v * 1e3);
                println!(
                    "id {:<4} priority {:<4} {:<12} at [{:7.2} {:7.2} {:7.2}] mm  Q {:.3}  UGM {:.3}  d {:5.1} mm  guess [{:7.2} {:7.2} {:7.2}] mm  view {}",
                    g.id, g.priority, g.gripper, p[0], p[1], p[2], g.quality, g.ugm, g.distance_m * 1e3, guess[0], guess[1], guess[2], g.view
                );
            }
        }
        GraspsAction::SetPriority {
            library,
            id,
            priority,
        } => {
            GraspLibrary::set_priority_locked(&library, id, priority)?;
            println!("{}: grasp {id} has priority {priority}", library.display());
        }
        GraspsAction::Export {
            library,
            out,
            approach_distance_m,
            retreat_distance_m,
            candidates,
        } => {
            let store = store_of_library(&library, candidates.as_deref());
            if let Some(path) = &out {
                use crate::output_paths::PathArg;
                // Every input: the library and the store read for its symmetries, the one
                // given or the one found beside the library.
                let mut inputs = vec![PathArg::new("LIBRARY", &library)];
                inputs.extend(store.as_deref().map(|store| {
                    let option = if candidates.is_some() {
                        "--candidates"
                    } else {
                        "(the store beside LIBRARY)"
                    };
                    PathArg::new(option, store)
                }));
                crate::output_paths::check(&inputs, &[PathArg::new("--out", path)], &[])?;
            }
            let mut lib = GraspLibrary::load(&library)?;
            // Either option alone replaces that distance; the other stays each grasp's own.
            for g in &mut lib.grasps {
                g.approach_distance_m = approach_distance_m.or(g.approach_distance_m);
                g.retreat_distance_m = retreat_distance_m.or(g.retreat_distance_m);
            }
            let symmetries = part_symmetries(store.as_deref(), &lib)?;
            let text = serde_json::to_string_pretty(&lib.export_json(&symmetries))?;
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

/// The candidate store a library's export reads its part's symmetries from: `candidates`,
/// or `NAME.ppc` beside `NAME.grasps.json` when it exists; none without either.
fn store_of_library(
    library: &std::path::Path,
    candidates: Option<&std::path::Path>,
) -> Option<PathBuf> {
    let beside = library
        .to_str()
        .and_then(|name| name.strip_suffix(".grasps.json"))
        .map(|stem| PathBuf::from(format!("{stem}.ppc")))
        .filter(|path| path.is_file());
    candidates.map(PathBuf::from).or(beside)
}

/// The symmetries of the library's part from `store` ([`store_of_library`]); none without
/// one. A store of another part is an error.
fn part_symmetries(
    store: Option<&std::path::Path>,
    lib: &GraspLibrary,
) -> Result<Vec<grasp::Symmetry>> {
    let Some(path) = store else {
        return Ok(Vec::new());
    };
    let store = grasp::CandidateStore::read(path)?;
    let hash = format!("{:016x}", store.meta.mesh_hash);
    if store.meta.object_id != lib.object_id || hash != lib.mesh_hash {
        anyhow::bail!(
            "{}: the store is of part {} (mesh {hash}), the library of part {} (mesh {}); give the part's own store with --candidates",
            path.display(),
            store.meta.object_id,
            lib.object_id,
            lib.mesh_hash
        );
    }
    Ok(store.meta.symmetries)
}

/// A distance of 0 to 1 m.
fn distance_m(text: &str) -> Result<f64, String> {
    let d: f64 = text
        .parse()
        .map_err(|_| format!("`{text}` is not a number"))?;
    if ApproachRetreat::RANGE_M.contains(&d) {
        Ok(d)
    } else {
        Err(format!("{d} m is not a distance of 0 to 1 m"))
    }
}
