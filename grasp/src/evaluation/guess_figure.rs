//! The evaluation's figures of one part: the Fig. 1-like panel of a guess (the view its
//! choice came from, with that view's Q map and the marks of [`crate::evaluation::figures`]), the Fig. 8
//! box plots of a part's outcomes, and the one-line description of a chosen candidate that
//! `pinpoint figure` prints.

use crate::evaluation::experiment::{Choice, GuessOutcome, Summary};
use crate::evaluation::figures::{box_plots, reliability_diagram, view_panel, Canvas, Marks};
use crate::quality::gqcnn::{Gqcnn, GqcnnError, QualityMap};
use crate::quality::scene::Scene;
use crate::rendering::views::View;
use crate::storage::store::Candidates;
use nalgebra::{Point3, Vector3};
use shm_types::Gripper;

/// Grid (px) on which the stored candidates of a view are drawn when no suction network
/// map is at hand: the analytic candidates' stride.
const CANDIDATE_GRID_PX: usize = 4;

/// The Fig. 1-like panel of one guess: the view its UGM choice came from (else the raw
/// grasp's), with the Q map of that view. `epsilon_m` is the search radius drawn around the
/// guess (m).
pub fn guess_panel(
    scene: &Scene,
    views: &[View],
    candidates: &Candidates,
    model: Option<&Gqcnn>,
    outcome: &GuessOutcome,
    epsilon_m: f64,
) -> Result<Canvas, GqcnnError> {
    let pick = outcome.ugm.candidate.or(outcome.raw.candidate).unwrap_or(0);
    let view_index = candidates.view.get(pick).copied().unwrap_or(0) as usize;
    let view = &views[view_index.min(views.len() - 1)];
    let rendered = crate::rendering::render::render(scene, view, 0.0, view_index as u64);
    let k = view.intrinsics;
    let suction_model = model.filter(|m| m.contract().gripper == Gripper::Suction);
    let suction_pick = candidates.gripper.get(pick) == Some(&Gripper::Suction);
    let map = match suction_model.filter(|_| suction_pick) {
        Some(model) => model.run(&rendered.depth, 0.0)?,
        None => stored_quality_map(candidates, view_index, k.width as usize, k.height as usize),
    };
    let camera_from_object = view.object_from_view.inverse();
    let project = |p: Point3<f64>| k.project(&(camera_from_object * p));
    let at = |i: Option<usize>| {
        i.and_then(|i| project(Point3::from(candidates.position[i].map(f64::from))))
    };
    // A parallel-jaw grasp is drawn as its jaws: centre ± half the width along the axis.
    let jaws = |i: Option<usize>| {
        let i = i.filter(|&i| candidates.gripper[i] == Gripper::ParallelJaw)?;
        let centre = Point3::from(candidates.position[i].map(f64::from));
        let half = Vector3::from(candidates.axis[i].map(f64::from))
            * (f64::from(candidates.width[i]) / 2.0);
        Some([project(centre + half)?, project(centre - half)?])
    };
    let guess_in_camera = camera_from_object * outcome.guess;
    let marks = Marks {
        guess: project(outcome.guess),
        radius_px: k.fx * epsilon_m / guess_in_camera.z.max(1e-3),
        raw: at(outcome.raw.candidate),
        chosen: at(outcome.ugm.candidate),
        raw_jaws: jaws(outcome.raw.candidate),
        chosen_jaws: jaws(outcome.ugm.candidate),
    };
    Ok(view_panel(&rendered.depth, &map, &marks))
}

/// The stored candidates of view `view_index` (analytic, or a parallel-jaw network's best
/// angle and depth per cell) as a Q map on the candidate grid of a `width` × `height` image.
fn stored_quality_map(
    candidates: &Candidates,
    view_index: usize,
    width: usize,
    height: usize,
) -> QualityMap {
    let (rows, cols) = (height / CANDIDATE_GRID_PX, width / CANDIDATE_GRID_PX);
    let mut q = vec![0.0f32; rows * cols];
    for i in 0..candidates.len() {
        if candidates.view[i] as usize == view_index {
            let [u, v] = candidates.pixel[i];
            let h = (v as usize / CANDIDATE_GRID_PX).min(rows - 1);
            let w = (u as usize / CANDIDATE_GRID_PX).min(cols - 1);
            q[h * cols + w] = candidates.quality[i];
        }
    }
    QualityMap {
        rows,
        cols,
        bins: 1,
        q,
        stride_px: CANDIDATE_GRID_PX,
        offset_px: 0,
    }
}

/// The Fig. 8-like box plots of a part's outcomes: UGM, distance / ε and success, raw
/// against the UGM's choice.
pub fn outcome_boxes(outcomes: &[GuessOutcome], epsilon_m: f64) -> Canvas {
    let column = |f: &dyn Fn(&GuessOutcome) -> (f64, f64)| -> (Vec<f64>, Vec<f64>) {
        outcomes.iter().map(f).unzip()
    };
    box_plots(&[
        column(&|o| (o.raw.ugm, o.ugm.ugm)),
        column(&|o| (o.raw.distance_m / epsilon_m, o.ugm.distance_m / epsilon_m)),
        column(&|o| (o.raw.success, o.ugm.success)),
    ])
}

/// The reliability diagram of `summary`'s raw and UGM choices (mean success against mean
/// Q per Q decile; [`Summary::reliability`]).
pub fn reliability_figure(summary: &Summary) -> Canvas {
    reliability_diagram([&summary.reliability[0], &summary.reliability[1]])
}

/// Where candidate `i` sits in 3-D (mm, object frame), the approach it carries and how it
/// was seen, with the choice's Q and analytic success, and what its tool meets on the approach
/// when it cannot reach it: the line `pinpoint figure` prints.
pub fn describe_choice(
    candidates: &Candidates,
    views: &[View],
    i: usize,
    choice: &Choice,
) -> String {
    let [x, y, z] = candidates.position[i].map(|v| f64::from(v) * 1e3);
    let approach = Vector3::from(candidates.approach[i].map(f64::from));
    let view_index = candidates.view[i] as usize;
    let tilt = views
        .get(view_index)
        .map_or(f64::NAN, |v| approach.angle(&v.optical_axis()).to_degrees());
    let [u, v] = candidates.pixel[i];
    let reach = choice.blocked_by.map_or(String::new(), |obstacle| {
        format!("; the tool meets the {} on its approach", obstacle.name())
    });
    format!(
        "({x:.1}, {y:.1}, {z:.1}) mm, approach ({:.2}, {:.2}, {:.2}) {tilt:.0}° from view {view_index}'s optical axis, pixel ({u:.0}, {v:.0}); Q {:.3}, analytic robust success {:.3}{reach}",
        approach.x, approach.y, approach.z, choice.quality, choice.success
    )
}
