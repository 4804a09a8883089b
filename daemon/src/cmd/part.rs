//! `pinpoint part`: writes a bundled part's mesh.

use anyhow::{Context, Result};
use grasp::part::TestBlock;
use std::path::PathBuf;

/// Arguments of `pinpoint part`.
#[derive(Debug, clap::Args)]
pub struct PartArgs {
    /// Which part (`test-block`: the 75 × 30 × 40 mm stepped block).
    #[arg(default_value = "test-block")]
    pub name: String,
    /// Output OBJ file.
    #[arg(long)]
    pub out: PathBuf,
}

/// The OBJ text of the bundled test block, with its generator parameters in the header.
pub fn test_block_obj() -> String {
    let block = TestBlock::default();
    block.mesh().to_obj(&format!(
        "Pinpoint test block, written by `pinpoint part test-block` (grasp::part::TestBlock).\n\
         Parameters (m): {block:?}\nObject frame: origin at the centre of the bottom face, z up; metres."
    ))
}

/// The bundled test block as committed in `assets/` (the demo's default part).
pub const BUNDLED_TEST_BLOCK_OBJ: &str = include_str!("../../../assets/test_block.obj");

/// Runs the subcommand.
pub fn run(args: PartArgs) -> Result<()> {
    anyhow::ensure!(
        args.name == "test-block",
        "unknown part `{}`; available: test-block",
        args.name
    );
    std::fs::write(&args.out, test_block_obj())
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    println!("wrote {}", args.out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_asset_is_what_the_generator_writes() {
        assert_eq!(
            BUNDLED_TEST_BLOCK_OBJ,
            test_block_obj(),
            "regenerate with `pinpoint part test-block --out assets/test_block.obj`"
        );
    }
}
