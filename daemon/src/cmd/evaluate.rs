//! `pinpoint evaluate`: the paper's virtual experiment. For each part, simulated initial
//! guesses drawn uniformly by area over its visible surface; per guess the grasp raw
//! FC-GQ-CNN picks (best Q anywhere) against the UGM's choice near the guess; per part and
//! overall the mean and SD of UGM, distance, Q and the analytic robust success of the chosen
//! grasp, with two-sided Mann–Whitney U tests. Without `--mesh` it runs the bundled parts.

use crate::offline::{load_and_check, QualityModel, RenderOptions};
use crate::output_paths::{self, if_file, PathArg};
use crate::parts::{generated_obj, test_block_obj, BUNDLED_SEED};
use anyhow::Result;
use grasp::candidates::Scene;
use grasp::evaluation::{evaluate_part, summarise, EvaluationConfig, GuessOutcome, Summary};
use grasp::mesh::Mesh;
use grasp::procedural::FAMILIES;
use grasp::store::Candidates;
use grasp::views::ViewSphere;
use serde_json::{json, Value};
use shm_types::{Gripper, Grippers};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `pinpoint evaluate`.
#[derive(Debug, clap::Args)]
pub struct EvaluateArgs {
    /// Part meshes (OBJ, STL, PLY; metres); default: the eight bundled parts.
    #[arg(long, num_args = 1.., value_parser = crate::cli::existing_file)]
    pub mesh: Vec<PathBuf>,
    /// Guesses per part.
    #[arg(long, default_value_t = 100, value_parser = crate::options::size(1, 100_000))]
    pub guesses: usize,
    /// Seed of the guesses.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Density of the parts (kg/m³), for the weight a grasp must hold: aluminium 2700,
    /// steel 7850, ABS 1050.
    #[arg(long, default_value_t = grasp::weight::DEFAULT_DENSITY_KG_M3, value_parser = crate::cli::density)]
    pub density: f64,
    /// Gripper: `suction`, `parallel-jaw`, or `both` (one experiment per gripper, as the
    /// paper's Fig. 8).
    #[arg(long, default_value = "suction", value_parser = crate::options::grippers(true))]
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
}

/// Arguments of `pinpoint figure`.
#[derive(Debug, clap::Args)]
pub struct FigureArgs {
    /// The part's mesh (metres).
    #[arg(long, value_parser = crate::cli::existing_file)]
    pub mesh: PathBuf,
    /// The initial guess `x,y,z` (m, object frame); default: the evaluation's first guess.
    #[arg(long)]
    pub guess: Option<String>,
    /// Candidate quality: `shipped`, `analytic` or an FC-GQ-CNN ONNX file.
    #[arg(long, default_value = "shipped")]
    pub model: String,
    /// Gripper: `suction` or `parallel-jaw`.
    #[arg(long, default_value = "suction", value_parser = crate::options::grippers(false))]
    pub gripper: Grippers,
    /// Density of the part (kg/m³), for the weight a grasp must hold: aluminium 2700,
    /// steel 7850, ABS 1050.
    #[arg(long, default_value_t = grasp::weight::DEFAULT_DENSITY_KG_M3, value_parser = crate::cli::density)]
    pub density: f64,
    /// Output PNG.
    #[arg(long)]
    pub out: PathBuf,
}

