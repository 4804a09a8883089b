//! `pinpoint precompute`: mesh → virtual views → candidates → `.ppc`.
//!
//! The quality of each candidate comes from the analytic score on the mesh (`--model
//! analytic`, the default: suction seal, antipodal parallel jaw), or from an FC-GQ-CNN run
//! by tract on each rendered view: the project's own suction model (`--model shipped`) or
//! any `FILE.onnx` with the contract in its metadata, suction or parallel jaw. A gripper
//! that `--gripper` asks for and the model does not rate gets the analytic score.

use crate::atomic_file::write_atomically;
use crate::offline::{
    export_view, load_and_check, part_candidates, quality_name, split, store_of, view_sphere,
    QualityModel, RenderOptions,
};
use crate::output_paths::{self, if_file, PathArg};
use anyhow::{bail, Result};
use grasp::{render, CandidateConfig, Candidates, GripperModel, Perturbation, Scene, Shortfall};
use shm_types::{Gripper, Grippers};
use std::path::PathBuf;

/// Q below which no candidate of a gripper is worth teaching: precompute warns when a
/// gripper's best candidate is rated under it.
const WORTH_TEACHING_Q: f32 = 0.5;

/// Arguments of `pinpoint precompute`.
#[derive(Debug, clap::Args)]
pub struct PrecomputeArgs {
    /// The part's mesh: OBJ, STL (ASCII or binary) or PLY, in metres unless --scale.
    #[arg(long, value_parser = crate::options::existing_file)]
    pub mesh: PathBuf,
    /// Factor applied to the mesh coordinates (0.001 for millimetre files).
    #[arg(long, default_value_t = 1.0, value_parser = crate::options::positive(1000.0))]
    pub scale: f64,
    /// Density of the part (kg/m³), for the weight a grasp must hold: aluminium 2700,
    /// steel 7850, ABS 1050.
    #[arg(long, default_value_t = grasp::DEFAULT_DENSITY_KG_M3, value_parser = crate::options::density)]
    pub density: f64,
    /// Output candidate store.
    #[arg(long)]
    pub out: PathBuf,
    /// Part identifier written into the store (the cell must name the same).
    #[arg(long, default_value_t = 1)]
    pub object_id: u32,
    /// Number of views: three rings (0.55, 0.65, 0.75 m; 5°, 10°, 15° tilt) of N/3 azimuths.
    #[arg(long, default_value_t = 36, value_parser = crate::options::size(3, 360))]
    pub views: usize,
    /// Quality: `shipped` (the project's suction FC-GQ-CNN, models/), `analytic` (suction
    /// seal and antipodal parallel jaw on the mesh) or an FC-GQ-CNN ONNX model file.
    #[arg(long, default_value = "analytic")]
    pub model: String,
    /// Gripper: `suction`, `parallel-jaw` or `both`; a gripper the model does not rate gets
    /// the analytic score.
    #[arg(long, value_enum, default_value_t = Grippers::Suction)]
    pub gripper: Grippers,
    #[command(flatten)]
    pub check: crate::options::CheckArgs,
    /// Gripper depths per view at which a parallel-jaw network is run (gqcnn samples 16).
    #[arg(long, default_value_t = 16, value_parser = crate::options::size(1, 64))]
    pub depth_bins: usize,
    /// Standard deviation of Gaussian depth noise in rendered views (m).
    #[arg(long, default_value_t = 0.0, value_parser = crate::options::between(0.0, 0.01))]
    pub depth_noise: f64,
    /// Write each view's depth as 16-bit PNG (0.1 mm per count) and `.npy` into this folder.
    #[arg(long)]
    pub export_views: Option<PathBuf>,
    /// Write the candidates as NumPy arrays (`position.npy`, `approach.npy`, `axis.npy`,
    /// `quality.npy`, `width.npy`, `gripper.npy`, `view.npy`, `pixel.npy`) into this folder.
    #[arg(long)]
    pub npy: Option<PathBuf>,
    /// Worker threads.
    #[arg(long, default_value_t = 2, value_parser = crate::options::size(1, 64))]
    pub threads: usize,
    /// Gripper file (TOML; README, "Gripper file"): the suction cup and the parallel jaw.
    /// Default: the built-in gripper (10 mm cup, 50 mm jaw).
    #[arg(long, value_parser = crate::options::existing_file)]
    pub gripper_config: Option<PathBuf>,
    /// The part's symmetries, stored for the symmetric copies of taught grasps: `auto`
    /// (test the mesh against its rotations about its principal axes and its reflections,
    /// and report what holds), `none`, or a list of `x:N`, `y:N`, `z:N` (rotations by
    /// 360°/N about that object axis through the part's centroid) and `mirror-x`,
    /// `mirror-y`, `mirror-z`, each checked against the mesh.
    #[arg(long, default_value = "auto", value_parser = grasp::SymmetrySpec::parse)]
    pub symmetry: grasp::SymmetrySpec,
}

