//! The evaluation's pictures, drawn straight into RGB PNGs (no plotting library):
//!
//! - a view panel like the paper's Fig. 1: the depth image (near = light), with the guess
//!   (red cross), the search region of radius ε around it (red circle), the raw best-Q grasp
//!   (blue dot) and the UGM's choice (green dot), a parallel-jaw grasp with its two jaw
//!   contacts joined by a line; beside it the same view's Q map (black = 0, yellow = 1) with
//!   the same marks;
//! - box plots like its Fig. 8: for each measure a pair of boxes, raw (blue) and UGM (green):
//!   quartiles, median line, whiskers at the 5th and 95th percentiles, on a 0–1 scale with
//!   grid lines every 0.1.

use crate::evaluation::experiment::ReliabilityBin;
use crate::evaluation::stats::quantile;
use crate::quality::gqcnn::QualityMap;
use crate::rendering::depth_image::DepthImage;

/// An RGB raster.
#[derive(Debug, Clone, PartialEq)]
pub struct Canvas {
    /// Width (px).
    pub width: usize,
    /// Height (px).
    pub height: usize,
    /// RGB bytes, row-major.
    pub rgb: Vec<u8>,
}

/// Colours of the marks.
pub(crate) const RED: [u8; 3] = [220, 30, 30];
/// The raw grasp's colour.
pub(crate) const BLUE: [u8; 3] = [40, 90, 230];
/// The UGM choice's colour.
pub(crate) const GREEN: [u8; 3] = [20, 190, 60];

impl Canvas {
    /// A canvas filled with `colour`.
    pub fn new(width: usize, height: usize, colour: [u8; 3]) -> Self {
        let mut rgb = Vec::with_capacity(3 * width * height);
        for _ in 0..width * height {
            rgb.extend_from_slice(&colour);
        }
        Self { width, height, rgb }
    }

    /// Sets a pixel (ignored outside the canvas).
    pub fn set(&mut self, x: i64, y: i64, colour: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let i = 3 * (y as usize * self.width + x as usize);
            self.rgb[i..i + 3].copy_from_slice(&colour);
        }
    }

    /// A filled rectangle.
    pub fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, colour: [u8; 3]) {
        for y in y0.min(y1)..=y0.max(y1) {
            for x in x0.min(x1)..=x0.max(x1) {
                self.set(x, y, colour);
            }
        }
    }

    /// A filled disc.
    pub fn disc(&mut self, cx: f64, cy: f64, r: f64, colour: [u8; 3]) {
        let ri = r.ceil() as i64;
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                if ((dx * dx + dy * dy) as f64) <= r * r {
                    self.set(cx as i64 + dx, cy as i64 + dy, colour);
                }
            }
        }
    }

    /// A circle outline, 2 px thick.
    pub fn circle(&mut self, cx: f64, cy: f64, r: f64, colour: [u8; 3]) {
        let steps = (8.0 * r).max(64.0) as usize;
        for k in 0..steps {
            let a = core::f64::consts::TAU * k as f64 / steps as f64;
            for dr in [0.0, 1.0] {
                self.set(
                    (cx + (r + dr) * a.cos()) as i64,
                    (cy + (r + dr) * a.sin()) as i64,
                    colour,
                );
            }
        }
    }

    /// A straight segment from `(x0, y0)` to `(x1, y1)`, 3 px thick.
    pub fn line(&mut self, from: (f64, f64), to: (f64, f64), colour: [u8; 3]) {
        let steps = ((to.0 - from.0).hypot(to.1 - from.1).ceil() as usize).max(1);
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            let (x, y) = (from.0 + t * (to.0 - from.0), from.1 + t * (to.1 - from.1));
            for (dx, dy) in [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)] {
                self.set(x as i64 + dx, y as i64 + dy, colour);
            }
        }
    }

    /// A cross of half-size `s`.
    pub fn cross(&mut self, cx: f64, cy: f64, s: i64, colour: [u8; 3]) {
        for d in -s..=s {
            for t in -1..=1 {
                self.set(cx as i64 + d, cy as i64 + t, colour);
                self.set(cx as i64 + t, cy as i64 + d, colour);
            }
        }
    }

    /// Copies `other` with its top-left corner at (x, y).
    pub fn blit(&mut self, other: &Canvas, x: usize, y: usize) {
        for row in 0..other.height {
            for col in 0..other.width {
                let i = 3 * (row * other.width + col);
                let c = [other.rgb[i], other.rgb[i + 1], other.rgb[i + 2]];
                self.set((x + col) as i64, (y + row) as i64, c);
            }
        }
    }

    /// The canvas as PNG bytes.
    pub fn to_png(&self) -> Result<Vec<u8>, png::EncodingError> {
        let mut out = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut out, self.width as u32, self.height as u32);
            encoder.set_color(png::ColorType::Rgb);
            encoder.set_depth(png::BitDepth::Eight);
            encoder.write_header()?.write_image_data(&self.rgb)?;
        }
        Ok(out)
    }
}

