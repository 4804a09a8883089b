//! FC-GQ-CNN inference with tract on whole depth images, following the Dex-Net 4.0
//! contract (DESIGN §5): a 96 × 96 receptive field, output stride 4, output cell (h, w) ↔
//! pixel (4w + 48, 4h + 48). The model declares its contract in ONNX metadata (keys
//! `pinpoint.*`, written by `tools/dexnet_to_onnx.py` and the training script); it is read
//! and checked against the view before anything runs, with a clear error on mismatch.
//!
//! Input `depth` `[1, 1, H, W]`: `(depth − im_mean) / im_std` for suction;
//! `((depth − d) − im_mean) / im_std` for parallel jaw at gripper depth `d`.
//! Output `q` `[1, K, H', W']`: P(success) per angle bin (K = 1 for suction). Cells whose
//! 96-pixel patch runs past the image exist only through padding and are set to 0.

use crate::rendering::depth_image::DepthImage;
use shm_types::Gripper;
use std::path::Path;
use tract_onnx::prelude::*;

/// The contract version this code reads.
pub(crate) const CONTRACT: &str = "fc-gqcnn-1";

/// What a model file promises.
#[derive(Debug, Clone, PartialEq)]
pub struct Contract {
    /// Gripper rated.
    pub gripper: Gripper,
    /// Mean subtracted from the (gripper-relative) depth (m).
    pub im_mean: f64,
    /// Standard deviation the depth is divided by (m).
    pub im_std: f64,
    /// Receptive field (px).
    pub receptive_field_px: usize,
    /// Output stride (px).
    pub stride_px: usize,
    /// Pixel of output cell (0, 0) (px).
    pub offset_px: usize,
    /// Angle bins of the output (1 for suction).
    pub angle_bins: usize,
    /// Whether the model rates only the seal (`pinpoint.quality = seal`, the project's own
    /// model); the resistance to the part's weight is then applied analytically. Absent
    /// means the whole grasp (Dex-Net).
    pub seal_only: bool,
    /// Radius (m) of the suction cup whose seal the model was trained to rate, when its
    /// metadata says: `pinpoint.cup_radius_m`, or "cup radius N mm" in `pinpoint.label`
    /// (the project's own models); `None` for models that do not say (Dex-Net).
    pub cup_radius_m: Option<f64>,
}

/// Why a model cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum GqcnnError {
    /// The file could not be read or parsed as ONNX.
    #[error("{path}: {message}")]
    Load {
        /// Model path.
        path: String,
        /// tract's message.
        message: String,
    },
    /// The ONNX metadata lacks or garbles a contract field.
    #[error("{path}: metadata `{key}`: {message}")]
    Contract {
        /// Model path.
        path: String,
        /// Metadata key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The model does not fit the view (size, gripper).
    #[error("{path}: {message}")]
    Mismatch {
        /// Model path.
        path: String,
        /// What does not fit.
        message: String,
    },
    /// Running the network failed.
    #[error("inference: {0}")]
    Run(String),
}

/// A map of success probabilities over a view's output grid.
#[derive(Debug, Clone, PartialEq)]
pub struct QualityMap {
    /// Output rows H'.
    pub rows: usize,
    /// Output columns W'.
    pub cols: usize,
    /// Angle bins K.
    pub bins: usize,
    /// P(success), index `(bin · rows + h) · cols + w`; 0 where the patch is partial.
    pub q: Vec<f32>,
    /// Output stride (px).
    pub stride_px: usize,
    /// Pixel of cell (0, 0) (px).
    pub offset_px: usize,
}

impl QualityMap {
    /// A map of `rows × cols` cells rated 0 in every bin of `contract`.
    pub fn zeros(contract: &Contract, rows: usize, cols: usize) -> Self {
        Self {
            rows,
            cols,
            bins: contract.angle_bins,
            q: vec![0.0; contract.angle_bins * rows * cols],
            stride_px: contract.stride_px,
            offset_px: contract.offset_px,
        }
    }

    /// P(success) of cell `(h, w)` in bin `k`.
    pub fn at(&self, k: usize, h: usize, w: usize) -> f32 {
        self.q[(k * self.rows + h) * self.cols + w]
    }

