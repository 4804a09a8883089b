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
    plan: std::sync::Arc<TypedSimplePlan>,
    width: usize,
    height: usize,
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
        let load = |message: String| GqcnnError::Load {
            path: name.clone(),
            message,
        };
        let onnx = tract_onnx::onnx();
        let contract = Contract::from_proto(&proto, &name)?;
        if width < contract.receptive_field_px || height < contract.receptive_field_px {
            return Err(GqcnnError::Mismatch {
                path: name,
                message: format!(
                    "a {width} × {height} view is smaller than the model's {} px receptive field",
                    contract.receptive_field_px
                ),
            });
        }
        let plan = onnx
            .model_for_proto_model(&proto)
            .and_then(|m| m.with_input_fact(0, f32::fact([1, 1, height, width]).into()))
            .and_then(|m| m.into_optimized())
            .and_then(|m| m.into_runnable())
            .map_err(|e| load(format!("{e:#}")))?;
        Ok(Self {
            contract,
            plan,
            width,
            height,
        })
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
        let c = &self.contract;
        let reference = match c.gripper {
            Gripper::Suction => 0.0,
            Gripper::ParallelJaw => gripper_depth_m,
        };
        let (mean, std) = (c.im_mean, c.im_std);
        let input: Vec<f32> = depth
            .depth_m
            .iter()
            .map(|&d| ((f64::from(d) - reference - mean) / std) as f32)
            .collect();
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
        let [1, bins, rows, cols] = shape[..] else {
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
        let mut q: Vec<f32> = view.iter().copied().collect();
        // Cells whose patch runs past the image exist only through padding.
        let field = c.receptive_field_px;
        for k in 0..bins {
            for h in 0..rows {
                for w in 0..cols {
                    let partial = c.stride_px * h + field > self.height
                        || c.stride_px * w + field > self.width;
                    if partial {
                        q[(k * rows + h) * cols + w] = 0.0;
                    }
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
