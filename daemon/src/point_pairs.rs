//! Point pairs measured in two frames, from CSV: one pair per line,
//! `tracker_x,tracker_y,tracker_z,robot_x,robot_y,robot_z` in metres. Blank lines and lines
//! starting with `#` are skipped; a first line with no number in it is taken as a header.
//! [`fit_robot_from_tracker`] fits `robot_from_tracker` to them and says when not to write it.

use anyhow::Context;
use drivers::{fit_rigid_robust, RobustRigidFit};
use nalgebra::Point3;
use std::path::Path;

/// A point seen by the pen (tracker frame) and by the robot (robot base frame), m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PointPair {
    /// The point in the tracker frame (m).
    pub in_tracker: Point3<f64>,
    /// The same point in the robot base frame (m).
    pub in_robot: Point3<f64>,
    /// Line of the file it came from (1-based).
    pub line: usize,
}

/// An error reading a pairs file; names the file, line and column.
#[derive(Debug, thiserror::Error)]
pub(crate) enum PairsError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// OS error.
        source: std::io::Error,
    },
    /// A line that is not six finite numbers.
    #[error("{path}:{line}: column {column}: {message}")]
    Invalid {
        /// File path.
        path: String,
        /// Line (1-based).
        line: usize,
        /// Column (1-based).
        column: usize,
        /// What is wrong.
        message: String,
    },
}

/// Reads the pairs of a CSV file.
pub(crate) fn load(path: &Path) -> Result<Vec<PointPair>, PairsError> {
    let name = path.display().to_string();
    let text =
        files::read_text_bounded(path, files::CONFIG_LIMIT).map_err(|source| PairsError::Io {
            path: name.clone(),
            source,
        })?;
    parse(&text, &name)
}

/// Parses CSV text; `name` is used in error messages.
pub(crate) fn parse(text: &str, name: &str) -> Result<Vec<PointPair>, PairsError> {
    let mut pairs = Vec::new();
    let mut first = true;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let is_header = first && fields.iter().all(|f| f.parse::<f64>().is_err());
        first = false;
        if is_header {
            continue;
        }
        let invalid = |column: usize, message: String| PairsError::Invalid {
            path: name.to_string(),
            line: i + 1,
            column,
            message,
        };
        if fields.len() != 6 {
            return Err(invalid(
                fields.len().min(6) + 1,
                format!(
                    "has {} fields; expected 6 (tracker x,y,z then robot x,y,z, m)",
                    fields.len()
                ),
            ));
        }
        let mut values = [0.0; 6];
        for (c, (field, value)) in fields.iter().zip(values.iter_mut()).enumerate() {
            *value = field
                .parse::<f64>()
                .map_err(|_| invalid(c + 1, format!("`{field}` is not a number")))?;
            if !value.is_finite() {
                return Err(invalid(c + 1, format!("`{field}` is not finite")));
            }
        }
        pairs.push(PointPair {
            in_tracker: Point3::new(values[0], values[1], values[2]),
            in_robot: Point3::new(values[3], values[4], values[5]),
            line: i + 1,
        });
    }
    Ok(pairs)
}

/// `robot_from_tracker` fitted to point pairs, with the reason it should not be written.
#[derive(Debug, Clone)]
pub(crate) struct RobotFit {
    /// The fit over the inliers, and every pair's residual.
    pub robust: RobustRigidFit,
    /// Lines of `source` whose pairs are outliers.
    pub outlier_lines: Vec<usize>,
    /// Why the fit should not be written into a cell (outliers, or an rms over the
    /// limit), naming `source` and the option that allows it.
    pub refusal: Option<String>,
}

/// Fits `robot_from_tracker` to `pairs` read from `source` (Kabsch, ignoring pairs farther
/// than `outlier_mm` from the fit of the others), refusing outliers and an rms over
/// `max_rms_mm`.
pub(crate) fn fit_robot_from_tracker(
    pairs: &[PointPair],
    source: &Path,
    outlier_mm: f64,
    max_rms_mm: f64,
) -> anyhow::Result<RobotFit> {
    let both: Vec<_> = pairs.iter().map(|p| (p.in_robot, p.in_tracker)).collect();
    let robust = fit_rigid_robust(&both, outlier_mm * 1e-3).with_context(|| {
        format!(
            "{}: {} pairs; need at least 3 points that are not on one line and agree within --outlier-mm {}",
            source.display(),
            pairs.len(),
            outlier_mm
        )
    })?;
    let fit = &robust.fit;
    let residuals = &robust.residual_m;
    let outlier_lines: Vec<usize> = robust.outliers().map(|i| pairs[i].line).collect();
    let refusal = if !outlier_lines.is_empty() {
        Some(format!(
            "{}: {} of {} pairs are outliers (farther than --outlier-mm {} from the fit of the others): {}; measure them again or remove them, or pass --force to write the fit without them",
            source.display(),
            outlier_lines.len(),
            pairs.len(),
            outlier_mm,
            robust
                .outliers()
                .map(|i| format!("line {} ({:.1} mm)", pairs[i].line, residuals[i] * 1e3))
                .collect::<Vec<_>>()
                .join(", ")
        ))
    } else if fit.rms_m * 1e3 > max_rms_mm {
        Some(format!(
            "{}: rms {:.2} mm over the {} pairs exceeds --max-rms-mm {}; pass --force to write it anyway",
            source.display(),
            fit.rms_m * 1e3,
            pairs.len(),
            max_rms_mm
        ))
    } else {
        None
    };
    Ok(RobotFit {
        robust,
        outlier_lines,
        refusal,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_names_bad_fields() {
        let text = "tx,ty,tz,rx,ry,rz\n# a comment\n0,0,0,1,2,3\n\n0.1,0,0,1.1,2,3\n";
        let pairs = parse(text, "p.csv").unwrap();
        assert_eq!(pairs.len(), 2);
        assert_eq!(pairs[1].in_robot, Point3::new(1.1, 2.0, 3.0));
        assert_eq!(pairs[1].line, 5);
        let e = parse("0,0,0,1,2,x\n", "p.csv").unwrap_err().to_string();
        assert!(e.contains("p.csv:1: column 6"), "{e}");
        let e = parse("0,0,0,1,2,3\n0,0,NaN,1,2,3\n", "p.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("p.csv:2: column 3") && e.contains("not finite"),
            "{e}"
        );
        let e = parse("0,0,0,1,2\n", "p.csv").unwrap_err().to_string();
        assert!(e.contains("5 fields"), "{e}");
    }
}