/// The Fig. 1-like panel of one guess: the view its UGM choice came from (else the raw
/// grasp's), with the Q map of that view.
pub fn guess_panel(
    scene: &Scene,
    views: &[grasp::views::View],
    candidates: &Candidates,
    model: Option<&grasp::gqcnn::Gqcnn>,
    outcome: &GuessOutcome,
    epsilon_m: f64,
) -> Result<grasp::figures::Canvas> {
    let pick = outcome.ugm.candidate.or(outcome.raw.candidate).unwrap_or(0);
    let view_index = candidates.view.get(pick).copied().unwrap_or(0) as usize;
    let view = &views[view_index.min(views.len() - 1)];
    let rendered = grasp::render::render(scene, view, 0.0, view_index as u64);
    let k = view.intrinsics;
    let suction_model = model.filter(|m| m.contract().gripper == Gripper::Suction);
    let suction_pick = candidates.gripper.get(pick) == Some(&Gripper::Suction);
    let map = match suction_model.filter(|_| suction_pick) {
        Some(model) => model.run(&rendered.depth, 0.0)?,
        None => {
            // The candidates of this view (analytic, or a parallel-jaw network's best angle
            // and depth per cell), on their 4 px grid.
            let (rows, cols) = (k.height as usize / 4, k.width as usize / 4);
            let mut q = vec![0.0f32; rows * cols];
            for i in 0..candidates.len() {
                if candidates.view[i] as usize == view_index {
                    let [u, v] = candidates.pixel[i];
                    let (h, w) = (
                        (v as usize / 4).min(rows - 1),
                        (u as usize / 4).min(cols - 1),
                    );
                    q[h * cols + w] = candidates.quality[i];
                }
            }
            grasp::gqcnn::QualityMap {
                rows,
                cols,
                bins: 1,
                q,
                stride_px: 4,
                offset_px: 0,
            }
        }
    };
    let camera_from_object = view.object_from_view.inverse();
    let project = |p: nalgebra::Point3<f64>| k.project(&(camera_from_object * p));
    let at = |i: Option<usize>| {
        i.and_then(|i| {
            project(nalgebra::Point3::from(
                candidates.position[i].map(f64::from),
            ))
        })
    };
    // A parallel-jaw grasp is drawn as its jaws: centre ± half the width along the axis.
    let jaws = |i: Option<usize>| {
        let i = i.filter(|&i| candidates.gripper[i] == Gripper::ParallelJaw)?;
        let centre = nalgebra::Point3::from(candidates.position[i].map(f64::from));
        let half = nalgebra::Vector3::from(candidates.axis[i].map(f64::from))
            * (f64::from(candidates.width[i]) / 2.0);
        Some([project(centre + half)?, project(centre - half)?])
    };
    let guess_in_camera = camera_from_object * outcome.guess;
    let marks = grasp::figures::Marks {
        guess: project(outcome.guess),
        radius_px: k.fx * epsilon_m / guess_in_camera.z.max(1e-3),
        raw: at(outcome.raw.candidate),
        chosen: at(outcome.ugm.candidate),
        raw_jaws: jaws(outcome.raw.candidate),
        chosen_jaws: jaws(outcome.ugm.candidate),
    };
    Ok(grasp::figures::view_panel(&rendered.depth, &map, &marks))
}

fn box_figure(outcomes: &[GuessOutcome], epsilon_m: f64) -> grasp::figures::Canvas {
    let column = |f: &dyn Fn(&GuessOutcome) -> (f64, f64)| -> (Vec<f64>, Vec<f64>) {
        outcomes.iter().map(f).unzip()
    };
    grasp::figures::box_plots(&[
        column(&|o| (o.raw.ugm, o.ugm.ugm)),
        column(&|o| (o.raw.distance_m / epsilon_m, o.ugm.distance_m / epsilon_m)),
        column(&|o| (o.raw.success, o.ugm.success)),
    ])
}

fn write_png(path: &std::path::Path, canvas: &grasp::figures::Canvas) -> Result<()> {
    let bytes = canvas
        .to_png()
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    crate::atomic_file::write_atomically(path, &bytes)
}

fn candidates_of(
    scene: &Scene,
    views: &[grasp::views::View],
    model: Option<&grasp::gqcnn::Gqcnn>,
    grippers: Grippers,
    threads: usize,
) -> Result<Candidates> {
    let options = RenderOptions {
        threads,
        ..RenderOptions::default()
    };
    crate::offline::candidates(scene, views, model, grippers, &options, false)
}

/// Runs `pinpoint figure`.
pub fn run_figure(args: FigureArgs) -> Result<()> {
    let mut inputs = vec![PathArg::new("--mesh", &args.mesh)];
    inputs.extend(if_file(&args.model).map(|p| PathArg::new("--model", p)));
    output_paths::check(&inputs, &[PathArg::new("--out", &args.out)], &[])?;
    let mesh = load_and_check(&args.mesh, 1.0)?;
    let views = ViewSphere::dexnet_default().views();
    let model = QualityModel::load(&args.model, &views[0].intrinsics)?.model;
    let scene = Scene::with_density(&mesh, args.density)?;
    let candidates = candidates_of(&scene, &views, model.as_ref(), args.gripper, 2)?;
    let config = EvaluationConfig {
        guesses: 1,
        density_kg_m3: args.density,
        ..EvaluationConfig::default()
    };
    let outcome = match &args.guess {
        Some(text) => {
            let v: Vec<f64> = text
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| anyhow::anyhow!("--guess {text}: expected x,y,z in metres"))?;
            anyhow::ensure!(
                v.len() == 3 && v.iter().all(|x| x.is_finite()),
                "--guess {text}: expected three finite numbers x,y,z (m)"
            );
            grasp::evaluation::Evaluator::new(&mesh, &candidates, &config)
                .ok_or_else(|| anyhow::anyhow!("{}: no candidates", args.mesh.display()))?
                .outcome(&nalgebra::Point3::new(v[0], v[1], v[2]), 1)
        }
        None => evaluate_part(&mesh, &views, &candidates, &config)
            .and_then(|o| o.first().copied())
            .ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: no candidates or no visible surface",
                    args.mesh.display()
                )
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
    println!(
        "wrote {}: guess ({:.1}, {:.1}, {:.1}) mm; UGM choice {:.1} mm away, UGM {:.3}; raw best-Q {:.1} mm away, UGM {:.3}",
        args.out.display(),
        outcome.guess.x * 1e3,
        outcome.guess.y * 1e3,
        outcome.guess.z * 1e3,
        outcome.ugm.distance_m * 1e3,
        outcome.ugm.ugm,
        outcome.raw.distance_m * 1e3,
        outcome.raw.ugm
    );
    for (label, choice) in [("UGM choice", &outcome.ugm), ("raw best-Q", &outcome.raw)] {
        if let Some(i) = choice.candidate {
            println!(
                "{label}: {}",
                describe_candidate(&candidates, &views, i, choice)
            );
        }
    }
    Ok(())
}

