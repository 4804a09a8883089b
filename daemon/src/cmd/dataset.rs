//! `pinpoint dataset`: training data for the project's suction FC-GQ-CNN — depth patches
//! of rendered views of procedurally generated parts, labelled with the analytic robust
//! seal probability — written as NumPy arrays for `tools/train_gqcnn.py`.

use anyhow::{Context, Result};
use grasp::encode_f32;
use grasp::{generate_dataset, DatasetConfig, PATCH_PX};
use std::path::PathBuf;

/// Arguments of `pinpoint dataset`.
#[derive(Debug, clap::Args)]
pub struct DatasetArgs {
    /// Output folder: `patches.npy` (N, 32, 32) m, `labels.npy` (N,), `parts.npy` (N,),
    /// `reachable.npy` (N,): 1 where the gripper's tool reaches the patch's grasp.
    #[arg(long)]
    pub out: PathBuf,
    /// First part seed (training and test sets use disjoint seed ranges).
    #[arg(long, default_value_t = 0)]
    pub first_seed: u64,
    /// Number of generated parts.
    #[arg(long, default_value_t = 70, value_parser = crate::options::size(1, 10_000))]
    pub parts: usize,
    /// Random views per part.
    #[arg(long, default_value_t = 3, value_parser = crate::options::size(1, 360))]
    pub views: usize,
    /// Patches per view.
    #[arg(long, default_value_t = 100, value_parser = crate::options::size(1, 10_000))]
    pub patches: usize,
    /// Part families, taken in turn (comma-separated); default: every training family but
    /// the held-out `hex-bar` and `frame`, which make the test set of unseen shapes.
    #[arg(long, value_delimiter = ',', value_parser = clap::builder::PossibleValuesParser::new(grasp::all_families()))]
    pub families: Vec<String>,
    /// Gripper file (TOML; README, "Gripper file"): the suction cup and the parallel jaw.
    /// Default: the built-in gripper (10 mm cup, 50 mm jaw).
    #[arg(long, value_parser = crate::options::existing_file)]
    pub gripper_config: Option<PathBuf>,
}

/// Runs the subcommand.
pub(crate) fn run(args: DatasetArgs) -> Result<()> {
    let mut config = DatasetConfig {
        first_seed: args.first_seed,
        parts: args.parts,
        views_per_part: args.views,
        patches_per_view: args.patches,
        gripper: crate::options::gripper_model(args.gripper_config.as_deref())?,
        ..DatasetConfig::default()
    };
    if !args.families.is_empty() {
        config.families = args.families.clone();
    }
    let data = generate_dataset(&config, &|done, total| {
        crate::progress::line(&format!("dataset: part {done}/{total}"));
    });
    crate::progress::clear();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let n = data.len();
    let write = |name: &str, bytes: Vec<u8>| {
        crate::atomic_file::write_atomically(&args.out.join(name), &bytes)
    };
    write(
        "patches.npy",
        encode_f32(&[n, PATCH_PX, PATCH_PX], &data.patches),
    )?;
    write("labels.npy", encode_f32(&[n], &data.labels))?;
    let parts: Vec<f32> = data.part_index.iter().map(|&p| p as f32).collect();
    write("parts.npy", encode_f32(&[n], &parts))?;
    let reachable: Vec<f32> = data
        .reachable
        .iter()
        .map(|&r| f32::from(u8::from(r)))
        .collect();
    write("reachable.npy", encode_f32(&[n], &reachable))?;
    let sealing = data.labels.iter().filter(|l| **l >= 0.5).count();
    eprintln!(
        "wrote {}: {n} patches from {} parts, {sealing} ({:.0} %) labelled sealing",
        args.out.display(),
        args.parts,
        100.0 * sealing as f64 / n.max(1) as f64
    );
    Ok(())
}