    /// Pixel `(u, v)` of the centre of cell `(h, w)`.
    pub fn pixel(&self, h: usize, w: usize) -> (usize, usize) {
        (
            self.stride_px * w + self.offset_px,
            self.stride_px * h + self.offset_px,
        )
    }

    /// The best cell `(k, h, w, q)` for which `allowed(u, v)` holds at its pixel.
    pub fn best(
        &self,
        allowed: impl Fn(usize, usize) -> bool,
    ) -> Option<(usize, usize, usize, f32)> {
        let mut best: Option<(usize, usize, usize, f32)> = None;
        for k in 0..self.bins {
            for h in 0..self.rows {
                for w in 0..self.cols {
                    let (u, v) = self.pixel(h, w);
                    let q = self.at(k, h, w);
                    if allowed(u, v) && best.is_none_or(|b| q > b.3) {
                        best = Some((k, h, w, q));
                    }
                }
            }
        }
        best
    }
}

fn metadata(
    proto: &tract_onnx::pb::ModelProto,
    path: &str,
    key: &str,
) -> Result<String, GqcnnError> {
    proto
        .metadata_props
        .iter()
        .find(|p| p.key == key)
        .map(|p| p.value.clone())
        .ok_or_else(|| GqcnnError::Contract {
            path: path.to_string(),
            key: key.to_string(),
            message: "missing: not a Pinpoint FC-GQ-CNN model (convert Dex-Net checkpoints with tools/dexnet_to_onnx.py)".into(),
        })
}

fn number<T: std::str::FromStr>(
    proto: &tract_onnx::pb::ModelProto,
    path: &str,
    key: &str,
) -> Result<T, GqcnnError> {
    let text = metadata(proto, path, key)?;
    text.trim().parse::<T>().map_err(|_| GqcnnError::Contract {
        path: path.to_string(),
        key: key.to_string(),
        message: format!("`{text}` is not a number"),
    })
}

/// The cup radius (m) an ONNX model's metadata states: `pinpoint.cup_radius_m`, or the
/// millimetres after "cup radius " in `pinpoint.label`.
fn cup_radius(proto: &tract_onnx::pb::ModelProto) -> Option<f64> {
    let value = |key: &str| {
        proto
            .metadata_props
            .iter()
            .find(|p| p.key == key)
            .map(|p| p.value.as_str())
    };
    if let Some(metres) = value("pinpoint.cup_radius_m") {
        return metres
            .trim()
            .parse()
            .ok()
            .filter(|r: &f64| r.is_finite() && *r > 0.0);
    }
    let label = value("pinpoint.label")?;
    let after = &label[label.find("cup radius ")? + "cup radius ".len()..];
    let mm: f64 = after.split_whitespace().next()?.parse().ok()?;
    (after.split_whitespace().nth(1) == Some("mm") && mm.is_finite() && mm > 0.0)
        .then_some(mm / 1000.0)
}

impl Contract {
    /// Reads and checks the contract of an ONNX model.
    fn from_proto(proto: &tract_onnx::pb::ModelProto, path: &str) -> Result<Self, GqcnnError> {
        let bad = |key: &str, message: String| GqcnnError::Contract {
            path: path.to_string(),
            key: key.to_string(),
            message,
        };
        let version = metadata(proto, path, "pinpoint.contract")?;
        if version != CONTRACT {
            return Err(bad(
                "pinpoint.contract",
                format!("`{version}`; this build reads `{CONTRACT}`"),
            ));
        }
        let name = metadata(proto, path, "pinpoint.gripper")?;
        let gripper = Gripper::from_option_name(&name).ok_or_else(|| {
            bad(
                "pinpoint.gripper",
                format!("`{name}` is not suction or parallel-jaw"),
            )
        })?;
        let contract = Self {
            gripper,
            im_mean: number(proto, path, "pinpoint.im_mean")?,
            im_std: number(proto, path, "pinpoint.im_std")?,
            receptive_field_px: number(proto, path, "pinpoint.receptive_field_px")?,
            stride_px: number(proto, path, "pinpoint.stride_px")?,
            offset_px: number(proto, path, "pinpoint.offset_px")?,
            angle_bins: number(proto, path, "pinpoint.angle_bins")?,
            seal_only: proto
                .metadata_props
                .iter()
                .any(|p| p.key == "pinpoint.quality" && p.value == "seal"),
            cup_radius_m: cup_radius(proto),
        };
        if !(contract.im_std.is_finite() && contract.im_std > 0.0 && contract.im_mean.is_finite()) {
            return Err(bad(
                "pinpoint.im_std",
                "normalisation must be finite with im_std > 0".into(),
            ));
        }
        if contract.stride_px == 0 || contract.receptive_field_px == 0 || contract.angle_bins == 0 {
            return Err(bad(
                "pinpoint.stride_px",
                "stride, receptive field and bins must be positive".into(),
            ));
        }
        if contract.gripper == Gripper::Suction && contract.angle_bins != 1 {
            return Err(bad(
                "pinpoint.angle_bins",
                format!("{} for a suction model; expected 1", contract.angle_bins),
            ));
        }
        Ok(contract)
    }
}

