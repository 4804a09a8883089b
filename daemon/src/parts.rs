//! The bundled parts: the test block the demo uses (as committed in `assets/`) and the
//! generated families of `assets/parts/`, as OBJ text with their generator in the header.

use grasp::TestBlock;
use grasp::{family_part, FAMILIES};
use grasp::{Mesh, MeshError};

/// Seed of the bundled generated parts in `assets/parts/`.
pub const BUNDLED_SEED: u64 = 7;

/// The OBJ text of generated part `family` with `seed`, its generator in the header.
pub fn generated_obj(family: &str, seed: u64) -> Option<String> {
    let index = FAMILIES.iter().position(|f| *f == family)?;
    let (name, mesh) = family_part(index, seed);
    Some(mesh.to_obj(&format!(
        "Pinpoint part {name}, written by `pinpoint part {family} --seed {seed}` (grasp::family_part({index}, {seed})).\n\
         Object frame: resting on z = 0, centred in x and y; metres."
    )))
}

/// The OBJ text of the bundled test block, with its generator parameters in the header.
pub fn test_block_obj() -> String {
    let block = TestBlock::default();
    block.mesh().to_obj(&format!(
        "Pinpoint test block, written by `pinpoint part test-block` (grasp::TestBlock).\n\
         Parameters (m): {block:?}\nObject frame: origin at the centre of the bottom face, z up; metres."
    ))
}

/// The bundled test block as committed in `assets/` (the demo's default part).
pub const BUNDLED_TEST_BLOCK_OBJ: &str = include_str!("../../assets/test_block.obj");

/// The evaluation's default parts, each with its name: the test block, then every generated
/// family with the bundled seed.
pub fn bundled_meshes() -> Result<Vec<(String, Mesh)>, MeshError> {
    let mut parts = vec![(
        "test-block".to_string(),
        Mesh::parse_obj(&test_block_obj(), "test-block", 1.0)?,
    )];
    for family in FAMILIES {
        let text = generated_obj(family, BUNDLED_SEED).unwrap_or_default();
        parts.push((family.to_string(), Mesh::parse_obj(&text, family, 1.0)?));
    }
    Ok(parts)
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
        for family in FAMILIES {
            let path = format!(
                "{}/../assets/parts/{family}.obj",
                env!("CARGO_MANIFEST_DIR")
            );
            let committed = std::fs::read_to_string(&path).unwrap_or_default();
            assert_eq!(
                committed,
                generated_obj(family, BUNDLED_SEED).unwrap(),
                "regenerate with `pinpoint part {family} --out assets/parts/{family}.obj`"
            );
            let mesh = grasp::Mesh::parse_obj(&committed, &path, 1.0).unwrap();
            assert!(mesh.check().watertight, "{family}");
        }
    }
}
