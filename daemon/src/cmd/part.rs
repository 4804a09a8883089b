//! `pinpoint part`: writes a bundled part's mesh.

use crate::parts::{generated_obj, test_block_obj, BUNDLED_SEED};
use anyhow::{Context, Result};
use grasp::FAMILIES;
use std::path::PathBuf;

/// Arguments of `pinpoint part`.
#[derive(Debug, clap::Args)]
pub struct PartArgs {
    /// Which part: `test-block` (the 75 × 30 × 40 mm stepped block) or a generated family
    /// (l-bracket, u-channel, stepped-block, gear, shaft-with-flats, hex-bar, t-slot).
    #[arg(default_value = "test-block", value_parser = clap::builder::PossibleValuesParser::new(part_names()))]
    pub name: String,
    /// Seed of a generated family's sizes.
    #[arg(long, default_value_t = BUNDLED_SEED)]
    pub seed: u64,
    /// Output OBJ file.
    #[arg(long)]
    pub out: PathBuf,
}

/// The name of the bundled stepped block.
const TEST_BLOCK: &str = "test-block";

/// The names `pinpoint part` takes: the test block, then the generated families.
fn part_names() -> impl Iterator<Item = &'static str> {
    std::iter::once(TEST_BLOCK).chain(FAMILIES)
}

/// Runs the subcommand.
pub(crate) fn run(args: PartArgs) -> Result<()> {
    crate::output_paths::check(
        &[],
        &[crate::output_paths::PathArg::new("--out", &args.out)],
        &[],
    )?;
    let text = if args.name == TEST_BLOCK {
        test_block_obj()
    } else {
        generated_obj(&args.name, args.seed)
            .with_context(|| format!("unknown part `{}`", args.name))?
    };
    crate::atomic_file::write_atomically(&args.out, text.as_bytes())?;
    println!("wrote {}", args.out.display());
    Ok(())
}
