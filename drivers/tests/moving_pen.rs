//! A simulated pen moving fast (up to 3 m/s): every hit of the real-looking simulator sees
//! the pen where it is at that hit's light time, so the two planes of a turn and the two
//! stations see different poses, as on a hand-held pen. The motion filter must follow it
//! within the simulator's noise; the per-sweep solver, which takes a sweep's angles as
//! simultaneous, cannot. Also with one station out of sight for half a second at a time
//! and sensors occluded at random.

use base::frames::Pose;
use drivers::{PenProfile, PenSimulator, PenTracker, SimConfig, SolverConfig, StationSet};
use nalgebra::{Point3, UnitQuaternion, Vector3};
use shm_types::PenStatus;

/// Device time of the first turn (ns).
const START_NS: u64 = 100_000_000;
/// Turns per second over both stations (each LH2 station turns at about 50 Hz).
const TURN_RATE_HZ: f64 = 100.0;
/// Angle noise of the simulated deck (rad): the 6 MHz timing quantum and more.
const NOISE_RAD: f64 = 1e-4;

/// A hand waving the pen through a figure of eight 0.5 m × 0.3 m at `speed_m_s` peak
/// (accelerations up to 35 m/s² at 3 m/s), rocking it by ±25° at 1.3 Hz while it turns
/// about the vertical: the pose at `t_s`. Speed 0 holds the pen still.
fn waving(t_s: f64, speed_m_s: f64, tip_in_pen: &Point3<f64>) -> Pose {
    let tau = core::f64::consts::TAU;
    let (ax, ay): (f64, f64) = (0.25, 0.15);
    // Peak speed of x(t) = ax·sin(ωt), y = ay·sin(2ωt): ω·√(ax² + (2·ay)²) at t = 0.
    let omega = speed_m_s / (ax * ax + 4.0 * ay * ay).sqrt();
    let moving = if speed_m_s > 0.0 { 1.0 } else { 0.0 };
    let tip = Point3::new(
        ax * (omega * t_s).sin(),
        ay * (2.0 * omega * t_s).sin(),
        0.05 + moving * 0.03 * (0.7 * tau * t_s).sin(),
    );
    let rotation =
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), moving * 0.4 * (0.5 * tau * t_s).sin())
            * UnitQuaternion::from_axis_angle(
                &Vector3::x_axis(),
                0.3 + moving * 25f64.to_radians() * (1.3 * tau * t_s).sin(),
            );
    Pose::from_parts((tip.coords - rotation * tip_in_pen.coords).into(), rotation)
}

/// What one run gave.
struct Run {
    /// Tip errors of the `ok` samples after the first half second, against the truth at
    /// each sample's light time (m).
    errors_m: Vec<f64>,
    /// The same samples' errors against the truth 5 ms before their light time (m).
    lagged_errors_m: Vec<f64>,
    /// Samples after the first half second, and of those `ok`.
    samples: usize,
    ok: usize,
}

impl Run {
    fn quantile(errors: &[f64], q: f64) -> f64 {
        let mut e = errors.to_vec();
        e.sort_by(f64::total_cmp);
        e[((e.len() - 1) as f64 * q).round() as usize]
    }

    fn mean(errors: &[f64]) -> f64 {
        errors.iter().sum::<f64>() / errors.len() as f64
    }

    fn ok_share(&self) -> f64 {
        self.ok as f64 / self.samples as f64
    }

    fn report(&self, label: &str) -> (f64, f64) {
        let (mean, p90) = (
            Self::mean(&self.errors_m),
            Self::quantile(&self.errors_m, 0.9),
        );
        eprintln!(
            "{label}: {} of {} ok, tip error mean {:.2} mm, p90 {:.2} mm, max {:.2} mm; against the truth 5 ms earlier {:.2} mm",
            self.ok,
            self.samples,
            mean * 1e3,
            p90 * 1e3,
            Self::quantile(&self.errors_m, 1.0) * 1e3,
            Self::mean(&self.lagged_errors_m) * 1e3,
        );
        (mean, p90)
    }
}

/// How a run is made.
struct Scenario {
    speed_m_s: f64,
    turns: u64,
    /// Probability that a sensor misses a turn.
    occlusion: f64,
    /// Which station is out of sight at `t_s`, if any.
    hidden: fn(f64) -> Option<usize>,
}

