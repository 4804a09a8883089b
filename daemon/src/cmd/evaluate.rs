//! `pinpoint evaluate`: the paper's virtual experiment. For each part, simulated initial
//! guesses drawn uniformly by area over its visible surface; per guess the grasp raw
//! FC-GQ-CNN picks (best Q anywhere) against the UGM's choice near the guess; per part and
//! overall the mean and SD of UGM, distance, Q and the analytic robust success of the chosen
//! grasp, with two-sided Mann–Whitney U tests. Without `--mesh` it runs the bundled parts.

use crate::cmd::part::{generated_obj, test_block_obj, BUNDLED_SEED};
use crate::cmd::precompute::{load_and_check, model_candidates, RenderOptions};
use anyhow::Result;
use grasp::candidates::{CandidateConfig, Scene};
use grasp::evaluation::{evaluate_part, summarise, EvaluationConfig, GuessOutcome, Summary};
use grasp::mesh::Mesh;
use grasp::procedural::FAMILIES;
use grasp::store::Candidates;
use grasp::views::ViewSphere;
use serde_json::{json, Value};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `pinpoint evaluate`.
#[derive(Debug, clap::Args)]
pub struct EvaluateArgs {
    /// Part meshes (OBJ, STL, PLY; metres); default: the eight bundled parts.
    #[arg(long, num_args = 1.., value_parser = crate::cli::existing_file)]
    pub mesh: Vec<PathBuf>,
    /// Guesses per part.
    #[arg(long, default_value_t = 100)]
    pub guesses: usize,
    /// Seed of the guesses.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Gripper (suction only for now).
    #[arg(long, default_value = "suction", value_parser = ["suction"])]
    pub gripper: String,
    /// Candidate quality: `shipped` (the project's FC-GQ-CNN) or `analytic`.
    #[arg(long, default_value = "shipped", value_parser = ["shipped", "analytic"])]
    pub model: String,
    /// Print the whole table as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Worker threads for rendering.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
}

fn pair(values: &[(f64, f64); 2]) -> Value {
    json!({"raw": {"mean": values[0].0, "sd": values[0].1}, "ugm": {"mean": values[1].0, "sd": values[1].1}})
}

fn summary_json(s: &Summary) -> Value {
    let test =
        |t: &Option<grasp::stats::MannWhitney>| t.map(|t| json!({"u": t.u, "p_value": t.p_value}));
    json!({
        "guesses": s.guesses,
        "ugm_found": s.ugm_found,
        "ugm": pair(&s.ugm),
        "distance_m": pair(&s.distance_m),
        "quality": pair(&s.quality),
        "success": pair(&s.success),
        "mann_whitney": {"ugm": test(&s.tests[0]), "distance": test(&s.tests[1]), "success": test(&s.tests[2])},
    })
}

fn bundled() -> Result<Vec<(String, Mesh)>> {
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

/// Runs the subcommand.
pub fn run(args: EvaluateArgs) -> Result<()> {
    let parts = if args.mesh.is_empty() {
        bundled()?
    } else {
        args.mesh
            .iter()
            .map(|p| Ok((p.display().to_string(), load_and_check(p, 1.0)?)))
            .collect::<Result<_>>()?
    };
    let views = ViewSphere::dexnet_default().views();
    let config = EvaluationConfig {
        guesses: args.guesses,
        seed: args.seed,
        ..EvaluationConfig::default()
    };
    let k = views[0].intrinsics;
    let model = (args.model == "shipped")
        .then(|| crate::cmd::precompute::shipped_model(k.width as usize, k.height as usize))
        .transpose()?;
    let options = RenderOptions {
        threads: args.threads,
        ..RenderOptions::default()
    };
    let mut rows = Vec::new();
    let mut pooled: Vec<GuessOutcome> = Vec::new();
    let start = std::time::Instant::now();
    for (i, (name, mesh)) in parts.iter().enumerate() {
        eprint!(
            "\revaluate: part {}/{} ({name})        ",
            i + 1,
            parts.len()
        );
        let _ = std::io::stderr().flush();
        let scene = Scene::new(mesh)?;
        let list = match &model {
            Some(model) => model_candidates(&scene, &views, model, &options, false)?,
            None => scene.all_candidates(
                &views,
                &CandidateConfig::default(),
                args.threads,
                &|_, _| {},
            ),
        };
        let mut candidates = Candidates::default();
        for c in &list {
            candidates.push(c);
        }
        let Some(outcomes) = evaluate_part(mesh, &views, &candidates, &config) else {
            eprintln!("\nevaluate: {name}: no candidates or no visible surface; skipped");
            continue;
        };
        rows.push((name.clone(), summarise(&outcomes)));
        pooled.extend(outcomes);
    }
    eprintln!(
        "\revaluate: {} parts in {:.1} s                ",
        rows.len(),
        start.elapsed().as_secs_f64()
    );
    let overall = summarise(&pooled);
    if args.json {
        let parts: Vec<Value> = rows
            .iter()
            .map(|(name, s)| json!({"part": name, "summary": summary_json(s)}))
            .collect();
        println!(
            "{}",
            json!({"model": args.model, "gripper": args.gripper, "epsilon_m": config.epsilon_m, "guesses_per_part": args.guesses, "seed": args.seed, "parts": parts, "overall": summary_json(&overall)})
        );
        return Ok(());
    }
    println!("| part | UGM raw | UGM ours | p | distance raw (mm) | distance ours (mm) | p | success raw | success ours | p |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let p = |t: &Option<grasp::stats::MannWhitney>| {
        t.map_or("-".to_string(), |t| format!("{:.2e}", t.p_value))
    };
    for (name, s) in rows
        .iter()
        .chain(std::iter::once(&("overall".to_string(), overall)))
    {
        println!(
            "| {name} | {:.1} % ± {:.1} | {:.1} % ± {:.1} | {} | {:.1} ± {:.1} | {:.1} ± {:.1} | {} | {:.1} % | {:.1} % | {} |",
            100.0 * s.ugm[0].0,
            100.0 * s.ugm[0].1,
            100.0 * s.ugm[1].0,
            100.0 * s.ugm[1].1,
            p(&s.tests[0]),
            1e3 * s.distance_m[0].0,
            1e3 * s.distance_m[0].1,
            1e3 * s.distance_m[1].0,
            1e3 * s.distance_m[1].1,
            p(&s.tests[1]),
            100.0 * s.success[0].0,
            100.0 * s.success[1].0,
            p(&s.tests[2]),
        );
    }
    Ok(())
}
