//! `pinpoint evaluate`: the paper's virtual experiment ([`crate::evaluation_run`]). For each
//! part, simulated initial guesses drawn uniformly by area over its visible surface; per
//! guess the grasp raw FC-GQ-CNN picks (best Q anywhere) against the UGM's choice near the
//! guess; per part and overall the mean and SD of UGM, distance, Q and the analytic robust
//! success of the chosen grasp, with two-sided Mann–Whitney U tests. Without `--mesh` it
//! runs the bundled parts. `pinpoint figure` draws one guess of one part.

use crate::evaluation_run::{
    experiment_json, markdown_tables, run_experiments, write_png, ExperimentConfig,
};
use crate::offline::{load_and_check, part_candidates, QualityModel, RenderOptions};
use crate::output_paths::{self, if_file, PathArg};
use anyhow::Result;
use grasp::Scene;
use grasp::ViewSphere;
use grasp::{describe_choice, guess_panel};
use grasp::{evaluate_part, EvaluationConfig, Evaluator};
use serde_json::json;
use shm_types::{Gripper, Grippers};
use std::path::PathBuf;

/// Arguments of `pinpoint evaluate`.
#[derive(Debug, clap::Args)]
pub struct EvaluateArgs {
    /// Part meshes (OBJ, STL, PLY; metres); default: the eight bundled parts.
    #[arg(long, num_args = 1.., value_parser = crate::options::existing_file)]
    pub mesh: Vec<PathBuf>,
    /// Guesses per part.
    #[arg(long, default_value_t = 100, value_parser = crate::options::size(1, 100_000))]
    pub guesses: usize,
    /// Seed of the guesses.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Density of the parts (kg/m³), for the weight a grasp must hold: aluminium 2700,
    /// steel 7850, ABS 1050.
    #[arg(long, default_value_t = grasp::DEFAULT_DENSITY_KG_M3, value_parser = crate::options::density)]
    pub density: f64,
    /// Gripper: `suction`, `parallel-jaw`, or `both` (one experiment per gripper, as the
    /// paper's Fig. 8).
    #[arg(long, value_enum, default_value_t = Grippers::Suction)]
    pub gripper: Grippers,
    /// Candidate quality: `shipped` (the project's suction FC-GQ-CNN), `analytic`, or an
    /// FC-GQ-CNN ONNX file; a gripper the model does not rate gets the analytic score.
    #[arg(long, default_value = "shipped")]
    pub model: String,
    /// Print the whole table as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Worker threads for rendering.
    #[arg(long, default_value_t = 2, value_parser = crate::options::size(1, 256))]
    pub threads: usize,
    /// Write, per part, the first guess's view panel and box plots (PNG) into this folder,
    /// and the pooled box plots.
    #[arg(long)]
    pub figures: Option<PathBuf>,
    /// Gripper file (TOML; README, "Gripper file"): the suction cup and the parallel jaw.
    /// Default: the built-in gripper (10 mm cup, 50 mm jaw).
    #[arg(long, value_parser = crate::options::existing_file)]
    pub gripper_config: Option<PathBuf>,
    /// Choose only among the candidates the tool reaches (the gripper file's `[tool]`, over
    /// a 100 mm approach, against the part and its table), as the selector does when its
    /// cell names the part's mesh. Without it every candidate may be chosen, and the tables
    /// count the choices the tool could not reach.
    #[arg(long)]
    pub tool_check: bool,
    #[command(flatten)]
    pub check: crate::options::CheckArgs,
}

/// Arguments of `pinpoint figure`.
#[derive(Debug, clap::Args)]
pub struct FigureArgs {
    /// The part's mesh (metres).
    #[arg(long, value_parser = crate::options::existing_file)]
    pub mesh: PathBuf,
    /// The initial guess `x,y,z` (m, object frame); default: the evaluation's first guess.
    #[arg(long, value_parser = crate::options::point3)]
    pub guess: Option<[f64; 3]>,
    /// Candidate quality: `shipped`, `analytic` or an FC-GQ-CNN ONNX file.
    #[arg(long, default_value = "shipped")]
    pub model: String,
    /// Gripper: `suction` or `parallel-jaw`.
    #[arg(long, value_enum, default_value_t = Gripper::Suction)]
    pub gripper: Gripper,
    /// Density of the part (kg/m³), for the weight a grasp must hold: aluminium 2700,
    /// steel 7850, ABS 1050.
    #[arg(long, default_value_t = grasp::DEFAULT_DENSITY_KG_M3, value_parser = crate::options::density)]
    pub density: f64,
    /// Output PNG.
    #[arg(long)]
    pub out: PathBuf,
    /// Gripper file (TOML; README, "Gripper file"): the suction cup and the parallel jaw.
    /// Default: the built-in gripper (10 mm cup, 50 mm jaw).
    #[arg(long, value_parser = crate::options::existing_file)]
    pub gripper_config: Option<PathBuf>,
}