/// Where candidate `i` sits in 3-D, the approach it carries and how it was seen: the line
/// `pinpoint figure` prints for each choice.
fn describe_candidate(
    candidates: &Candidates,
    views: &[grasp::views::View],
    i: usize,
    choice: &grasp::evaluation::Choice,
) -> String {
    let [x, y, z] = candidates.position[i].map(|v| f64::from(v) * 1e3);
    let approach = nalgebra::Vector3::from(candidates.approach[i].map(f64::from));
    let view_index = candidates.view[i] as usize;
    let tilt = views
        .get(view_index)
        .map_or(f64::NAN, |v| approach.angle(&v.optical_axis()).to_degrees());
    let [u, v] = candidates.pixel[i];
    format!(
        "({x:.1}, {y:.1}, {z:.1}) mm, approach ({:.2}, {:.2}, {:.2}) {tilt:.0}° from view {view_index}'s optical axis, pixel ({u:.0}, {v:.0}); Q {:.3}, analytic robust success {:.3}",
        approach.x, approach.y, approach.z, choice.quality, choice.success
    )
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
        "calibration_gap": {"raw": s.calibration_gap()[0], "ugm": s.calibration_gap()[1]},
        "reliability": {"raw": reliability_json(&s.reliability[0]), "ugm": reliability_json(&s.reliability[1])},
    })
}

/// A reliability table as JSON rows; an empty bin's means are null.
fn reliability_json(table: &[grasp::evaluation::ReliabilityBin]) -> Value {
    let finite = |x: f64| x.is_finite().then_some(x);
    table
        .iter()
        .map(|b| json!({"q_from": b.q_from, "q_to": b.q_to, "count": b.count, "mean_quality": finite(b.mean_quality), "mean_success": finite(b.mean_success)}))
        .collect()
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

/// One experiment: every part with candidates for one gripper.
struct Experiment {
    gripper: Grippers,
    rows: Vec<(String, Summary)>,
    overall: Summary,
}

/// Runs the experiment for one gripper over `parts`, writing figures with `suffix`.
fn experiment(
    parts: &[(String, Mesh)],
    gripper: Grippers,
    model: Option<&grasp::gqcnn::Gqcnn>,
    args: &EvaluateArgs,
    suffix: &str,
) -> Result<Experiment> {
    let views = ViewSphere::dexnet_default().views();
    let config = evaluation_config(args);
    let mut rows = Vec::new();
    let mut pooled: Vec<GuessOutcome> = Vec::new();
    let start = std::time::Instant::now();
    for (i, (name, mesh)) in parts.iter().enumerate() {
        eprint!(
            "\revaluate ({}): part {}/{} ({name})        ",
            gripper.name(),
            i + 1,
            parts.len()
        );
        let _ = std::io::stderr().flush();
        let scene = Scene::with_density(mesh, config.density_kg_m3)?;
        let candidates = candidates_of(&scene, &views, model, gripper, args.threads)?;
        let Some(outcomes) = evaluate_part(mesh, &views, &candidates, &config) else {
            eprintln!("\nevaluate: {name}: no candidates or no visible surface; skipped");
            continue;
        };
        if let (Some(dir), Some(first)) = (&args.figures, outcomes.first()) {
            std::fs::create_dir_all(dir)?;
            let stem: String = name
                .rsplit('/')
                .next()
                .unwrap_or(name)
                .trim_end_matches(".obj")
                .chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() || c == '-' {
                        c
                    } else {
                        '_'
                    }
                })
                .collect();
            let panel = guess_panel(&scene, &views, &candidates, model, first, config.epsilon_m)?;
            write_png(&dir.join(format!("{stem}{suffix}_view.png")), &panel)?;
            write_png(
                &dir.join(format!("{stem}{suffix}_boxes.png")),
                &box_figure(&outcomes, config.epsilon_m),
            )?;
        }
        rows.push((name.clone(), summarise(&outcomes)));
        pooled.extend(outcomes);
    }
    eprintln!(
        "\revaluate ({}): {} parts in {:.1} s                ",
        gripper.name(),
        rows.len(),
        start.elapsed().as_secs_f64()
    );
    if let Some(dir) = &args.figures {
        write_png(
            &dir.join(format!("overall{suffix}_boxes.png")),
            &box_figure(&pooled, config.epsilon_m),
        )?;
    }
    Ok(Experiment {
        gripper,
        rows,
        overall: summarise(&pooled),
    })
}

