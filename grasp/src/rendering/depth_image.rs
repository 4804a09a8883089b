//! Depth images: metres per pixel, row-major, 0 where the sensor saw nothing (a hole).
//! Hole filling for real images (as gqcnn does before its network), `.npy` in and out,
//! and 16-bit PNG export for inspection.

use crate::storage::npy::{self, NpyError};
use std::path::Path;

/// A depth image (m, camera z), row-major; 0 marks a hole.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Width (px).
    pub width: usize,
    /// Height (px).
    pub height: usize,
    /// Depth per pixel (m), row-major.
    pub depth_m: Vec<f32>,
}

/// Whether a depth value marks a hole (0, negative or NaN).
fn is_hole(depth_m: f32) -> bool {
    let valid = depth_m > 0.0;
    !valid
}

/// Depth units of the 16-bit PNG export: 0.1 mm per count (6.5 m full scale).
pub(crate) const PNG_METRES_PER_COUNT: f64 = 1e-4;

impl DepthImage {
    /// An image of `width × height` pixels all at `depth_m`.
    pub fn filled(width: usize, height: usize, depth_m: f32) -> Self {
        Self {
            width,
            height,
            depth_m: vec![depth_m; width * height],
        }
    }

    /// Depth at column `u`, row `v` (m).
    pub fn at(&self, u: usize, v: usize) -> f32 {
        self.depth_m[v * self.width + u]
    }

    /// Reads a `(H, W)` or `(H, W, 1)` float `.npy` of metres.
    pub fn read_npy(path: &Path) -> Result<Self, NpyError> {
        let array = npy::read_npy(path)?;
        let (height, width) = match array.shape.as_slice() {
            [h, w] | [h, w, 1] => (*h, *w),
            other => {
                return Err(NpyError::Format {
                    path: path.display().to_string(),
                    offset: 0,
                    message: format!("shape {other:?} is not (H, W) or (H, W, 1)"),
                })
            }
        };
        Ok(Self {
            width,
            height,
            depth_m: array.data.iter().map(|&d| d as f32).collect(),
        })
    }

    /// The image as `.npy` bytes, shape `(H, W)`, `<f4` metres.
    pub fn to_npy(&self) -> Vec<u8> {
        npy::encode_f32(&[self.height, self.width], &self.depth_m)
    }

    /// The image as a 16-bit grayscale PNG, 0.1 mm per count (`PNG_METRES_PER_COUNT`);
    /// holes stay 0.
    pub fn to_png16(&self) -> Result<Vec<u8>, png::EncodingError> {
        let mut out = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut out, self.width as u32, self.height as u32);
            encoder.set_color(png::ColorType::Grayscale);
            encoder.set_depth(png::BitDepth::Sixteen);
            let mut writer = encoder.write_header()?;
            let mut bytes = Vec::with_capacity(2 * self.depth_m.len());
            for &d in &self.depth_m {
                let counts = (f64::from(d) / PNG_METRES_PER_COUNT)
                    .round()
                    .clamp(0.0, 65535.0) as u16;
                bytes.extend_from_slice(&counts.to_be_bytes());
            }
            writer.write_image_data(&bytes)?;
        }
        Ok(out)
    }

    /// Fraction of pixels that are holes.
    pub fn hole_fraction(&self) -> f64 {
        let holes = self.depth_m.iter().filter(|d| is_hole(**d)).count();
        holes as f64 / self.depth_m.len().max(1) as f64
    }

    /// Fills every hole from its surroundings (push–pull: average the valid pixels down a
    /// pyramid until none is missing, then fill each level's holes from the coarser one).
    /// Valid pixels are kept as they are.
    pub fn inpainted(&self) -> Self {
        let mut levels = vec![(self.width, self.height, self.depth_m.clone())];
        while let Some((w, h, data)) = levels.last() {
            if data.iter().all(|d| *d > 0.0) || (*w == 1 && *h == 1) {
                break;
            }
            let (nw, nh) = (w.div_ceil(2), h.div_ceil(2));
            let mut coarse = vec![0.0f32; nw * nh];
            for y in 0..nh {
                for x in 0..nw {
                    let (mut sum, mut n) = (0.0f32, 0u32);
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let (sx, sy) = (2 * x + dx, 2 * y + dy);
                        if sx < *w && sy < *h && data[sy * w + sx] > 0.0 {
                            sum += data[sy * w + sx];
                            n += 1;
                        }
                    }
                    if n > 0 {
                        coarse[y * nw + x] = sum / n as f32;
                    }
                }
            }
            levels.push((nw, nh, coarse));
        }
        // Pull: fill each finer level's holes from the level above it.
        for i in (0..levels.len() - 1).rev() {
            let (cw, _, coarse) = levels[i + 1].clone();
            let (w, h, fine) = &mut levels[i];
            for y in 0..*h {
                for x in 0..*w {
                    let d = &mut fine[y * *w + x];
                    if is_hole(*d) {
                        *d = coarse[(y / 2) * cw + x / 2];
                    }
                }
            }
        }
        let (_, _, depth_m) = levels.swap_remove(0);
        Self {
            width: self.width,
            height: self.height,
            depth_m,
        }
    }
}

