//! The offline pipeline: a mesh checked and loaded, the virtual views, the candidates of
//! every view rated by the chosen quality source (analytic, the shipped FC-GQ-CNN or an
//! ONNX file, run by tract) and the candidate store built from them. `precompute`, `demo`,
//! `soak` and `evaluate` call it; none of them holds this logic.

use crate::atomic_file::write_atomically;
use anyhow::{bail, Context, Result};
use base::hash::fnv1a;
use grasp::Gqcnn;
use grasp::Mesh;
use grasp::{gripper_depths, jaw_candidates, render, robust_suction_map, suction_candidates};
use grasp::{AnalyticCheck, Candidate, CandidateConfig, CheckCounts, GripperModel, Scene};
use grasp::{CandidateStore, Candidates, StoreMeta};
use grasp::{CellSpan, QualityMap, RenderedView, Window};
use grasp::{View, ViewSphere};
use shm_types::{Gripper, Grippers};
use std::path::{Path, PathBuf};

/// The `count` views of the teaching view sphere (`ViewSphere::teaching_default`: three
/// rings from 5° to 75° off vertical; `count` a multiple of 3, at least 3).
pub fn view_sphere(count: usize) -> Result<Vec<View>> {
    if count < 3 || !count.is_multiple_of(3) {
        anyhow::bail!("--views {count}: give a multiple of 3 (three rings), at least 3");
    }
    Ok(ViewSphere {
        azimuths: count / 3,
        ..ViewSphere::teaching_default()
    }
    .views())
}

/// How the views of a part reach its sealing surface ([`part_candidates`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewCoverage {
    /// The share of the sealing surface the base views reach (0..1; `None`: nothing seals).
    pub before: Option<f64>,
    /// The share the views reach with the added ones.
    pub after: Option<f64>,
    /// Views added.
    pub added: usize,
    /// The share of the visible surface where the cup seals (0..1; `None`: nothing seen).
    pub sealing_share: Option<f64>,
}

/// The views of a part, how they reach its sealing surface and its candidates
/// ([`part_candidates`]).
#[derive(Debug, Clone)]
pub struct PartCandidates {
    /// The views: the base views, then any added.
    pub views: Vec<View>,
    /// How they reach the sealing surface (measured for a suction network only).
    pub coverage: Option<ViewCoverage>,
    /// The candidates of every view.
    pub candidates: Candidates,
}

/// The candidates of `mesh`'s part (`scene`) for `grippers`, rated by `model` or the
/// analytic score ([`candidates`]), on `base` and, when a suction network rates them, up
/// to `options.added_views` views that reach the sealing faces no view of `base` reaches
/// (`grasp::views_for_uncovered_seals`). The sampled sealing points also go to the
/// network's check (`RenderOptions::sealing_points`). With `progress`, how the views reach
/// the sealing surface and each view's progress go to stderr.
pub fn part_candidates(
    scene: &Scene,
    mesh: &Mesh,
    base: Vec<View>,
    model: Option<&Gqcnn>,
    grippers: Grippers,
    options: &RenderOptions,
    progress: bool,
) -> Result<PartCandidates> {
    let network_suction =
        grippers.suction() && model.is_some_and(|m| m.contract().gripper == Gripper::Suction);
    if !network_suction {
        let candidates = candidates(scene, &base, model, grippers, options, progress)?;
        return Ok(PartCandidates {
            views: base,
            coverage: None,
            candidates,
        });
    }
    let config = CandidateConfig::for_gripper(&options.gripper);
    let coverage_config = grasp::CoverageConfig {
        max_added_views: options.added_views,
        ..grasp::CoverageConfig::default()
    };
    let mut coverage = grasp::seal_coverage(scene, mesh, &base, &config, &coverage_config);
    let before = coverage.fraction();
    let added = grasp::views_for_uncovered_seals(scene, &base, &mut coverage, &coverage_config);
    let summary = ViewCoverage {
        before,
        after: coverage.fraction(),
        added: added.len(),
        sealing_share: coverage.sealing_share(),
    };
    if progress {
        crate::progress::note(&describe_coverage(&summary, base.len()));
    }
    let mut views = base;
    views.extend(added);
    let options = RenderOptions {
        sealing_points: coverage.sealing.iter().map(|s| s.point).collect(),
        ..options.clone()
    };
    let candidates = candidates(scene, &views, model, grippers, &options, progress)?;
    Ok(PartCandidates {
        views,
        coverage: Some(summary),
        candidates,
    })
}