fn evaluation_config(args: &EvaluateArgs) -> EvaluationConfig {
    EvaluationConfig {
        guesses: args.guesses,
        seed: args.seed,
        density_kg_m3: args.density,
        ..EvaluationConfig::default()
    }
}

fn experiment_json(e: &Experiment, args: &EvaluateArgs) -> Value {
    let parts: Vec<Value> = e
        .rows
        .iter()
        .map(|(name, s)| json!({"part": name, "summary": summary_json(s)}))
        .collect();
    json!({"model": args.model, "gripper": e.gripper.name(), "epsilon_m": evaluation_config(args).epsilon_m, "guesses_per_part": args.guesses, "seed": args.seed, "density_kg_m3": args.density, "parts": parts, "overall": summary_json(&e.overall)})
}

/// The experiment's rows, then the pooled one named `overall`.
fn rows_and_overall(e: &Experiment) -> impl Iterator<Item = (&str, &Summary)> {
    e.rows
        .iter()
        .map(|(name, s)| (name.as_str(), s))
        .chain(std::iter::once(("overall", &e.overall)))
}

fn print_table(e: &Experiment) {
    println!("| part ({}) | UGM raw | UGM ours | p | distance raw (mm) | distance ours (mm) | p | success raw | success ours | p |", e.gripper.name());
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let p = |t: &Option<grasp::stats::MannWhitney>| {
        t.map_or("-".to_string(), |t| format!("{:.2e}", t.p_value))
    };
    for (name, s) in rows_and_overall(e) {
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
    println!();
    println!(
        "| part ({}) | mean Q raw | mean success raw | mean Q ours | mean success ours |",
        e.gripper.name()
    );
    println!("| --- | --- | --- | --- | --- |");
    for (name, s) in rows_and_overall(e) {
        println!(
            "| {name} | {:.3} | {:.3} | {:.3} | {:.3} |",
            s.quality[0].0, s.success[0].0, s.quality[1].0, s.success[1].0
        );
    }
    println!();
    println!("| Q (overall, {}) | raw: choices | mean Q | mean success | ours: choices | mean Q | mean success |", e.gripper.name());
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    let cell = |x: f64| {
        if x.is_finite() {
            format!("{x:.3}")
        } else {
            "-".to_string()
        }
    };
    for (raw, ours) in e.overall.reliability[0]
        .iter()
        .zip(&e.overall.reliability[1])
    {
        println!(
            "| {:.1}–{:.1} | {} | {} | {} | {} | {} | {} |",
            raw.q_from,
            raw.q_to,
            raw.count,
            cell(raw.mean_quality),
            cell(raw.mean_success),
            ours.count,
            cell(ours.mean_quality),
            cell(ours.mean_success)
        );
    }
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
    let model = QualityModel::load(&args.model, &views[0].intrinsics)?.model;
    let experiments = match args.gripper {
        Grippers::Both => vec![
            experiment(&parts, Grippers::Suction, model.as_ref(), &args, "_suction")?,
            experiment(
                &parts,
                Grippers::ParallelJaw,
                model.as_ref(),
                &args,
                "_parallel_jaw",
            )?,
        ],
        Grippers::ParallelJaw => vec![experiment(
            &parts,
            Grippers::ParallelJaw,
            model.as_ref(),
            &args,
            "_parallel_jaw",
        )?],
        Grippers::Suction => vec![experiment(
            &parts,
            Grippers::Suction,
            model.as_ref(),
            &args,
            "",
        )?],
    };
    if args.json {
        match &experiments[..] {
            [one] => println!("{}", experiment_json(one, &args)),
            all => println!(
                "{}",
                json!({"experiments": all.iter().map(|e| experiment_json(e, &args)).collect::<Vec<_>>()})
            ),
        }
        return Ok(());
    }
    for (i, e) in experiments.iter().enumerate() {
        if i > 0 {
            println!();
        }
        print_table(e);
    }
    Ok(())
}