/// A loaded FC-GQ-CNN, prepared for one image size.
#[derive(Debug)]
pub struct Gqcnn {
    contract: Contract,
    /// The graph as read, to plan it for another size ([`Gqcnn::resized`]).
    source: InferenceModel,
    plan: std::sync::Arc<TypedSimplePlan>,
    width: usize,
    height: usize,
    name: String,
}

/// The full cells of a view whose centre pixel sees the part: rows `rows.0..=rows.1`,
/// columns `cols.0..=cols.1` (inclusive), in the whole view's output grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CellSpan {
    /// First and last row.
    pub rows: (usize, usize),
    /// First and last column.
    pub cols: (usize, usize),
}

/// The pixels of a view a network runs on: `width × height` from column `x0`, row `y0`
/// (px), the corner on the model's stride grid so that every cell of the window is a cell
/// of the whole view.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// First column (px).
    pub x0: usize,
    /// First row (px).
    pub y0: usize,
    /// Columns (px).
    pub width: usize,
    /// Rows (px).
    pub height: usize,
}

impl Gqcnn {
    /// Loads `path`, checks its contract, and prepares it for `width × height` images.
    pub fn load(path: &Path, width: usize, height: usize) -> Result<Self, GqcnnError> {
        let name = path.display().to_string();
        let bytes = files::read_bounded(path, files::DATA_LIMIT).map_err(|e| GqcnnError::Load {
            path: name.clone(),
            message: e.to_string(),
        })?;
        Self::from_bytes(&bytes, &name, width, height)
    }

    /// Loads a model from its bytes (`name` is used in errors), as [`Gqcnn::load`].
    pub fn from_bytes(
        bytes: &[u8],
        name: &str,
        width: usize,
        height: usize,
    ) -> Result<Self, GqcnnError> {
        let proto = tract_onnx::onnx()
            .proto_model_for_read(&mut &bytes[..])
            .map_err(|e| GqcnnError::Load {
                path: name.to_string(),
                message: format!("{e}"),
            })?;
        Self::from_proto(proto, name, width, height)
    }

    fn from_proto(
        proto: tract_onnx::pb::ModelProto,
        name: &str,
        width: usize,
        height: usize,
    ) -> Result<Self, GqcnnError> {
        let name = name.to_string();
        let contract = Contract::from_proto(&proto, &name)?;
        fits_field(&contract, &name, width, height, "view")?;
        let source = tract_onnx::onnx()
            .model_for_proto_model(&proto)
            .map_err(|e| GqcnnError::Load {
                path: name.clone(),
                message: format!("{e:#}"),
            })?;
        Self::planned(contract, source, name, width, height)
    }

    /// `source` planned for `width × height` inputs.
    fn planned(
        contract: Contract,
        source: InferenceModel,
        name: String,
        width: usize,
        height: usize,
    ) -> Result<Self, GqcnnError> {
        let plan = plan_for(&source, width, height).map_err(|e| GqcnnError::Load {
            path: name.clone(),
            message: format!("{e:#}"),
        })?;
        Ok(Self {
            contract,
            source,
            plan,
            width,
            height,
            name,
        })
    }

    /// The same network planned for `width × height` inputs: a window of a larger view
    /// (see [`Gqcnn::run_window`]).
    pub fn resized(&self, width: usize, height: usize) -> Result<Self, GqcnnError> {
        fits_field(&self.contract, &self.name, width, height, "window")?;
        Self::planned(
            self.contract.clone(),
            self.source.clone(),
            self.name.clone(),
            width,
            height,
        )
    }