/// The part's symmetries as `spec` asks, reported on stderr.
fn symmetries(mesh: &grasp::Mesh, spec: &grasp::SymmetrySpec) -> Result<Vec<grasp::Symmetry>> {
    let group = match spec {
        grasp::SymmetrySpec::None => return Ok(Vec::new()),
        grasp::SymmetrySpec::Auto => {
            grasp::detect_symmetry(mesh).unwrap_or_else(grasp::SymmetryGroup::none)
        }
        grasp::SymmetrySpec::Given(given) => {
            grasp::given_symmetry(mesh, given).map_err(|e| anyhow::anyhow!("--symmetry: {e}"))?
        }
    };
    if group.elements.is_empty() {
        eprintln!("precompute: symmetry: none found");
    }
    for line in group.describe() {
        eprintln!("precompute: symmetry: {line}");
    }
    Ok(group.symmetries)
}

fn render_options(args: &PrecomputeArgs) -> Result<RenderOptions> {
    Ok(RenderOptions {
        threads: args.threads,
        depth_noise_m: args.depth_noise,
        export_views: args.export_views.clone(),
        depth_bins: args.depth_bins,
        gripper: crate::options::gripper_model(args.gripper_config.as_deref())?,
        check: args.check.analytic_check(),
        added_views: args.check.added_views,
        sealing_points: Vec::new(),
    })
}