/// One line on how the views reach the sealing surface.
fn describe_coverage(c: &ViewCoverage, base: usize) -> String {
    let percent = |f: Option<f64>| f.map_or("-".to_string(), |f| format!("{:.0} %", 100.0 * f));
    match c.before {
        None => "precompute: the cup seals nowhere the views see (at the sampled points)".into(),
        Some(_) if c.added == 0 => format!(
            "precompute: the cup seals on {} of the surface the views see; the {base} views reach {} of that with network candidates",
            percent(c.sealing_share),
            percent(c.before)
        ),
        Some(_) => format!(
            "precompute: the cup seals on {} of the surface the views see; the {base} views reach {} of that with network candidates; {} views added, facing the rest: {}",
            percent(c.sealing_share),
            percent(c.before),
            c.added,
            percent(c.after)
        ),
    }
}

fn show(done: usize, total: usize) {
    crate::progress::line(&format!("precompute: view {done}/{total}"));
}

/// Computes the suction candidate store of a mesh on the default 36 views, rated by the
/// `model` [`QualityModel::load`] names (`analytic`, `shipped` — what `pinpoint demo`
/// uses — or a file); prints progress to stderr when `progress` is set.
pub fn compute_store(
    mesh: &Mesh,
    object_id: u32,
    model: &str,
    threads: usize,
    progress: bool,
) -> Result<CandidateStore> {
    let base = view_sphere(36)?;
    let scene = Scene::new(mesh)?;
    let quality = QualityModel::load(model, &base[0].intrinsics)?;
    let network = quality.model.as_ref();
    let options = RenderOptions {
        threads,
        ..RenderOptions::default()
    };
    let found = part_candidates(
        &scene,
        mesh,
        base,
        network,
        Grippers::Suction,
        &options,
        progress,
    )?;
    let name = quality_name(
        network.map(|m| (m, quality.name.as_str())),
        Grippers::Suction,
        &options.check,
    );
    Ok(store_of(
        mesh,
        object_id,
        &found.views,
        found.candidates,
        quality.hash,
        &name,
        scene.density_kg_m3(),
        &options.gripper,
    ))
}

/// Which source rates which gripper.
pub fn split(model: Option<&Gqcnn>, grippers: Grippers) -> (Option<Grippers>, bool) {
    let rated = model.map(|m| m.contract().gripper);
    let by_model_suction = grippers.suction() && rated == Some(Gripper::Suction);
    let by_model_jaw = grippers.parallel_jaw() && rated == Some(Gripper::ParallelJaw);
    let analytic = match (
        grippers.suction() && !by_model_suction,
        grippers.parallel_jaw() && !by_model_jaw,
    ) {
        (true, true) => Some(Grippers::Both),
        (true, false) => Some(Grippers::Suction),
        (false, true) => Some(Grippers::ParallelJaw),
        (false, false) => None,
    };
    (analytic, by_model_suction || by_model_jaw)
}

/// The name written into the store for the quality sources of `grippers`; a suction
/// network's name ends in `+check` when the mesh checked its candidates (`check`).
pub fn quality_name(
    model: Option<(&Gqcnn, &str)>,
    grippers: Grippers,
    check: &AnalyticCheck,
) -> String {
    let (analytic, uses_model) = split(model.map(|(m, _)| m), grippers);
    let checked = check.is_on()
        && model.is_some_and(|(m, _)| m.contract().gripper == Gripper::Suction)
        && uses_model;
    let model = model.map(|(m, name)| {
        if checked {
            (m, shortened(name, "+check"))
        } else {
            (m, name.to_string())
        }
    });
    let analytic_name = analytic.map(|g| match g {
        Grippers::Suction => "analytic-suction-seal",
        Grippers::ParallelJaw => "analytic-antipodal-jaw",
        Grippers::Both => "analytic-seal+antipodal",
    });
    match (model.filter(|_| uses_model), analytic_name) {
        (Some((_, name)), None) => name,
        (Some((_, name)), Some(_)) => shortened(&name, "+analytic"),
        (None, Some(a)) => a.to_string(),
        (None, None) => String::new(),
    }
}

/// `name` with `suffix`, the name shortened so that both fit the store's 32 characters.
fn shortened(name: &str, suffix: &str) -> String {
    let stem: String = name
        .chars()
        .take(32usize.saturating_sub(suffix.chars().count()))
        .collect();
    format!("{stem}{suffix}")
}