/// Runs `pinpoint figure`.
pub(crate) fn run_figure(args: FigureArgs) -> Result<()> {
    let mut inputs = vec![PathArg::new("--mesh", &args.mesh)];
    inputs.extend(if_file(&args.model).map(|p| PathArg::new("--model", p)));
    output_paths::check(&inputs, &[PathArg::new("--out", &args.out)], &[])?;
    let mesh = load_and_check(&args.mesh, 1.0)?;
    let teaching = ViewSphere::teaching_default().views();
    let model = QualityModel::load(&args.model, &teaching[0].intrinsics)?.model;
    let scene = Scene::with_density(&mesh, args.density)?;
    let config = EvaluationConfig {
        guesses: 1,
        density_kg_m3: args.density,
        gripper: crate::options::gripper_model(args.gripper_config.as_deref())?,
        ..EvaluationConfig::default()
    };
    let options = RenderOptions {
        threads: 2,
        gripper: config.gripper,
        ..RenderOptions::default()
    };
    let crate::offline::PartCandidates {
        views, candidates, ..
    } = part_candidates(
        &scene,
        &mesh,
        teaching,
        model.as_ref(),
        args.gripper.into(),
        &options,
        false,
    )?;
    let no_candidates = || anyhow::anyhow!("{}: no candidates", args.mesh.display());
    let outcome = match args.guess {
        Some(guess) => Evaluator::new(&mesh, &candidates, &config)
            .ok_or_else(no_candidates)?
            .outcome(&guess.into(), 1),
        None => evaluate_part(&mesh, &views, &candidates, &config)
            .and_then(|part| part.outcomes.first().copied())
            .ok_or_else(|| {
                let mesh = args.mesh.display();
                anyhow::anyhow!("{mesh}: no candidates or no visible surface")
            })?,
    };
    let panel = guess_panel(
        &scene,
        &views,
        &candidates,
        model.as_ref(),
        &outcome,
        config.epsilon_m,
    )?;
    write_png(&args.out, &panel)?;
    let [gx, gy, gz] = [outcome.guess.x, outcome.guess.y, outcome.guess.z].map(|v| v * 1e3);
    println!(
        "wrote {}: guess ({gx:.1}, {gy:.1}, {gz:.1}) mm; UGM choice {:.1} mm away, UGM {:.3}; raw best-Q {:.1} mm away, UGM {:.3}",
        args.out.display(),
        outcome.ugm.distance_m * 1e3,
        outcome.ugm.ugm,
        outcome.raw.distance_m * 1e3,
        outcome.raw.ugm
    );
    for (label, choice) in [("UGM choice", &outcome.ugm), ("raw best-Q", &outcome.raw)] {
        if let Some(i) = choice.candidate {
            println!(
                "{label}: {}",
                describe_choice(&candidates, &views, i, choice)
            );
        }
    }
    Ok(())
}

/// Runs the subcommand.
pub(crate) fn run(args: EvaluateArgs) -> Result<()> {
    let parts = if args.mesh.is_empty() {
        crate::parts::bundled_meshes()?
    } else {
        args.mesh
            .iter()
            .map(|p| Ok((p.display().to_string(), load_and_check(p, 1.0)?)))
            .collect::<Result<_>>()?
    };
    let views = ViewSphere::teaching_default().views();
    let model = QualityModel::load(&args.model, &views[0].intrinsics)?.model;
    let config = ExperimentConfig {
        evaluation: EvaluationConfig {
            guesses: args.guesses,
            seed: args.seed,
            density_kg_m3: args.density,
            gripper: crate::options::gripper_model(args.gripper_config.as_deref())?,
            tool_check: args.tool_check,
            ..EvaluationConfig::default()
        },
        threads: args.threads,
        figures: args.figures,
        model_name: args.model,
        check: args.check.analytic_check(),
        added_views: args.check.added_views,
    };
    let experiments = run_experiments(&parts, args.gripper, model.as_ref(), &config)?;
    if args.json {
        match &experiments[..] {
            [one] => println!("{}", experiment_json(one, &config)),
            all => println!(
                "{}",
                json!({"experiments": all.iter().map(|e| experiment_json(e, &config)).collect::<Vec<_>>()})
            ),
        }
        return Ok(());
    }
    let tables: Vec<String> = experiments.iter().map(markdown_tables).collect();
    print!("{}", tables.join("\n"));
    Ok(())
}