/// The depth image in grey, near = light, scaled between its 2nd and 98th percentile.
pub(crate) fn depth_canvas(depth: &DepthImage) -> Canvas {
    let mut valid: Vec<f32> = depth.depth_m.iter().copied().filter(|d| *d > 0.0).collect();
    valid.sort_by(f32::total_cmp);
    let at = |q: f64| {
        valid
            .get(((valid.len().max(1) - 1) as f64 * q) as usize)
            .copied()
            .unwrap_or(1.0)
    };
    let (near, far) = (at(0.02), at(0.98).max(at(0.02) + 1e-3));
    let mut canvas = Canvas::new(depth.width, depth.height, [0, 0, 0]);
    for v in 0..depth.height {
        for u in 0..depth.width {
            let d = depth.at(u, v);
            if d > 0.0 {
                let g = (255.0 * (1.0 - ((d - near) / (far - near)).clamp(0.0, 1.0))) as u8;
                canvas.set(u as i64, v as i64, [g, g, g]);
            }
        }
    }
    canvas
}

/// The Q map at image resolution: each cell paints its stride × stride block, black (0)
/// through red to yellow (1).
pub(crate) fn quality_canvas(map: &QualityMap, width: usize, height: usize) -> Canvas {
    let mut canvas = Canvas::new(width, height, [0, 0, 0]);
    let half = map.stride_px as i64 / 2;
    for h in 0..map.rows {
        for w in 0..map.cols {
            let q = map.at(0, h, w).clamp(0.0, 1.0);
            let colour = [
                (255.0 * (2.0 * q).min(1.0)) as u8,
                (255.0 * (2.0 * q - 1.0).max(0.0)) as u8,
                0,
            ];
            let (u, v) = map.pixel(h, w);
            canvas.rect(
                u as i64 - half,
                v as i64 - half,
                u as i64 + half - 1,
                v as i64 + half - 1,
                colour,
            );
        }
    }
    canvas
}

/// Marks of one guess in a view (px): guess, search-region radius, raw and UGM grasps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Marks {
    /// The guess's pixel.
    pub guess: Option<(f64, f64)>,
    /// The search region's radius (px).
    pub radius_px: f64,
    /// The raw best-Q grasp's pixel.
    pub raw: Option<(f64, f64)>,
    /// The UGM choice's pixel.
    pub chosen: Option<(f64, f64)>,
    /// The raw grasp's jaw contacts (px), for a parallel jaw.
    pub raw_jaws: Option<[(f64, f64); 2]>,
    /// The UGM choice's jaw contacts (px), for a parallel jaw.
    pub chosen_jaws: Option<[(f64, f64); 2]>,
}

fn mark(canvas: &mut Canvas, marks: &Marks) {
    if let Some((u, v)) = marks.guess {
        canvas.circle(u, v, marks.radius_px, RED);
        canvas.cross(u, v, 7, RED);
    }
    for (jaws, colour) in [(marks.raw_jaws, BLUE), (marks.chosen_jaws, GREEN)] {
        if let Some([a, b]) = jaws {
            canvas.line(a, b, colour);
            canvas.disc(a.0, a.1, 3.0, colour);
            canvas.disc(b.0, b.1, 3.0, colour);
        }
    }
    if let Some((u, v)) = marks.raw {
        canvas.disc(u, v, 5.0, BLUE);
    }
    if let Some((u, v)) = marks.chosen {
        canvas.disc(u, v, 5.0, GREEN);
    }
}