/// The candidates of every view for `grippers`: from the network on each rendered view
/// (see [`model_candidates`]) for the gripper `model` rates, from the analytic score on the
/// mesh for the others.
pub fn candidates(
    scene: &Scene,
    views: &[View],
    model: Option<&Gqcnn>,
    grippers: Grippers,
    options: &RenderOptions,
    progress: bool,
) -> Result<Candidates> {
    let (analytic, uses_model) = split(model, grippers);
    let mut list = Vec::new();
    if let Some(model) = model.filter(|_| uses_model) {
        list.extend(model_candidates(scene, views, model, options, progress)?);
    }
    if let Some(analytic) = analytic {
        let report = |d: usize, t: usize| {
            if progress {
                show(d, t)
            }
        };
        let config = CandidateConfig {
            grippers: analytic,
            ..CandidateConfig::for_gripper(&options.gripper)
        };
        list.extend(scene.all_candidates(views, &config, options.threads, &report));
        if progress {
            crate::progress::clear();
        }
    }
    let mut candidates = Candidates::default();
    for c in &list {
        candidates.push(c);
    }
    Ok(candidates)
}

/// The store of `mesh`'s part `object_id` from the `candidates` found on `views` for
/// `gripper`, with the model's hash and name and the part's density (kg/m³).
#[allow(clippy::too_many_arguments)]
pub fn store_of(
    mesh: &Mesh,
    object_id: u32,
    views: &[View],
    candidates: Candidates,
    model_hash: u64,
    model_name: &str,
    density_kg_m3: f64,
    gripper: &GripperModel,
) -> CandidateStore {
    let meta = StoreMeta {
        object_id,
        mesh_hash: mesh.content_hash(),
        model_hash,
        model_name: model_name.chars().take(32).collect(),
        density_kg_m3: density_kg_m3 as f32,
        intrinsics: views
            .first()
            .map(|v| v.intrinsics)
            .unwrap_or(grasp::Intrinsics::PHOXI),
        object_from_view: views.iter().map(|v| v.object_from_view).collect(),
        gripper: *gripper,
        symmetries: Vec::new(),
    };
    CandidateStore { meta, candidates }
}

fn file_hash(path: &Path) -> Result<u64> {
    let bytes = files::read_bounded(path, files::DATA_LIMIT)
        .with_context(|| format!("cannot read {}", path.display()))?;
    Ok(fnv1a(&bytes))
}

/// How views are rendered and where they are exported.
#[derive(Debug, Clone)]
pub struct RenderOptions {
    /// Render threads.
    pub threads: usize,
    /// Standard deviation of Gaussian depth noise (m).
    pub depth_noise_m: f64,
    /// Folder for each view's depth PNG and `.npy`, if any.
    pub export_views: Option<PathBuf>,
    /// Gripper depths per view for a parallel-jaw network (0: 16, as gqcnn).
    pub depth_bins: usize,
    /// The gripper the candidates are rated for (its cup's resistance to the part's
    /// weight; the whole analytic score).
    pub gripper: GripperModel,
    /// Which of a suction network's candidates the mesh checks (`grasp::AnalyticCheck`).
    pub check: AnalyticCheck,
    /// Most views added where a suction network's candidates reach no sealing face
    /// ([`part_candidates`]).
    pub added_views: usize,
    /// Points where the cup is known to seal (m, object frame; [`part_candidates`] samples
    /// them): the check looks at the candidates near them whatever the network rates them.
    pub sealing_points: Vec<nalgebra::Point3<f64>>,
}

impl Default for RenderOptions {
    /// No threads given (one is used), no noise, no export, 16 gripper depths, the
    /// built-in gripper, the default check and added views.
    fn default() -> Self {
        Self {
            threads: 0,
            depth_noise_m: 0.0,
            export_views: None,
            depth_bins: 0,
            gripper: GripperModel::default(),
            check: AnalyticCheck::default(),
            added_views: grasp::CoverageConfig::default().max_added_views,
            sealing_points: Vec::new(),
        }
    }
}

/// The suction FC-GQ-CNN the project ships (`models/fcgqcnn_suction.onnx`, trained by
/// `tools/train_gqcnn.py` on `pinpoint dataset` output; see `models/MODEL_CARD.md`).
pub const SHIPPED_MODEL: &[u8] = include_bytes!("../../models/fcgqcnn_suction.onnx");

/// Name of the shipped model in candidate stores.
pub const SHIPPED_MODEL_NAME: &str = "pinpoint-fcgqcnn-suction";

