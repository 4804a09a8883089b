//! The paper's virtual experiment over a set of parts, as `pinpoint evaluate` runs it: per
//! part the candidates of one gripper, the guesses' outcomes ([`grasp::evaluation`]) and
//! their summary, pooled over the parts; optionally the figures of each part; and the
//! experiment as JSON or as the Markdown tables of EVALUATION.md.

use crate::offline::{part_candidates, RenderOptions};
use anyhow::Result;
use grasp::Canvas;
use grasp::Gqcnn;
use grasp::Mesh;
use grasp::Scene;
use grasp::ViewSphere;
use grasp::{evaluate_part, summarise, EvaluationConfig, GuessOutcome, Reach, Summary};
use grasp::{guess_panel, outcome_boxes};
use serde_json::{json, Value};
use shm_types::Grippers;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// How an experiment runs.
#[derive(Debug, Clone)]
pub(crate) struct ExperimentConfig {
    /// The guesses, their seed, the density and the search radius.
    pub evaluation: EvaluationConfig,
    /// Worker threads for rendering.
    pub threads: usize,
    /// Folder for each part's figures and the pooled box plots, if any.
    pub figures: Option<PathBuf>,
    /// The quality source's name as the user gave it (recorded in the JSON).
    pub model_name: String,
    /// How the mesh checks a suction network's candidates.
    pub check: grasp::AnalyticCheck,
    /// Most views added where the teaching views reach no sealing face
    /// ([`crate::offline::part_candidates`]).
    pub added_views: usize,
}

/// One experiment: every part with candidates for one gripper.
#[derive(Debug)]
pub(crate) struct Experiment {
    /// The gripper whose candidates were rated.
    pub gripper: Grippers,
    /// Each part's name, summary and how many of its candidates the tool reaches (parts
    /// without candidates are left out).
    pub rows: Vec<(String, Summary, Reach)>,
    /// Per row, how its views reach the part's sealing surface (a suction network's only).
    pub coverage: Vec<Option<crate::offline::ViewCoverage>>,
    /// The summary pooled over every guess of every part.
    pub overall: Summary,
    /// The candidates the tool reaches, summed over the parts.
    pub overall_reach: Reach,
}

/// Writes `canvas` as a PNG at `path`, atomically.
pub(crate) fn write_png(path: &Path, canvas: &Canvas) -> Result<()> {
    let bytes = canvas
        .to_png()
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    crate::atomic_file::write_atomically(path, &bytes)
}

/// A part's name as a file stem: its last path component without `.obj`, anything but
/// ASCII letters, digits and `-` replaced by `_`.
fn figure_stem(name: &str) -> String {
    name.rsplit('/')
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
        .collect()
}

/// Runs the experiment for `gripper` over `parts`, writing figures whose names end in
/// `suffix`. Progress goes to stderr.
pub(crate) fn run_experiment(
    parts: &[(String, Mesh)],
    gripper: Grippers,
    model: Option<&Gqcnn>,
    config: &ExperimentConfig,
    suffix: &str,
) -> Result<Experiment> {
    let teaching = ViewSphere::teaching_default().views();
    let evaluation = &config.evaluation;
    let mut rows = Vec::new();
    let mut coverage = Vec::new();
    let mut pooled: Vec<GuessOutcome> = Vec::new();
    let start = std::time::Instant::now();
    for (i, (name, mesh)) in parts.iter().enumerate() {
        crate::progress::line(&format!(
            "evaluate ({}): part {}/{} ({name})",
            gripper.name(),
            i + 1,
            parts.len()
        ));
        let scene = Scene::with_density(mesh, evaluation.density_kg_m3)?;
        let options = RenderOptions {
            threads: config.threads,
            gripper: evaluation.gripper,
            check: config.check,
            added_views: config.added_views,
            ..RenderOptions::default()
        };
        let crate::offline::PartCandidates {
            views,
            coverage: part_coverage,
            candidates,
        } = part_candidates(
            &scene,
            mesh,
            teaching.clone(),
            model,
            gripper,
            &options,
            false,
        )?;
        let Some(part) = evaluate_part(mesh, &views, &candidates, evaluation) else {
            crate::progress::note(&format!(
                "evaluate: {name}: no candidates or no visible surface; skipped"
            ));
            continue;
        };
        let outcomes = &part.outcomes;
        if let (Some(dir), Some(first)) = (&config.figures, outcomes.first()) {
            std::fs::create_dir_all(dir)?;
            let stem = figure_stem(name);
            let panel = guess_panel(
                &scene,
                &views,
                &candidates,
                model,
                first,
                evaluation.epsilon_m,
            )?;
            write_png(&dir.join(format!("{stem}{suffix}_view.png")), &panel)?;
            write_png(
                &dir.join(format!("{stem}{suffix}_boxes.png")),
                &outcome_boxes(outcomes, evaluation.epsilon_m),
            )?;
        }
        rows.push((name.clone(), summarise(&part.outcomes), part.reach));
        coverage.push(part_coverage);
        pooled.extend(part.outcomes);
    }
    if rows.is_empty() {
        anyhow::bail!(
            "evaluate ({}): none of the {} parts could be evaluated (each had no candidates or no visible surface; see above)",
            gripper.name(),
            parts.len()
        );
    }
    crate::progress::done(&format!(
        "evaluate ({}): {} parts in {:.1} s",
        gripper.name(),
        rows.len(),
        start.elapsed().as_secs_f64()
    ));
    let overall = summarise(&pooled);
    if let Some(dir) = &config.figures {
        write_png(
            &dir.join(format!("overall{suffix}_boxes.png")),
            &outcome_boxes(&pooled, evaluation.epsilon_m),
        )?;
        write_png(
            &dir.join(format!("overall{suffix}_reliability.png")),
            &grasp::reliability_figure(&overall),
        )?;
    }
    let overall_reach = rows
        .iter()
        .fold(Reach::default(), |sum, (_, _, reach)| Reach {
            reachable: sum.reachable + reach.reachable,
            candidates: sum.candidates + reach.candidates,
        });
    Ok(Experiment {
        gripper,
        rows,
        coverage,
        overall,
        overall_reach,
    })
}

