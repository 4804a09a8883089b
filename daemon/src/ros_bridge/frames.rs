//! The ROS 2 frame names the bridge uses for Pinpoint's frames, configurable with
//! `--frame NAME=VALUE` (e.g. `--frame robot=base_link`).

/// The frame names, one per Pinpoint frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct FrameNames {
    /// The lighthouse world (`tracker`).
    pub tracker: String,
    /// The robot base (`robot`).
    pub robot: String,
    /// The pen's body (`pen`).
    pub pen: String,
    /// The pen's tip (`pen_tip`), the pen's orientation at the tip's position.
    pub tip: String,
    /// The part (`object`).
    pub object: String,
    /// The work-cell camera (`camera`).
    pub camera: String,
    /// Prefix of the base stations' frames (`station_` → `station_0`, `station_1`…).
    pub station_prefix: String,
}

impl Default for FrameNames {
    fn default() -> Self {
        Self {
            tracker: "tracker".into(),
            robot: "robot".into(),
            pen: "pen".into(),
            tip: "pen_tip".into(),
            object: "object".into(),
            camera: "camera".into(),
            station_prefix: "station_".into(),
        }
    }
}

impl FrameNames {
    /// The defaults with each `NAME=VALUE` of `overrides` applied.
    pub(crate) fn with(overrides: &[String]) -> Result<Self, String> {
        let mut names = Self::default();
        for item in overrides {
            let (name, value) = item
                .split_once('=')
                .ok_or_else(|| format!("--frame {item}: give NAME=VALUE"))?;
            let valid = !value.is_empty()
                && value
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/');
            if !valid {
                return Err(format!(
                    "--frame {item}: a frame name is letters, digits, `_` and `/`"
                ));
            }
            let slot = match name {
                "tracker" => &mut names.tracker,
                "robot" => &mut names.robot,
                "pen" => &mut names.pen,
                "tip" => &mut names.tip,
                "object" => &mut names.object,
                "camera" => &mut names.camera,
                "station" => &mut names.station_prefix,
                other => {
                    return Err(format!(
                        "--frame {other}=…: the frames are tracker, robot, pen, tip, object, camera and station (a prefix)"
                    ))
                }
            };
            *slot = value.to_string();
        }
        Ok(names)
    }

    /// The frame of station `id`.
    pub(crate) fn station(&self, id: u8) -> String {
        format!("{}{id}", self.station_prefix)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_renamed_one_by_one_and_typos_are_named() {
        let names = FrameNames::with(&["robot=base_link".into(), "station=lh_".into()]).unwrap();
        assert_eq!(names.robot, "base_link");
        assert_eq!(names.station(1), "lh_1");
        assert_eq!(names.tracker, "tracker");
        assert!(FrameNames::with(&["robt=x".into()])
            .unwrap_err()
            .contains("robt"));
        assert!(FrameNames::with(&["robot".into()]).is_err());
        assert!(FrameNames::with(&["robot=a b".into()]).is_err());
    }
}