/// Tracks the waving pen; the errors of the published poses (`filtered`) or of the
/// per-sweep solves.
fn run(scenario: &Scenario, filtered: bool) -> Run {
    let config = SimConfig {
        angle_noise_rad: NOISE_RAD,
        occlusion: scenario.occlusion,
        seed: 3,
        ..SimConfig::clean(StationSet::demo(), PenProfile::lighthouse_deck())
    };
    let profile = config.profile.clone();
    let stations = config.stations.clone();
    let tip = profile.tip_in_pen;
    let speed = scenario.speed_m_s;
    let truth = |t_ns: u64| waving((t_ns as f64 - START_NS as f64) / 1e9, speed, &tip);
    let mut sim = PenSimulator::new(config);
    let mut tracker = PenTracker::new(profile.clone(), &stations, SolverConfig::default());
    let mut run = Run {
        errors_m: Vec::new(),
        lagged_errors_m: Vec::new(),
        samples: 0,
        ok: 0,
    };
    let mut bytes = Vec::new();
    for i in 0..scenario.turns {
        let t_ns = START_NS + (i as f64 * 1e9 / TURN_RATE_HZ) as u64;
        let t_s = (t_ns - START_NS) as f64 / 1e9;
        for k in 0..stations.stations.len() {
            sim.set_station_hidden(k, (scenario.hidden)(t_s) == Some(k));
        }
        bytes.clear();
        sim.emit_moving(t_ns, &truth, &mut bytes);
        tracker.feed(&bytes, 0, |sample| {
            let s = if filtered {
                &sample.published
            } else {
                &sample.solution
            };
            // The light time of the sample: 24 MHz ticks → ns.
            let light_ns = (s.t_ticks as f64 * 125.0 / 3.0).round() as u64;
            if light_ns < START_NS + 500_000_000 {
                return; // the first half second: the filter starting
            }
            run.samples += 1;
            if s.status != PenStatus::Ok {
                return;
            }
            run.ok += 1;
            let error = |t_ns: u64| (s.tip_in_tracker - truth(t_ns) * tip).norm();
            run.errors_m.push(error(light_ns));
            run.lagged_errors_m.push(error(light_ns - 5_000_000));
        });
    }
    run
}

fn in_sight(_: f64) -> Option<usize> {
    None
}

#[test]
fn a_pen_waved_at_up_to_3_m_s_is_tracked_within_the_noise() {
    let still = Scenario {
        speed_m_s: 0.0,
        turns: 800,
        occlusion: 0.0,
        hidden: in_sight,
    };
    let (noise_mean, _) = run(&still, false).report("at rest, per-sweep solves");
    let (rest_mean, _) = run(&still, true).report("at rest, filter");
    // At rest the filter averages over sweeps: better than one solve's noise.
    assert!(rest_mean <= noise_mean, "{rest_mean} > {noise_mean}");
    for speed in [1.0, 3.0] {
        let waved = Scenario {
            speed_m_s: speed,
            turns: 800,
            occlusion: 0.0,
            hidden: in_sight,
        };
        let solves = run(&waved, false);
        let (solve_mean, _) = solves.report(&format!("{speed} m/s, per-sweep solves"));
        let filtered = run(&waved, true);
        let (mean, p90) = filtered.report(&format!("{speed} m/s, filter"));
        // Measured: at 1 m/s the solves 7.3 mm, the filter 4.8 mm (p90 9.0 mm); at 3 m/s
        // the solves 21.3 mm (a third of them not ok), the filter 5.2 mm (p90 8.2 mm), on
        // every sweep; at rest the solves 2.0 mm, the filter 0.6 mm. Most of it is the orientation of a 30 × 15 mm deck seen from 2.5 m
        // carried to a tip 100 mm away: the deck's own position is known to a millimetre.
        assert!(filtered.ok_share() >= 0.99, "{} ok", filtered.ok_share());
        assert!(mean <= 3.0 * noise_mean, "mean {mean} m");
        assert!(p90 <= 5.5 * noise_mean, "p90 {p90} m");
        let gain = if speed >= 3.0 { 3.0 } else { 1.3 };
        assert!(
            solve_mean >= gain * mean,
            "solves {solve_mean} m, filter {mean} m"
        );
        // No lag: the pose is the pen's at its light time, not 5 ms before.
        let lagged = Run::mean(&filtered.lagged_errors_m);
        if speed >= 3.0 {
            assert!(
                lagged >= 2.0 * mean,
                "{lagged} m 5 ms earlier, {mean} m at the time"
            );
        }
    }
}

/// Station 1 out of sight for half a second in every two.
fn station_one_shaded(t_s: f64) -> Option<usize> {
    (t_s % 2.0 >= 1.5).then_some(1)
}

#[test]
fn one_station_out_of_sight_and_occluded_sensors_still_update_the_pen() {
    let scenario = Scenario {
        speed_m_s: 3.0,
        turns: 800,
        occlusion: 0.1,
        hidden: station_one_shaded,
    };
    let filtered = run(&scenario, true);
    let (mean, p90) = filtered.report("3 m/s, station 1 shaded, 10 % of sensors occluded");
    let solves = run(&scenario, false);
    solves.report("the same, per-sweep solves");
    // Measured: the filter 88 % ok, mean 6.9 mm, p90 9.9 mm; the solves 48 % ok, 22 mm.
    // One station alone places the small deck far less well along its line of sight, and
    // the filter says so (its poses turn `degenerate` beyond 5 cm).
    assert!(filtered.ok_share() >= 0.8, "{} ok", filtered.ok_share());
    assert!(filtered.ok_share() > solves.ok_share() + 0.25);
    assert!(mean <= 10e-3, "mean {mean} m");
    assert!(p90 <= 16e-3, "p90 {p90} m");
    assert!(Run::mean(&solves.errors_m) >= 2.0 * mean);
}