/// The experiments `grippers` asks for, one per gripper, with the figure-name suffixes
/// EVALUATION.md uses.
pub(crate) fn run_experiments(
    parts: &[(String, Mesh)],
    grippers: Grippers,
    model: Option<&Gqcnn>,
    config: &ExperimentConfig,
) -> Result<Vec<Experiment>> {
    let runs: &[(Grippers, &str)] = match grippers {
        Grippers::Both => &[
            (Grippers::Suction, "_suction"),
            (Grippers::ParallelJaw, "_parallel_jaw"),
        ],
        Grippers::ParallelJaw => &[(Grippers::ParallelJaw, "_parallel_jaw")],
        Grippers::Suction => &[(Grippers::Suction, "")],
    };
    runs.iter()
        .map(|&(gripper, suffix)| run_experiment(parts, gripper, model, config, suffix))
        .collect()
}

fn pair(values: &[(f64, f64); 2]) -> Value {
    json!({"raw": {"mean": values[0].0, "sd": values[0].1}, "ugm": {"mean": values[1].0, "sd": values[1].1}})
}

fn summary_json(s: &Summary, reach: &Reach) -> Value {
    let test = |t: &Option<grasp::MannWhitney>| t.map(|t| json!({"u": t.u, "p_value": t.p_value}));
    json!({
        "guesses": s.guesses,
        "ugm_found": s.ugm_found,
        "ugm": pair(&s.ugm),
        "distance_m": pair(&s.distance_m),
        "quality": pair(&s.quality),
        "success": pair(&s.success),
        "mann_whitney": {"ugm": test(&s.tests[0]), "distance": test(&s.tests[1]), "success": test(&s.tests[2])},
        "calibration_gap": {"raw": s.calibration_gap()[0], "ugm": s.calibration_gap()[1]},
        "expected_calibration_error": {"raw": s.expected_calibration_error()[0], "ugm": s.expected_calibration_error()[1]},
        "reliability": {"raw": reliability_json(&s.reliability[0]), "ugm": reliability_json(&s.reliability[1])},
        "failures": {"raw": failures_json(&s.failures[0]), "ugm": failures_json(&s.failures[1])},
        "blocked": {"raw": s.blocked[0], "ugm": s.blocked[1]},
        "candidates": reach.candidates,
        "reachable_candidates": reach.reachable,
    })
}

/// Why the failing choices fail, as JSON rows `{"why", "count"}`, most first.
fn failures_json(counts: &[(&str, usize)]) -> Value {
    counts
        .iter()
        .map(|(why, count)| json!({"why": why, "count": count}))
        .collect()
}

