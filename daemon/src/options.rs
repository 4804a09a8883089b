//! The one validation layer of numeric options, and of the gripper names: every number a
//! user types is parsed by one of these, so it is finite and within a range that fits memory
//! and time, and clap refuses anything else with the range in its message (exit status 2)
//! before a command starts.

use base::frames::{pose_from_parts, Pose};
use drivers::MAX_STATION_DISTANCE_M;
use std::path::PathBuf;

/// A real number in `[lo, hi]` (`lo` excluded when `lo_open`), finite.
fn real(lo: f64, hi: f64, lo_open: bool) -> impl Fn(&str) -> Result<f64, String> + Clone {
    move |value: &str| {
        let x: f64 = value
            .trim()
            .parse()
            .map_err(|_| format!("`{value}` is not a number"))?;
        let above = if lo_open { x > lo } else { x >= lo };
        if x.is_finite() && above && x <= hi {
            Ok(x)
        } else {
            let open = if lo_open { "(" } else { "[" };
            Err(format!("{x} is outside {open}{lo}, {hi}]"))
        }
    }
}

/// A real number in `(0, hi]`.
pub(crate) fn positive(hi: f64) -> impl Fn(&str) -> Result<f64, String> + Clone {
    real(0.0, hi, true)
}

/// A real number in `[lo, hi]`.
pub(crate) fn between(lo: f64, hi: f64) -> impl Fn(&str) -> Result<f64, String> + Clone {
    real(lo, hi, false)
}

/// A probability in `[0, 1]`.
pub(crate) fn probability(value: &str) -> Result<f64, String> {
    between(0.0, 1.0)(value)
}

/// A whole number in `[lo, hi]`.
pub(crate) fn count(lo: u64, hi: u64) -> impl Fn(&str) -> Result<u64, String> + Clone {
    move |value: &str| {
        let n: u64 = value
            .trim()
            .parse()
            .map_err(|_| format!("`{value}` is not a whole number"))?;
        if (lo..=hi).contains(&n) {
            Ok(n)
        } else {
            Err(format!("{n} is outside [{lo}, {hi}]"))
        }
    }
}

/// A whole number in `[lo, hi]`, as `usize`.
pub(crate) fn size(lo: usize, hi: usize) -> impl Fn(&str) -> Result<usize, String> + Clone {
    move |value: &str| count(lo as u64, hi as u64)(value).map(|n| n as usize)
}

/// A whole number in `[lo, hi]`, as `u32`.
pub(crate) fn count32(lo: u32, hi: u32) -> impl Fn(&str) -> Result<u32, String> + Clone {
    move |value: &str| count(u64::from(lo), u64::from(hi))(value).map(|n| n as u32)
}

/// The comma-separated numbers of `value`; `None` when one of them is not a number.
fn comma_numbers(value: &str) -> Option<Vec<f64>> {
    value
        .split(',')
        .map(|x| x.trim().parse::<f64>().ok())
        .collect()
}

/// A point `x,y,z` of three finite numbers (the unit is the option's).
pub(crate) fn point3(value: &str) -> Result<[f64; 3], String> {
    let numbers = comma_numbers(value).ok_or_else(|| format!("`{value}`: expected x,y,z"))?;
    match numbers[..] {
        [x, y, z] if numbers.iter().all(|v| v.is_finite()) => Ok([x, y, z]),
        _ => Err(format!("`{value}`: expected three finite numbers x,y,z")),
    }
}

/// A pose of the pen, `x,y,z` (m, tracker frame) or `x,y,z,qx,qy,qz,qw`, within the
/// stations' reach, the quaternion unit.
pub(crate) fn resting_pose(text: &str) -> Result<Pose, String> {
    let values = comma_numbers(text).ok_or_else(|| format!("`{text}`: not numbers"))?;
    if values.iter().any(|v| !v.is_finite()) {
        return Err(format!("`{text}`: values must be finite"));
    }
    let distance_m = values.iter().take(3).map(|v| v * v).sum::<f64>().sqrt();
    if distance_m > MAX_STATION_DISTANCE_M {
        return Err(format!(
            "`{text}`: {distance_m} m from the tracker origin; the pen must be within the stations' {MAX_STATION_DISTANCE_M} m"
        ));
    }
    match values.as_slice() {
        [x, y, z] => Ok(pose_from_parts([*x, *y, *z], [0.0, 0.0, 0.0, 1.0])),
        [x, y, z, qx, qy, qz, qw] => {
            let norm = (qx * qx + qy * qy + qz * qz + qw * qw).sqrt();
            if (norm - 1.0).abs() > 1e-3 {
                return Err(format!(
                    "`{text}`: the quaternion has norm {norm}; it must be unit"
                ));
            }
            Ok(pose_from_parts([*x, *y, *z], [*qx, *qy, *qz, *qw]))
        }
        _ => Err(format!("`{text}`: expected x,y,z or x,y,z,qx,qy,qz,qw")),
    }
}