/// The shipped model prepared for `width × height` views.
pub fn shipped_model(width: usize, height: usize) -> Result<Gqcnn> {
    Ok(Gqcnn::from_bytes(
        SHIPPED_MODEL,
        "models/fcgqcnn_suction.onnx",
        width,
        height,
    )?)
}

/// Candidates from an FC-GQ-CNN on every rendered view. All views are rendered first
/// (`options.threads` at a time, about 1 MB each at 516 × 386), then the network runs on
/// `options.threads` views at a time, only on the window that holds the part's cells and
/// their receptive field (one size for all views, so one plan; the whole view when that
/// window is not much smaller), which gives the part's cells of a whole-view run at a
/// fraction of the cost (BENCHMARKS.md, "Precompute"). A seal-only model's quality is
/// multiplied by the analytic resistance to the part's weight. A parallel-jaw network runs
/// once per gripper depth ([`gripper_depths`]).
pub fn model_candidates(
    scene: &Scene,
    views: &[View],
    model: &Gqcnn,
    options: &RenderOptions,
    progress: bool,
) -> Result<Vec<Candidate>> {
    let threads = options.threads.max(1);
    let config = CandidateConfig::for_gripper(&options.gripper);
    let rated_cup = model
        .contract()
        .cup_radius_m
        .map_or(options.gripper.cup == grasp::SuctionCup::default(), |r| {
            (r - options.gripper.cup.radius_m).abs() < 1e-6
        });
    if model.contract().gripper == Gripper::Suction && model.contract().seal_only && !rated_cup {
        crate::progress::note(
            "precompute: the seal network was trained for the built-in 10 mm cup; its seal ratings do not follow the gripper file's cup (the weight resistance does). Use --model analytic, or train a network on `pinpoint dataset --gripper-config` data (models/MODEL_CARD.md)",
        );
    }
    let mut rendered = Vec::with_capacity(views.len());
    for (chunk_index, chunk) in views.chunks(threads).enumerate() {
        let first = chunk_index * threads;
        let chunk_views: Vec<_> = std::thread::scope(|s| {
            let handles: Vec<_> = chunk
                .iter()
                .enumerate()
                .map(|(i, view)| {
                    s.spawn(move || render(scene, view, options.depth_noise_m, (first + i) as u64))
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join())
                .collect::<Result<Vec<_>, _>>()
        })
        .map_err(|_| anyhow::anyhow!("a render thread panicked"))?;
        for (i, r) in chunk_views.iter().enumerate() {
            export_view(options.export_views.as_deref(), first + i, r)?;
        }
        rendered.extend(chunk_views);
    }
    let windowed = PartWindows::plan(model, &rendered)?;
    let checked = std::sync::Mutex::new(CheckCounts::default());
    let view_candidates = |index: usize| -> Result<Vec<Candidate>> {
        let (view, r) = (&views[index], &rendered[index]);
        let run = |gripper_depth: f64| windowed.run(model, r, index, gripper_depth);
        Ok(if model.contract().gripper == Gripper::ParallelJaw {
            let bins = if options.depth_bins == 0 {
                16
            } else {
                options.depth_bins
            };
            let maps = gripper_depths(r, bins)
                .into_iter()
                .map(|depth| Ok((depth, run(depth)?)))
                .collect::<Result<Vec<_>>>()?;
            jaw_candidates(scene, view, index as u32, r, &maps, &config.jaw)
        } else {
            let map = robust_suction_map(r, &run(0.0)?);
            let mut candidates = suction_candidates(scene, view, index as u32, r, &map);
            if model.contract().seal_only {
                for c in &mut candidates {
                    let p = nalgebra::Point3::from(c.position.map(f64::from));
                    let outward = -nalgebra::Vector3::from(c.approach.map(f64::from));
                    c.quality *= scene.wrench_factor(&p, &outward, &config) as f32;
                }
            }
            let counts = scene.check_suction_candidates(
                &mut candidates,
                &options.check,
                &config,
                &options.sealing_points,
            );
            if let Ok(mut total) = checked.lock() {
                total.add(&counts);
            }
            candidates
        })
    };
    // One view per thread at a time (tract runs one plan from several threads; each run
    // has its own state), in view order.
    let mut all = Vec::new();
    let indices: Vec<usize> = (0..views.len()).collect();
    for chunk in indices.chunks(threads) {
        let results: Vec<Result<Vec<Candidate>>> = std::thread::scope(|s| {
            let handles: Vec<_> = chunk
                .iter()
                .map(|&index| s.spawn(move || view_candidates(index)))
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join()
                        .unwrap_or_else(|_| Err(anyhow::anyhow!("a network thread panicked")))
                })
                .collect()
        });
        for result in results {
            all.extend(result?);
        }
        if progress {
            show(chunk[chunk.len() - 1] + 1, views.len());
        }
    }
    if progress {
        crate::progress::clear();
        if let Ok(counts) = checked.lock() {
            report_check(&counts, &options.check, all.len());
        }
    }
    Ok(all)
}