/// Why the failing choices fail, as one table cell: `seal: gap 12, weight: peel 3`; `-`
/// when none fails.
fn failures_cell(counts: &[(&str, usize)]) -> String {
    if counts.is_empty() {
        return "-".to_string();
    }
    counts
        .iter()
        .map(|(why, count)| format!("{why} {count}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A reliability table as JSON rows; an empty bin's means are null.
fn reliability_json(table: &[grasp::ReliabilityBin]) -> Value {
    let finite = |x: f64| x.is_finite().then_some(x);
    table
        .iter()
        .map(|b| json!({"q_from": b.q_from, "q_to": b.q_to, "count": b.count, "mean_quality": finite(b.mean_quality), "mean_success": finite(b.mean_success)}))
        .collect()
}

/// One experiment as the JSON object `pinpoint evaluate --json` prints.
pub(crate) fn experiment_json(e: &Experiment, config: &ExperimentConfig) -> Value {
    let coverage_json = |c: &Option<crate::offline::ViewCoverage>| {
        c.map(|c| json!({"before": c.before, "after": c.after, "added_views": c.added}))
    };
    let parts: Vec<Value> = e
        .rows
        .iter()
        .zip(&e.coverage)
        .map(|((name, s, reach), c)| json!({"part": name, "summary": summary_json(s, reach), "seal_coverage": coverage_json(c)}))
        .collect();
    let evaluation = &config.evaluation;
    json!({"model": config.model_name, "gripper": e.gripper.name(), "epsilon_m": evaluation.epsilon_m, "guesses_per_part": evaluation.guesses, "seed": evaluation.seed, "density_kg_m3": evaluation.density_kg_m3, "tool_check": evaluation.tool_check, "check_samples": config.check.samples, "parts": parts, "overall": summary_json(&e.overall, &e.overall_reach)})
}

/// The experiment's rows, then the pooled one named `overall`.
fn rows_and_overall(e: &Experiment) -> impl Iterator<Item = (&str, &Summary, &Reach)> {
    e.rows
        .iter()
        .map(|(name, s, reach)| (name.as_str(), s, reach))
        .chain(std::iter::once(("overall", &e.overall, &e.overall_reach)))
}

/// The experiment's four Markdown tables (UGM, distance and success with their tests;
/// mean Q against mean success; the reliability of Q; why the choices below
/// `grasp::FAILURE_THRESHOLD` fail, and how many the tool cannot reach), as EVALUATION.md
/// shows them.
pub(crate) fn markdown_tables(e: &Experiment) -> String {
    let mut out = String::new();
    let g = e.gripper.name();
    let p = |t: &Option<grasp::MannWhitney>| {
        t.map_or("-".to_string(), |t| format!("{:.2e}", t.p_value))
    };
    // Writing into a String cannot fail.
    let _ = writeln!(out, "| part ({g}) | UGM raw | UGM ours | p | distance raw (mm) | distance ours (mm) | p | success raw | success ours | p |");
    let _ = writeln!(
        out,
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for (name, s, _) in rows_and_overall(e) {
        let _ = writeln!(
            out,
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
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "| part ({g}) | mean Q raw | mean success raw | mean Q ours | mean success ours |"
    );
    let _ = writeln!(out, "| --- | --- | --- | --- | --- |");
    for (name, s, _) in rows_and_overall(e) {
        let _ = writeln!(
            out,
            "| {name} | {:.3} | {:.3} | {:.3} | {:.3} |",
            s.quality[0].0, s.success[0].0, s.quality[1].0, s.success[1].0
        );
    }
    let _ = writeln!(out);
    let _ = writeln!(out, "| Q (overall, {g}) | raw: choices | mean Q | mean success | ours: choices | mean Q | mean success |");
    let _ = writeln!(out, "| --- | --- | --- | --- | --- | --- | --- |");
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
        let _ = writeln!(
            out,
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
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "| part ({g}) | raw: failing | why | ours: failing | why | raw: tool blocked | ours: tool blocked | candidates the tool reaches |"
    );
    let _ = writeln!(out, "| --- | --- | --- | --- | --- | --- | --- | --- |");
    for (name, s, reach) in rows_and_overall(e) {
        let failing = |k: usize| s.failures[k].iter().map(|(_, n)| n).sum::<usize>();
        let _ = writeln!(
            out,
            "| {name} | {} of {} | {} | {} of {} | {} | {} | {} | {} of {} |",
            failing(0),
            s.guesses,
            failures_cell(&s.failures[0]),
            failing(1),
            s.ugm_found,
            failures_cell(&s.failures[1]),
            s.blocked[0],
            s.blocked[1],
            reach.reachable,
            reach.candidates,
        );
    }
    out
}