    /// The full cells (whole patch inside the `width × height` view) whose centre pixel is
    /// set in `part_mask` (row-major); `None` when there is none.
    pub fn part_cells(&self, part_mask: &[bool], width: usize, height: usize) -> Option<CellSpan> {
        let c = &self.contract;
        let full = |n: usize| {
            (n >= c.receptive_field_px).then(|| (n - c.receptive_field_px) / c.stride_px)
        };
        let (last_row, last_col) = (full(height)?, full(width)?);
        let mut span: Option<CellSpan> = None;
        for h in 0..=last_row {
            for w in 0..=last_col {
                let (u, v) = (c.stride_px * w + c.offset_px, c.stride_px * h + c.offset_px);
                if !part_mask.get(v * width + u).copied().unwrap_or(false) {
                    continue;
                }
                let s = span.get_or_insert(CellSpan {
                    rows: (h, h),
                    cols: (w, w),
                });
                s.rows = (s.rows.0.min(h), s.rows.1.max(h));
                s.cols = (s.cols.0.min(w), s.cols.1.max(w));
            }
        }
        span
    }

    /// Window size `(width, height)` (px) that holds the patches of `span`'s cells.
    pub fn window_size(&self, span: &CellSpan) -> (usize, usize) {
        let c = &self.contract;
        let size =
            |(first, last): (usize, usize)| c.stride_px * (last - first) + c.receptive_field_px;
        (size(span.cols), size(span.rows))
    }

    /// A window of `size` (px, at least [`Gqcnn::window_size`] of `span`, at most the
    /// view) inside a `width × height` view that holds `span`'s patches, its corner on the
    /// stride grid.
    pub fn window_for(
        &self,
        span: &CellSpan,
        size: (usize, usize),
        width: usize,
        height: usize,
    ) -> Window {
        let stride = self.contract.stride_px;
        let corner = |first: usize, window: usize, view: usize| {
            (stride * first).min((view - window.min(view)) / stride * stride)
        };
        Window {
            x0: corner(span.cols.0, size.0, width),
            y0: corner(span.rows.0, size.1, height),
            width: size.0.min(width),
            height: size.1.min(height),
        }
    }

    /// The image size the plan was prepared for (px): `(width, height)`.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The model's contract.
    pub fn contract(&self) -> &Contract {
        &self.contract
    }

    /// Runs the network on `depth` with the contract's normalisation, relative to
    /// `gripper_depth_m` for parallel-jaw models (ignored for suction).
    pub fn run(&self, depth: &DepthImage, gripper_depth_m: f64) -> Result<QualityMap, GqcnnError> {
        if depth.width != self.width || depth.height != self.height {
            return Err(GqcnnError::Run(format!(
                "image is {} × {}; the model was prepared for {} × {}",
                depth.width, depth.height, self.width, self.height
            )));
        }
        let window = Window {
            x0: 0,
            y0: 0,
            width: self.width,
            height: self.height,
        };
        let (rows, cols) = self.output_cells()?;
        self.run_window(depth, gripper_depth_m, window, rows, cols)
    }

    /// Output cells `(rows, cols)` of this plan's input size, the last row and column
    /// partial where the poolings pad.
    pub fn output_cells(&self) -> Result<(usize, usize), GqcnnError> {
        let fact = self
            .plan
            .model()
            .output_fact(0)
            .map_err(|e| GqcnnError::Run(format!("{e:#}")))?;
        let shape: Vec<usize> = fact
            .shape
            .as_concrete()
            .map(<[usize]>::to_vec)
            .unwrap_or_default();
        match shape[..] {
            [1, _, rows, cols] => Ok((rows, cols)),
            _ => Err(GqcnnError::Run(format!(
                "output shape {shape:?}; expected [1, K, H', W']"
            ))),
        }
    }