/// A binary object mask read from an 8-bit grayscale PNG (pixel > 128 is the object).
#[derive(Debug, Clone, PartialEq)]
pub struct Mask {
    /// Width (px).
    pub width: usize,
    /// Height (px).
    pub height: usize,
    /// Whether each pixel is the object, row-major.
    pub inside: Vec<bool>,
}

impl Mask {
    /// Reads a grayscale (or RGB/RGBA, first channel) 8-bit PNG.
    pub fn read_png(path: &Path) -> Result<Self, String> {
        let name = path.display();
        let bytes =
            files::read_bounded(path, files::DATA_LIMIT).map_err(|e| format!("{name}: {e}"))?;
        let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .map_err(|e| format!("{name}: {e}"))?;
        let mut buf = vec![0; reader.output_buffer_size().unwrap_or(0)];
        let info = reader
            .next_frame(&mut buf)
            .map_err(|e| format!("{name}: {e}"))?;
        if info.bit_depth != png::BitDepth::Eight {
            return Err(format!(
                "{name}: {:?} bits per sample; expected 8",
                info.bit_depth
            ));
        }
        let channels = info.color_type.samples();
        let (width, height) = (info.width as usize, info.height as usize);
        let inside = (0..width * height)
            .map(|i| buf[i * channels] > 128)
            .collect();
        Ok(Self {
            width,
            height,
            inside,
        })
    }

    /// Whether pixel `(u, v)` is the object.
    pub fn contains(&self, u: usize, v: usize) -> bool {
        u < self.width && v < self.height && self.inside[v * self.width + u]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inpainting_fills_holes_and_keeps_valid_pixels() {
        let mut image = DepthImage::filled(40, 30, 0.7);
        for v in 0..30 {
            for u in 0..40 {
                image.depth_m[v * 40 + u] = 0.6 + 0.002 * u as f32;
            }
        }
        let original = image.clone();
        for v in 10..20 {
            for u in 5..25 {
                image.depth_m[v * 40 + u] = 0.0;
            }
        }
        assert!(image.hole_fraction() > 0.15);
        let filled = image.inpainted();
        assert_eq!(filled.hole_fraction(), 0.0);
        for i in 0..filled.depth_m.len() {
            if image.depth_m[i] > 0.0 {
                assert_eq!(filled.depth_m[i], image.depth_m[i]);
            } else {
                // A smooth ramp is filled to within its range over the hole.
                assert!((filled.depth_m[i] - original.depth_m[i]).abs() < 0.03);
            }
        }
        let png = filled.to_png16().unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let back = crate::storage::npy::parse_npy(&filled.to_npy(), "x").unwrap();
        assert_eq!(back.shape, vec![30, 40]);
    }
}
