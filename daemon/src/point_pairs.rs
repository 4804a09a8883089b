//! Point pairs measured in two frames, from CSV: one pair per line,
//! `tracker_x,tracker_y,tracker_z,robot_x,robot_y,robot_z` in metres. Blank lines and lines
//! starting with `#` are skipped; a first line with no number in it is taken as a header.

use nalgebra::Point3;
use std::path::Path;

/// A point seen by the pen (tracker frame) and by the robot (robot base frame), m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointPair {
    /// The point in the tracker frame (m).
    pub in_tracker: Point3<f64>,
    /// The same point in the robot base frame (m).
    pub in_robot: Point3<f64>,
    /// Line of the file it came from (1-based).
    pub line: usize,
}

/// An error reading a pairs file; names the file, line and column.
#[derive(Debug, thiserror::Error)]
pub enum PairsError {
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
pub fn load(path: &Path) -> Result<Vec<PointPair>, PairsError> {
    let name = path.display().to_string();
    let text =
        files::read_text_bounded(path, files::CONFIG_LIMIT).map_err(|source| PairsError::Io {
            path: name.clone(),
            source,
        })?;
    parse(&text, &name)
}

/// Parses CSV text; `name` is used in error messages.
pub fn parse(text: &str, name: &str) -> Result<Vec<PointPair>, PairsError> {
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
