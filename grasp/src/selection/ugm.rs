//! The User Grasp Metric of Pantano et al.: `UGM(P, u) = sqrt(Q(u) · (1 − d(u, P)/ε))`.

/// Default ε (m): radius of the largest graspable size.
pub const DEFAULT_EPSILON_M: f64 = 0.05;

/// UGM of a candidate with quality `quality` (0..1) at distance `distance_m` (m) from the
/// guess, for radius `epsilon_m` (m); 0 at or beyond ε.
pub(crate) fn ugm(quality: f64, distance_m: f64, epsilon_m: f64) -> f64 {
    if distance_m >= epsilon_m || quality <= 0.0 {
        return 0.0;
    }
    (quality * (1.0 - distance_m / epsilon_m)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_paper_formula() {
        assert_eq!(ugm(0.81, 0.0, 0.05), 0.9);
        assert!((ugm(0.8, 0.025, 0.05) - 0.4f64.sqrt()).abs() < 1e-15);
        assert_eq!(ugm(1.0, 0.05, 0.05), 0.0);
        assert_eq!(ugm(1.0, 0.07, 0.05), 0.0);
        assert_eq!(ugm(0.0, 0.01, 0.05), 0.0);
    }
}