/// Densest material a part can be made of (kg/m³): osmium is 22 590.
pub(crate) const MAX_DENSITY_KG_M3: f64 = 23_000.0;

/// Parses a part density (kg/m³): finite, positive, at most [`MAX_DENSITY_KG_M3`].
pub(crate) fn density(value: &str) -> Result<f64, String> {
    match value.parse::<f64>() {
        Ok(d) if d.is_finite() && d > 0.0 && d <= MAX_DENSITY_KG_M3 => Ok(d),
        _ => Err(format!(
            "`{value}` is not a density in kg/m³ (aluminium 2700, steel 7850, ABS 1050)"
        )),
    }
}

/// The gripper of `--gripper-config FILE`, or the built-in one without it.
pub(crate) fn gripper_model(path: Option<&std::path::Path>) -> anyhow::Result<grasp::GripperModel> {
    match path {
        Some(p) => Ok(grasp::GripperModel::load(p)?),
        None => Ok(grasp::GripperModel::default()),
    }
}

/// Parses `PATH` arguments that must name an existing regular file; a folder or a device
/// is refused as what it is.
pub(crate) fn existing_file(value: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(value);
    match std::fs::metadata(&path) {
        Ok(m) if m.is_file() => Ok(path),
        Ok(m) if m.is_dir() => Err(format!("{value}: is a folder, not a file")),
        Ok(_) => Err(format!("{value}: not a regular file")),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(format!("{value}: no such file")),
        Err(e) => Err(format!("{value}: {e}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resting_poses_are_near_unit_and_in_reach() {
        let pose = resting_pose("0.1,0.2,0.3").unwrap();
        assert_eq!(
            pose.translation.vector,
            nalgebra::Vector3::new(0.1, 0.2, 0.3)
        );
        let turned = resting_pose("0,0,0,0,0,0.7071068,0.7071068").unwrap();
        assert!((turned.rotation.angle() - std::f64::consts::FRAC_PI_2).abs() < 1e-6);
        for bad in ["1,2", "0,0,0,0,0,1,1", "101,0,0", "0,nan,0", "a,b,c"] {
            assert!(resting_pose(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn points_are_three_finite_numbers() {
        assert_eq!(point3("0.01, -0.02,0.03"), Ok([0.01, -0.02, 0.03]));
        for bad in ["1,2", "1,2,3,4", "1,x,3", "1,nan,3", ""] {
            assert!(point3(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn ranges_refuse_what_would_run_away() {
        let rate = positive(10_000.0);
        assert_eq!(rate("120"), Ok(120.0));
        for bad in ["0", "-5", "nan", "inf", "1e400", "10001", "x"] {
            assert!(rate(bad).is_err(), "{bad}");
        }
        assert!(rate("0").unwrap_err().contains("(0, 10000]"));
        assert_eq!(probability("0"), Ok(0.0));
        assert!(probability("1.5").is_err());
        let guesses = size(1, 100_000);
        for bad in ["0", "18446744073709551615", "4294967295", "-1", "1.5"] {
            assert!(guesses(bad).is_err(), "{bad}");
        }
        assert_eq!(guesses("400"), Ok(400));
    }
}

/// How the part's mesh helps a suction network (`precompute`, `evaluate`): it checks the
/// candidates the network rates high (`grasp::AnalyticCheck`) and adds views where no view
/// reaches a sealing face (`grasp::views_for_uncovered_seals`).
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct CheckArgs {
    /// Pose perturbations with which the part's mesh checks every suction candidate the
    /// network rates at least 0.05 or that lies within 4 mm of a sampled seal: its Q
    /// becomes the posterior mean of its seal under these many perturbations (2 mm, 2°),
    /// the network's Q counting as two, times the cup's hold on the part's weight. 0: no
    /// check, the network's Q as it is. Analytic qualities are not affected.
    #[arg(long, default_value_t = grasp::AnalyticCheck::default().samples, value_parser = size(0, 256))]
    pub check_samples: usize,
    /// Most views added, beside the teaching views, where the part seals on a face no
    /// view sees within 30° of its optical axis (the only cells a suction network may
    /// rate); each looks straight at such a face. 0: the teaching views only. Not used by
    /// `--model analytic`, whose candidates come from any angle.
    #[arg(long, default_value_t = grasp::CoverageConfig::default().max_added_views, value_parser = size(0, 64))]
    pub added_views: usize,
}

impl CheckArgs {
    /// The check these options ask for.
    pub fn analytic_check(&self) -> grasp::AnalyticCheck {
        if self.check_samples == 0 {
            grasp::AnalyticCheck::OFF
        } else {
            grasp::AnalyticCheck {
                samples: self.check_samples,
                ..grasp::AnalyticCheck::default()
            }
        }
    }
}