/// The Fig. 1-like panel: depth with marks | Q map with marks, side by side.
pub(crate) fn view_panel(depth: &DepthImage, map: &QualityMap, marks: &Marks) -> Canvas {
    let mut left = depth_canvas(depth);
    let mut right = quality_canvas(map, depth.width, depth.height);
    mark(&mut left, marks);
    mark(&mut right, marks);
    let gap = 8;
    let mut panel = Canvas::new(2 * depth.width + gap, depth.height, [255, 255, 255]);
    panel.blit(&left, 0, 0);
    panel.blit(&right, depth.width + gap, 0);
    panel
}

/// Box plots of measures on a 0–1 scale: for each `(raw, ugm)` pair of samples, two boxes.
pub(crate) fn box_plots(pairs: &[(Vec<f64>, Vec<f64>)]) -> Canvas {
    let (width, height, margin) = (140 * pairs.len().max(1) + 40, 320usize, 20usize);
    let mut c = Canvas::new(width, height, [255, 255, 255]);
    let y_of = |v: f64| (height - margin) as f64 - v.clamp(0.0, 1.0) * (height - 2 * margin) as f64;
    for k in 0..=10 {
        let y = y_of(k as f64 / 10.0) as i64;
        c.rect(
            margin as i64,
            y,
            (width - margin) as i64,
            y,
            if k % 5 == 0 {
                [150, 150, 150]
            } else {
                [225, 225, 225]
            },
        );
    }
    for (p, (raw, ugm)) in pairs.iter().enumerate() {
        for (s, (sample, colour)) in [(raw, BLUE), (ugm, GREEN)].into_iter().enumerate() {
            let mut sorted: Vec<f64> = sample.iter().copied().filter(|v| v.is_finite()).collect();
            sorted.sort_by(f64::total_cmp);
            if sorted.is_empty() {
                continue;
            }
            let x0 = (margin + 20 + 140 * p + 55 * s) as i64;
            let x1 = x0 + 40;
            let [p05, q1, med, q3, p95] =
                [0.05, 0.25, 0.5, 0.75, 0.95].map(|q| y_of(quantile(&sorted, q)) as i64);
            let mid = (x0 + x1) / 2;
            c.rect(mid, p95, mid, q3, colour);
            c.rect(mid, q1, mid, p05, colour);
            c.rect(x0 + 10, p95, x1 - 10, p95, colour);
            c.rect(x0 + 10, p05, x1 - 10, p05, colour);
            c.rect(x0, q3, x1, q1, colour);
            c.rect(x0 + 2, q3 + 2, x1 - 2, q1 - 2, [255, 255, 255]);
            c.rect(x0, med - 1, x1, med + 1, [0, 0, 0]);
        }
    }
    c
}