/// Says on stderr how the mesh's `check` moved the network's Q.
fn report_check(counts: &CheckCounts, check: &AnalyticCheck, total: usize) {
    if counts.checked == 0 {
        return;
    }
    let n = counts.checked as f64;
    crate::progress::note(&format!(
        "precompute: the mesh checked {} of {total} network candidates (rated at least {:.2}, or near a sampled seal): mean Q {:.3} by the network, {:.3} by the mesh, {:.3} checked",
        counts.checked,
        check.min_quality,
        counts.network_quality_sum / n,
        counts.mesh_quality_sum / n,
        counts.checked_quality_sum / n,
    ));
}

/// A window smaller than this share of the view's pixels is worth a plan of its own.
const WINDOW_WORTH_SHARE: f64 = 0.8;

/// The network planned for the part's window of every view, with each view's window.
struct PartWindows {
    /// The plan for the windows, when they are worth one.
    plan: Option<Gqcnn>,
    /// Per view, its window (`None`: no part cell, nothing to run).
    windows: Vec<Option<Window>>,
    /// Output cells of the whole view.
    cells: (usize, usize),
}

impl PartWindows {
    /// One window size for all of `rendered` (the largest part span), and the plan for it.
    fn plan(model: &Gqcnn, rendered: &[RenderedView]) -> Result<Self> {
        let (width, height) = model.size();
        let spans: Vec<Option<CellSpan>> = rendered
            .iter()
            .map(|r| model.part_cells(&r.part_mask, r.depth.width, r.depth.height))
            .collect();
        let size = spans
            .iter()
            .flatten()
            .map(|span| model.window_size(span))
            .fold((0, 0), |a, b| (a.0.max(b.0), a.1.max(b.1)));
        let size = (size.0.min(width), size.1.min(height));
        let worth = ((size.0 * size.1) as f64) < WINDOW_WORTH_SHARE * (width * height) as f64;
        let plan = if worth && size.0 > 0 {
            Some(model.resized(size.0, size.1)?)
        } else {
            None
        };
        let windows = spans
            .iter()
            .map(|span| span.map(|span| model.window_for(&span, size, width, height)))
            .collect();
        Ok(Self {
            plan,
            windows,
            cells: model.output_cells()?,
        })
    }

    /// The quality map of view `index`: from its window, or the whole view.
    fn run(
        &self,
        model: &Gqcnn,
        rendered: &RenderedView,
        index: usize,
        gripper_depth: f64,
    ) -> Result<QualityMap> {
        let (rows, cols) = self.cells;
        Ok(match (&self.plan, self.windows[index]) {
            (Some(plan), Some(window)) => {
                plan.run_window(&rendered.depth, gripper_depth, window, rows, cols)?
            }
            (Some(_), None) => QualityMap::zeros(model.contract(), rows, cols),
            (None, _) => model.run(&rendered.depth, gripper_depth)?,
        })
    }
}

/// Loads a mesh and prints what its checks found.
pub fn load_and_check(path: &Path, scale: f64) -> Result<Mesh> {
    let mesh = Mesh::load(path, scale)?;
    let report = mesh.check();
    let [x, y, z] = report.extent_m.map(|v| v * 1000.0);
    eprintln!(
        "{}: {} triangles, {x:.1} × {y:.1} × {z:.1} mm, {}, {} degenerate triangles",
        path.display(),
        mesh.triangles.len(),
        if report.watertight {
            "watertight"
        } else {
            "NOT watertight"
        },
        report.degenerate_triangles
    );
    let longest_mm = x.max(y).max(z);
    if !(MIN_PART_MM..=MAX_PART_MM).contains(&longest_mm) {
        bail!(
            "{}: the part is {longest_mm:.3} mm long after --scale {scale}; a part a gripper can hold is {MIN_PART_MM}–{MAX_PART_MM} mm (is the unit right? --scale 0.001 reads millimetres)",
            path.display()
        );
    }
    if report.implausible_size {
        eprintln!("warning: {}: a part {x:.1} mm long is implausible; is the unit right (try --scale 0.001 for millimetres)?", path.display());
    }
    let (volume_m3, _) = mesh.mass_properties();
    if !report.watertight {
        eprintln!(
            "warning: {}: the mesh is open, so its volume ({:.1} cm³), and with it the part's mass and centre of mass that grasps must hold, are approximate",
            path.display(),
            volume_m3.abs() * 1e6
        );
    } else if volume_m3 < 0.0 {
        eprintln!(
            "warning: {}: the triangles face inward (volume {:.1} cm³); the part's mass uses its magnitude",
            path.display(),
            volume_m3 * 1e6
        );
    }
    Ok(mesh)
}

