//! Service names under a configurable prefix, so that two Pinpoint instances never collide.

/// Prefix of every service name unless configured otherwise.
pub const DEFAULT_PREFIX: &str = "pinpoint";

/// The names of Pinpoint's services under one prefix (`<prefix>/pen`, …).
///
/// Each name is used twice: for the publish-subscribe service carrying the data and for the
/// event service whose notifications wake the subscribers.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    /// `PenSample`s from the driver.
    pub pen: String,
    /// `ObjectPose`s from a pose detector.
    pub object_pose: String,
    /// `GraspPreview`s from the selector.
    pub preview: String,
    /// `Command`s from pedal, UI or CLI.
    pub command: String,
    /// `TaughtGrasp`s from the selector.
    pub taught: String,
}

impl ServiceNames {
    /// Names under `prefix` (no trailing slash), e.g. `pinpoint/pen`.
    pub fn new(prefix: &str) -> Self {
        let prefix = prefix.trim_end_matches('/');
        Self {
            pen: format!("{prefix}/pen"),
            object_pose: format!("{prefix}/object_pose"),
            preview: format!("{prefix}/preview"),
            command: format!("{prefix}/command"),
            taught: format!("{prefix}/taught"),
        }
    }
}

impl Default for ServiceNames {
    fn default() -> Self {
        Self::new(DEFAULT_PREFIX)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_sit_under_the_prefix() {
        let names = ServiceNames::new("test-7/");
        assert_eq!(names.pen, "test-7/pen");
        assert_eq!(names.taught, "test-7/taught");
        assert_eq!(ServiceNames::default().preview, "pinpoint/preview");
    }
}