/// Why a gripper's candidates fail the analytic success check ([`analytic_shortfalls`]).
#[derive(Debug, Clone, PartialEq)]
struct Reasons {
    /// Each reason's count ([`grasp::Shortfall::name`]), most first.
    counts: Vec<(&'static str, usize)>,
    /// Candidates that pass.
    holding: usize,
    /// Whether the most common reason is the part's weight.
    weight_leads: bool,
}

/// Why the candidates of `gripper` fail the analytic success check on `scene` with
/// `model`'s gripper (`grasp::judge_candidate`, under the analytic quality's pose error).
fn analytic_shortfalls(
    scene: &Scene,
    candidates: &Candidates,
    gripper: Gripper,
    model: &GripperModel,
) -> Reasons {
    let config = CandidateConfig::for_gripper(model);
    let perturbation = Perturbation::new(config.seal_perturbation, config.seal_samples, 0);
    let mut holding = 0;
    let shortfalls: Vec<Shortfall> = (0..candidates.len())
        .filter(|i| candidates.gripper[*i] == gripper)
        .filter_map(|i| {
            let why = grasp::judge_candidate(scene, candidates, i, model, &perturbation).1;
            holding += usize::from(why.is_none());
            why
        })
        .collect();
    let counts = grasp::shortfall_counts(shortfalls.iter().copied());
    let leading = counts.first().map(|(name, _)| *name);
    let weight_leads = shortfalls
        .iter()
        .find(|why| Some(why.name()) == leading)
        .is_some_and(Shortfall::is_weight);
    Reasons {
        counts,
        holding,
        weight_leads,
    }
}

/// Reasons shown in a warning.
const REASONS_SHOWN: usize = 3;

/// A warning for each gripper with candidates of which none is rated [`WORTH_TEACHING_Q`]
/// or more: the gripper of `model` holds almost nowhere on the part, and the user should
/// know before teaching, not after the robot drops it. `shortfalls(gripper)` says why the
/// analytic check fails the gripper's candidates ([`analytic_shortfalls`]); the advice
/// follows its most common reason: the weight asks for a stronger hold, anything else for
/// another shape.
fn weak_grippers(
    candidates: &Candidates,
    model: &GripperModel,
    shortfalls: &dyn Fn(Gripper) -> Reasons,
) -> Vec<String> {
    Gripper::ALL
        .into_iter()
        .filter_map(|gripper| {
            let (count, best) = candidates.best_quality(gripper);
            let best = best.filter(|q| *q < WORTH_TEACHING_Q)?;
            let Reasons {
                counts: reasons,
                holding,
                weight_leads,
            } = shortfalls(gripper);
            let advice = match (gripper, weight_leads) {
                (Gripper::Suction, false) => format!(
                    "the {:.1} mm cup seals or holds almost nowhere on this part; a smaller cup (--gripper-config) or --gripper parallel-jaw may",
                    model.cup.radius_m * 1e3
                ),
                (Gripper::Suction, true) => format!(
                    "the {:.1} mm cup seals but cannot hold this part's weight; a larger cup or more vacuum (--gripper-config), a lighter --density or --gripper parallel-jaw may",
                    model.cup.radius_m * 1e3
                ),
                (Gripper::ParallelJaw, false) => format!(
                    "the jaw ({:.0} mm opening) holds almost nowhere on this part; other jaws (--gripper-config) or --gripper suction may",
                    model.jaw.max_width_m * 1e3
                ),
                (Gripper::ParallelJaw, true) => format!(
                    "the jaw ({:.0} mm opening) closes but cannot hold this part's weight; more grip force (--gripper-config) or --gripper suction may",
                    model.jaw.max_width_m * 1e3
                ),
            };
            let shown: Vec<String> = reasons
                .iter()
                .take(REASONS_SHOWN)
                .map(|(why, n)| format!("{why} {n}"))
                .collect();
            Some(format!(
                "no {} candidate is rated {WORTH_TEACHING_Q} or more (best Q {best:.3} of {count}; the analytic check: {}{}, {holding} hold): {advice}",
                gripper.option_name(),
                shown.join(", "),
                if reasons.len() > REASONS_SHOWN { ", …" } else { "" },
            ))
        })
        .collect()
}

/// Runs the subcommand.
pub(crate) fn run(args: PrecomputeArgs) -> Result<()> {
    let mut inputs = vec![PathArg::new("--mesh", &args.mesh)];
    inputs.extend(if_file(&args.model).map(|p| PathArg::new("--model", p)));
    inputs.extend(
        args.gripper_config
            .as_deref()
            .map(|p| PathArg::new("--gripper-config", p)),
    );
    let options = render_options(&args)?;
    let folders: Vec<PathArg> = [("--export-views", &args.export_views), ("--npy", &args.npy)]
        .into_iter()
        .filter_map(|(option, p)| Some(PathArg::new(option, p.as_deref()?)))
        .collect();
    output_paths::check(&inputs, &[PathArg::new("--out", &args.out)], &folders)?;
    let mesh = load_and_check(&args.mesh, args.scale)?;
    let part_symmetries = symmetries(&mesh, &args.symmetry)?;
    let views = view_sphere(args.views)?;
    let start = std::time::Instant::now();
    let scene = Scene::with_density(&mesh, args.density)?;
    let grippers = args.gripper;
    let QualityModel {
        model,
        hash: model_hash,
        name: model_name,
    } = QualityModel::load(&args.model, &views[0].intrinsics)?;
    if let Some(m) = &model {
        let (analytic, uses_model) = split(Some(m), grippers);
        if !uses_model {
            let rated = m.contract().gripper.option_name();
            anyhow::bail!(
                "--model {}: a {rated} model; --gripper {} does not use it (give --gripper {rated} or both)",
                args.model,
                grippers.name(),
            );
        }
        if let Some(a) = analytic {
            eprintln!(
                "precompute: {} candidates get the analytic score (the model does not rate them)",
                a.name()
            );
        }
    }
    let uses_model = model.is_some();
    if args.export_views.is_some() && !uses_model {
        for (i, view) in views.iter().enumerate() {
            export_view(
                args.export_views.as_deref(),
                i,
                &render(&scene, view, args.depth_noise, i as u64),
            )?;
        }
    }
    let found = part_candidates(
        &scene,
        &mesh,
        views,
        model.as_ref(),
        grippers,
        &options,
        true,
    )?;
    let name = quality_name(
        model.as_ref().map(|m| (m, model_name.as_str())),
        grippers,
        &options.check,
    );
    let mut store = store_of(
        &mesh,
        args.object_id,
        &found.views,
        found.candidates,
        model_hash,
        &name,
        args.density,
        &options.gripper,
    );
    store.meta.symmetries = part_symmetries;
    if store.candidates.is_empty() {
        bail!(
            "{}: no view found a candidate for --gripper {}; nothing was written to {}",
            args.mesh.display(),
            args.gripper.name(),
            args.out.display()
        );
    }
    if let Some(dir) = &args.npy {
        crate::offline::write_candidates_npy(dir, &store.candidates)?;
    }
    write_atomically(&args.out, &store.to_bytes())?;
    let shortfalls =
        |gripper| analytic_shortfalls(&scene, &store.candidates, gripper, &options.gripper);
    for warning in weak_grippers(&store.candidates, &options.gripper, &shortfalls) {
        eprintln!("precompute: warning: {warning}");
    }
    eprintln!(
        "wrote {}: {} candidates from {} views in {:.2} s (part {:.3} kg at {} kg/m³)",
        args.out.display(),
        store.candidates.len(),
        store.meta.object_from_view.len(),
        start.elapsed().as_secs_f64(),
        scene.mass_kg(),
        args.density
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use grasp::Candidate;

    fn candidate(gripper: Gripper, quality: f32) -> Candidate {
        Candidate::straight_down(gripper, [0.0; 3], quality)
    }

    #[test]
    fn warns_for_each_gripper_whose_best_candidate_is_weak() {
        let mut candidates = Candidates::default();
        candidates.push(&candidate(Gripper::Suction, 0.9));
        candidates.push(&candidate(Gripper::ParallelJaw, 0.2));
        candidates.push(&candidate(Gripper::ParallelJaw, 0.45));
        let closing = |_| Reasons {
            counts: vec![("closing: palm", 1), ("friction cone", 1)],
            holding: 0,
            weight_leads: false,
        };
        let warnings = weak_grippers(&candidates, &GripperModel::default(), &closing);
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert_eq!(
            warnings[0],
            "no parallel-jaw candidate is rated 0.5 or more (best Q 0.450 of 2; the analytic check: closing: palm 1, friction cone 1, 0 hold): the jaw (50 mm opening) holds almost nowhere on this part; other jaws (--gripper-config) or --gripper suction may"
        );
        // When the weight is what fails most, the advice is a stronger hold; past three
        // reasons the rest are elided.
        let weight = |_| Reasons {
            counts: vec![("weight", 2), ("a", 1), ("b", 1), ("c", 1)],
            holding: 1,
            weight_leads: true,
        };
        let warnings = weak_grippers(&candidates, &GripperModel::default(), &weight);
        assert!(
            warnings[0].contains("the analytic check: weight 2, a 1, b 1, …, 1 hold): the jaw (50 mm opening) closes but cannot hold this part's weight; more grip force"),
            "{}",
            warnings[0]
        );
        // A gripper with no candidates at all is not warned about; a strong one neither.
        candidates.quality[1] = 0.5;
        assert!(weak_grippers(&candidates, &GripperModel::default(), &closing).is_empty());
    }
}