/// Shortest longest side of a part (mm): below it no cup or jaw fits, and a zero-size mesh
/// would give a store without candidates.
const MIN_PART_MM: f64 = 1.0;

/// Longest side of a part (mm) the views are placed for: 10 m.
const MAX_PART_MM: f64 = 10_000.0;

/// The quality model `--model` names: none for `analytic`, the shipped model, or a file.
pub struct QualityModel {
    /// The network, `None` for the analytic score.
    pub model: Option<Gqcnn>,
    /// Hash written into the store (0 for analytic).
    pub hash: u64,
    /// Name written into the store.
    pub name: String,
}

impl QualityModel {
    /// Loads `analytic`, `shipped` or an ONNX file, prepared for views of intrinsics `k`.
    pub fn load(spec: &str, k: &grasp::Intrinsics) -> Result<Self> {
        Ok(match spec {
            "analytic" => Self {
                model: None,
                hash: 0,
                name: String::new(),
            },
            "shipped" => Self {
                model: Some(shipped_model(k.width as usize, k.height as usize)?),
                hash: fnv1a(SHIPPED_MODEL),
                name: SHIPPED_MODEL_NAME.to_string(),
            },
            file => {
                let path = PathBuf::from(file);
                let model = Gqcnn::load(&path, k.width as usize, k.height as usize)
                    .with_context(|| format!("--model {file}"))?;
                let name = path
                    .file_stem()
                    .map_or("fc-gqcnn".to_string(), |s| s.to_string_lossy().into_owned());
                Self {
                    model: Some(model),
                    hash: file_hash(&path)?,
                    name,
                }
            }
        })
    }
}

/// Writes view `index`'s depth as 16-bit PNG and `.npy` into `dir` (when given).
pub fn export_view(dir: Option<&Path>, index: usize, r: &grasp::RenderedView) -> Result<()> {
    let Some(dir) = dir else {
        return Ok(());
    };
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let png = r.depth.to_png16().context("cannot encode PNG")?;
    write_atomically(&dir.join(format!("view_{index:02}_depth.png")), &png)?;
    write_atomically(
        &dir.join(format!("view_{index:02}_depth.npy")),
        &r.depth.to_npy(),
    )?;
    Ok(())
}

/// Writes `candidates` as NumPy arrays into `dir` (created if missing): `position.npy`,
/// `approach.npy`, `axis.npy` (n × 3), `quality.npy`, `width.npy`, `gripper.npy` (codes),
/// `view.npy` (n) and `pixel.npy` (n × 2), all float32.
pub fn write_candidates_npy(dir: &Path, candidates: &Candidates) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let n = candidates.len();
    let flat3 = |v: &[[f32; 3]]| v.iter().flatten().copied().collect::<Vec<f32>>();
    let files: [(&str, Vec<usize>, Vec<f32>); 8] = [
        ("position.npy", vec![n, 3], flat3(&candidates.position)),
        ("approach.npy", vec![n, 3], flat3(&candidates.approach)),
        ("axis.npy", vec![n, 3], flat3(&candidates.axis)),
        ("quality.npy", vec![n], candidates.quality.clone()),
        ("width.npy", vec![n], candidates.width.clone()),
        (
            "gripper.npy",
            vec![n],
            candidates
                .gripper
                .iter()
                .map(|g| f32::from(g.code()))
                .collect(),
        ),
        (
            "view.npy",
            vec![n],
            candidates.view.iter().map(|&v| v as f32).collect(),
        ),
        (
            "pixel.npy",
            vec![n, 2],
            candidates.pixel.iter().flatten().copied().collect(),
        ),
    ];
    for (name, shape, data) in files {
        write_atomically(&dir.join(name), &grasp::encode_f32(&shape, &data))?;
    }
    Ok(())
}