    /// Runs the network on `window` of `depth` (the window has this plan's size) and
    /// returns the map of the whole view, `rows × cols` cells: the cells whose patch lies in
    /// the window hold what a run on the whole view gives there (the convolutions are
    /// VALID, and the poolings pad only past a window's last full cell); all others are 0.
    /// So a network run only on the part's region and its receptive field gives the part's
    /// cells at a fraction of the cost.
    pub fn run_window(
        &self,
        depth: &DepthImage,
        gripper_depth_m: f64,
        window: Window,
        rows: usize,
        cols: usize,
    ) -> Result<QualityMap, GqcnnError> {
        let c = &self.contract;
        let fits = window.width == self.width
            && window.height == self.height
            && window.x0 + window.width <= depth.width
            && window.y0 + window.height <= depth.height
            && window.x0.is_multiple_of(c.stride_px)
            && window.y0.is_multiple_of(c.stride_px);
        if !fits {
            return Err(GqcnnError::Run(format!(
                "window {window:?} of a {} × {} image; the model was prepared for {} × {} windows on its {} px stride",
                depth.width, depth.height, self.width, self.height, c.stride_px
            )));
        }
        let reference = match c.gripper {
            Gripper::Suction => 0.0,
            Gripper::ParallelJaw => gripper_depth_m,
        };
        let (mean, std) = (c.im_mean, c.im_std);
        let mut input = Vec::with_capacity(self.width * self.height);
        for row in depth.depth_m[window.y0 * depth.width..]
            .chunks(depth.width)
            .take(self.height)
        {
            input.extend(
                row[window.x0..window.x0 + self.width]
                    .iter()
                    .map(|&d| ((f64::from(d) - reference - mean) / std) as f32),
            );
        }
        let tensor = tract_ndarray::Array4::from_shape_vec((1, 1, self.height, self.width), input)
            .map_err(|e| GqcnnError::Run(e.to_string()))?;
        let outputs = self
            .plan
            .run(tvec!(Tensor::from(tensor).into()))
            .map_err(|e| GqcnnError::Run(format!("{e:#}")))?;
        let view = outputs[0]
            .to_plain_array_view::<f32>()
            .map_err(|e| GqcnnError::Run(format!("{e:#}")))?;
        let shape = view.shape().to_vec();
        let [1, bins, window_rows, window_cols] = shape[..] else {
            return Err(GqcnnError::Run(format!(
                "output shape {shape:?}; expected [1, K, H', W']"
            )));
        };
        if bins != c.angle_bins {
            return Err(GqcnnError::Run(format!(
                "{bins} output bins; the contract says {}",
                c.angle_bins
            )));
        }
        let window_q: Vec<f32> = view.iter().copied().collect();
        let mut q = vec![0.0; bins * rows * cols];
        let field = c.receptive_field_px;
        let (first_row, first_col) = (window.y0 / c.stride_px, window.x0 / c.stride_px);
        for k in 0..bins {
            for h in 0..window_rows {
                for w in 0..window_cols {
                    // Cells whose patch runs past the window exist only through padding.
                    let partial = c.stride_px * h + field > self.height
                        || c.stride_px * w + field > self.width;
                    let (full_h, full_w) = (first_row + h, first_col + w);
                    if partial || full_h >= rows || full_w >= cols {
                        continue;
                    }
                    q[(k * rows + full_h) * cols + full_w] =
                        window_q[(k * window_rows + h) * window_cols + w];
                }
            }
        }
        Ok(QualityMap {
            rows,
            cols,
            bins,
            q,
            stride_px: c.stride_px,
            offset_px: c.offset_px,
        })
    }
}

/// Refuses a `width × height` input (a "view" or a "window", as `what` says) smaller than
/// the model's receptive field.
fn fits_field(
    contract: &Contract,
    name: &str,
    width: usize,
    height: usize,
    what: &str,
) -> Result<(), GqcnnError> {
    let field = contract.receptive_field_px;
    if width < field || height < field {
        return Err(GqcnnError::Mismatch {
            path: name.to_string(),
            message: format!(
                "a {width} × {height} {what} is smaller than the model's {field} px receptive field"
            ),
        });
    }
    Ok(())
}

/// Plans `source` for `[1, 1, height, width]` inputs.
fn plan_for(
    source: &InferenceModel,
    width: usize,
    height: usize,
) -> TractResult<std::sync::Arc<TypedSimplePlan>> {
    source
        .clone()
        .with_input_fact(0, f32::fact([1, 1, height, width]).into())?
        .into_optimized()?
        .into_runnable()
}
