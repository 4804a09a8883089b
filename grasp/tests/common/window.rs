//! Shared by the model tests: a network run only on the window around the part gives the
//! whole view's cells there.

#![allow(dead_code)]

use grasp::{render, Gqcnn, QualityMap, Scene, TestBlock, ViewSphere, Window};

/// Largest difference between `window`'s map and the whole view's over the cells whose
/// patch lies in the window, and whether every other cell of the window's map is 0.
fn window_against_whole(
    whole: &QualityMap,
    windowed: &QualityMap,
    window: Window,
    field: usize,
    stride: usize,
) -> (f32, usize, bool) {
    let mut max_difference = 0f32;
    let mut inside = 0;
    let mut zero_outside = true;
    for h in 0..whole.rows {
        for w in 0..whole.cols {
            let (x, y) = (stride * w, stride * h);
            let in_window = x >= window.x0
                && y >= window.y0
                && x + field <= window.x0 + window.width
                && y + field <= window.y0 + window.height;
            if in_window {
                inside += 1;
                max_difference =
                    max_difference.max((whole.at(0, h, w) - windowed.at(0, h, w)).abs());
            } else {
                zero_outside &= windowed.at(0, h, w) == 0.0;
            }
        }
    }
    (max_difference, inside, zero_outside)
}

/// Renders every `step`-th default view of the test block, runs `model` on each whole view
/// and on one window size that holds every view's part cells (as precompute does), and
/// asserts the cells in the window agree within 1e-5, the others are 0, every on-part cell
/// is among them, and windows of another size are refused. Returns the window's share of
/// the view's pixels.
pub fn check_part_windows(model: &Gqcnn, step: usize) -> f64 {
    let scene = Scene::new(&TestBlock::default().mesh()).unwrap();
    let (rows, cols) = model.output_cells().unwrap();
    let contract = model.contract().clone();
    let views: Vec<_> = ViewSphere::dexnet_default()
        .views()
        .into_iter()
        .step_by(step)
        .collect();
    let rendered: Vec<_> = views.iter().map(|v| render(&scene, v, 0.0, 1)).collect();
    let spans: Vec<_> = rendered
        .iter()
        .map(|r| {
            model
                .part_cells(&r.part_mask, 516, 386)
                .expect("the part is in view")
        })
        .collect();
    let size = spans
        .iter()
        .map(|s| model.window_size(s))
        .fold((0, 0), |a, b| (a.0.max(b.0), a.1.max(b.1)));
    let windowed_model = model.resized(size.0, size.1).unwrap();
    assert_eq!(windowed_model.size(), size);
    let share = (size.0 * size.1) as f64 / (516.0 * 386.0);
    eprintln!(
        "window {} × {} px: {:.1} % of the view",
        size.0,
        size.1,
        100.0 * share
    );
    for (r, span) in rendered.iter().zip(&spans) {
        let whole = model.run(&r.depth, 0.0).unwrap();
        let window = model.window_for(span, size, 516, 386);
        assert!(
            window.x0.is_multiple_of(contract.stride_px)
                && window.y0.is_multiple_of(contract.stride_px)
        );
        let windowed = windowed_model
            .run_window(&r.depth, 0.0, window, rows, cols)
            .unwrap();
        let (difference, inside, zero_outside) = window_against_whole(
            &whole,
            &windowed,
            window,
            contract.receptive_field_px,
            contract.stride_px,
        );
        // The same arithmetic on the same pixels; tract's kernels may sum in another order
        // for another input size, so float32 rounding may differ (by 2e-6 here).
        assert!(difference <= 1e-5, "{difference} over {inside} cells");
        eprintln!("{inside} cells in the window, largest difference {difference:e}");
        assert!(zero_outside);
        // Every cell whose centre sees the part is among them: the candidates are the same.
        let mut on_part = 0;
        for h in 0..=span.rows.1 {
            for w in 0..=span.cols.1 {
                let (u, v) = whole.pixel(h, w);
                if r.part_mask[v * 516 + u] {
                    on_part += 1;
                    let (a, b) = (whole.at(0, h, w), windowed.at(0, h, w));
                    assert!(
                        (a - b).abs() <= 1e-5 && b > 0.0,
                        "cell ({h}, {w}): {a} vs {b}"
                    );
                }
            }
        }
        assert!(on_part > 20, "{on_part} cells on the part");
    }
    // A window pushed against the view's corner still holds the span, on the stride grid.
    let corner = grasp::CellSpan {
        rows: (rows - 3, rows - 2),
        cols: (cols - 3, cols - 2),
    };
    let window = model.window_for(&corner, size, 516, 386);
    assert!(window.x0 + window.width <= 516 && window.y0 + window.height <= 386);
    assert!(window.x0 <= contract.stride_px * corner.cols.0);
    assert!(
        window.x0 + window.width
            >= contract.stride_px * corner.cols.1 + contract.receptive_field_px
    );
    // A window of another size is refused, not misread.
    let wrong = Window {
        width: size.0 + 4,
        ..window
    };
    assert!(windowed_model
        .run_window(&rendered[0].depth, 0.0, wrong, rows, cols)
        .is_err());
    share
}