/// A reliability diagram of the raw (blue) and the UGM (green) choices on a 0–1 square:
/// mean success (up) against mean Q (right) of each Q decile of `tables` (raw, ugm), a
/// disc whose area grows with the decile's choices, and the diagonal a calibrated Q keeps
/// to; grid lines every 0.1.
pub(crate) fn reliability_diagram(tables: [&[ReliabilityBin]; 2]) -> Canvas {
    let (size, margin) = (320usize, 20usize);
    let mut c = Canvas::new(size, size, [255, 255, 255]);
    let span = (size - 2 * margin) as f64;
    let x_of = |v: f64| margin as f64 + v.clamp(0.0, 1.0) * span;
    let y_of = |v: f64| (size - margin) as f64 - v.clamp(0.0, 1.0) * span;
    for k in 0..=10 {
        let colour = if k % 5 == 0 {
            [150, 150, 150]
        } else {
            [225, 225, 225]
        };
        let at = k as f64 / 10.0;
        c.rect(
            x_of(0.0) as i64,
            y_of(at) as i64,
            x_of(1.0) as i64,
            y_of(at) as i64,
            colour,
        );
        c.rect(
            x_of(at) as i64,
            y_of(1.0) as i64,
            x_of(at) as i64,
            y_of(0.0) as i64,
            colour,
        );
    }
    c.line((x_of(0.0), y_of(0.0)), (x_of(1.0), y_of(1.0)), [0, 0, 0]);
    let most = tables
        .iter()
        .flat_map(|t| t.iter().map(|b| b.count))
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    for (table, colour) in tables.into_iter().zip([BLUE, GREEN]) {
        for b in table.iter().filter(|b| b.count > 0) {
            let r = 2.0 + 8.0 * (b.count as f64 / most).sqrt();
            c.disc(x_of(b.mean_quality), y_of(b.mean_success), r, colour);
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reliability_diagram_puts_each_decile_at_its_q_and_success() {
        let bin = |q: f64, success: f64, count: usize| ReliabilityBin {
            q_from: (q * 10.0).floor() / 10.0,
            q_to: (q * 10.0).floor() / 10.0 + 0.1,
            count,
            mean_quality: q,
            mean_success: success,
        };
        let raw = [bin(0.95, 0.5, 40)];
        let ugm = [bin(0.25, 0.75, 10), bin(0.55, 0.0, 0)];
        let c = reliability_diagram([&raw, &ugm]);
        // 320 px square, 20 px margin: Q 0.95 → x 285, success 0.5 → y 160.
        let at = |x: usize, y: usize| c.rgb[(y * c.width + x) * 3..][..3].to_vec();
        assert_eq!(at(285, 160), BLUE.to_vec());
        // Q 0.25 → x 90, success 0.75 → y 90.
        assert_eq!(at(90, 90), GREEN.to_vec());
        // An empty decile draws nothing: Q 0.55, success 0 → (181, 300) is a grid line.
        assert_ne!(at(181, 299), GREEN.to_vec());
    }

    #[test]
    fn panels_and_plots_draw_what_they_are_given() {
        let depth = DepthImage::filled(120, 100, 0.6);
        let map = QualityMap {
            rows: 5,
            cols: 6,
            bins: 1,
            q: (0..30).map(|i| i as f32 / 29.0).collect(),
            stride_px: 16,
            offset_px: 16,
        };
        let marks = Marks {
            guess: Some((60.0, 50.0)),
            radius_px: 20.0,
            raw: Some((20.0, 20.0)),
            chosen: Some((70.0, 55.0)),
            raw_jaws: None,
            chosen_jaws: Some([(70.0, 35.0), (70.0, 75.0)]),
        };
        let panel = view_panel(&depth, &map, &marks);
        assert_eq!((panel.width, panel.height), (248, 100));
        let at = |c: &Canvas, x: usize, y: usize| {
            [
                c.rgb[3 * (y * c.width + x)],
                c.rgb[3 * (y * c.width + x) + 1],
                c.rgb[3 * (y * c.width + x) + 2],
            ]
        };
        assert_eq!(at(&panel, 20, 20), BLUE);
        assert_eq!(at(&panel, 70, 55), GREEN);
        assert_eq!(at(&panel, 128 + 70, 55), GREEN, "marks on the Q map too");
        assert_eq!(
            at(&panel, 70, 40),
            GREEN,
            "the jaw line between its contacts"
        );
        assert_eq!(at(&panel, 70, 75), GREEN, "a jaw contact");
        assert_eq!(
            at(&panel, 80, 50),
            RED,
            "circle of radius 20 around the guess"
        );
        let png = panel.to_png().unwrap();
        assert!(png.len() > 100 && &png[1..4] == b"PNG");
        let plots = box_plots(&[(vec![0.1, 0.2, 0.3], vec![0.7, 0.8, 0.9])]);
        // The raw box's median (0.2) is drawn in black at its height.
        let y = (320.0 - 20.0 - 0.2 * 280.0) as usize;
        assert_eq!(at(&plots, 60, y), [0, 0, 0]);
    }
}
