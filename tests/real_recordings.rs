//! `pinpoint decode` and `pinpoint track` on the five real Lighthouse-deck recordings of
//! `../shared/data/lighthouse` (bitcraze positioning dataset: LH2, two stations, a
//! Crazyflie resting at five places, motion-capture ground truth). The Crazyflie's own
//! angles and Kalman positions on the same frames are the reference. The data is
//! third-party and never committed: without it these tests print why and return.

mod common;

use common::pinpoint_stdout as run;
use nalgebra::Point3;
use serde_json::Value;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Recordings in the data folder.
const RECORDINGS: usize = 5;

/// The Crazyflie's Kalman jitter per recording (mm), as the dataset's figures give it
/// (`../shared/data/lighthouse/README.md`).
const CRAZYFLIE_JITTER_MM: [f64; RECORDINGS] = [0.27, 0.73, 0.78, 0.88, 0.28];

/// The data folder; `None`, with the skip recorded for `test`, when it is absent.
fn data(test: &str) -> Option<PathBuf> {
    common::lighthouse_data("system-config.yaml", &format!("real_recordings::{test}"))
}

fn recording(data: &Path, k: usize) -> PathBuf {
    data.join(format!("lh2_kalman_jitter_0{k}"))
}

fn json_lines(text: &str) -> Vec<Value> {
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn decode_matches_the_crazyflies_angles_on_every_recording() {
    let Some(data) = data("decode_matches_the_crazyflies_angles_on_every_recording") else {
        return;
    };
    let stations = data.join("system-config.yaml");
    for k in 0..RECORDINGS {
        let dir = recording(&data, k);
        let meta: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("meta.json")).unwrap()).unwrap();
        let t0 = meta["stream_t0_deck_s"].as_f64().unwrap();
        let lines = json_lines(&run(&[
            "decode",
            "--input",
            dir.join("stream.bin").to_str().unwrap(),
            "--stations",
            stations.to_str().unwrap(),
            "--json",
        ]));
        let (summary, angles) = lines.split_last().unwrap();
        // Ours, per (station, sensor, plane), in deck seconds.
        let mut ours: HashMap<(u64, u64, u64), Vec<(f64, f64)>> = HashMap::new();
        for a in angles {
            let key = (
                a["station"].as_u64().unwrap(),
                a["sensor"].as_u64().unwrap(),
                a["sweep"].as_u64().unwrap(),
            );
            ours.entry(key).or_default().push((
                a["t_s"].as_f64().unwrap() + t0,
                a["angle"].as_f64().unwrap(),
            ));
        }
        for v in ours.values_mut() {
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        let theirs = json_lines(&std::fs::read_to_string(dir.join("cf_angles.jsonl")).unwrap());
        let mut errors = Vec::new();
        for c in &theirs {
            let key = (
                c["station"].as_u64().unwrap(),
                c["sensor"].as_u64().unwrap(),
                c["sweep"].as_u64().unwrap(),
            );
            let t = c["t_s"].as_f64().unwrap();
            let Some(list) = ours.get(&key) else { continue };
            let i = list.partition_point(|(ti, _)| *ti < t);
            let nearest = [i.checked_sub(1), Some(i)]
                .into_iter()
                .flatten()
                .filter_map(|j| list.get(j))
                .filter(|(ti, _)| (ti - t).abs() <= 0.025)
                .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()));
            if let Some((_, angle)) = nearest {
                errors.push((angle - c["angle"].as_f64().unwrap()).abs());
            }
        }
        errors.sort_by(f64::total_cmp);
        let coverage = errors.len() as f64 / theirs.len() as f64;
        let (median, p90) = (quantile(&errors, 0.5), quantile(&errors, 0.9));
        eprintln!(
            "recording {k}: {} of {} Crazyflie angles matched ({:.2} %), |Δ| median {median:.2e} p90 {p90:.2e} rad",
            errors.len(),
            theirs.len(),
            100.0 * coverage
        );
        assert!(coverage >= 0.98, "recording {k}: coverage {coverage}");
        assert!(median <= 2e-5, "recording {k}: median {median}");
        assert!(p90 <= 6e-5, "recording {k}: p90 {p90}");
        // The closing list names both stations, seen by all four sensors at ~25–50 Hz.
        let listed = summary["stations"].as_array().unwrap();
        assert_eq!(listed.len(), 2, "{summary}");
        for s in listed {
            assert_eq!(s["sensors_seen"], serde_json::json!([0, 1, 2, 3]));
            let rate = s["sweeps_per_s"].as_f64().unwrap();
            assert!((20.0..=50.2).contains(&rate), "{s}");
            assert_eq!(s["calibration"], "file");
        }
        let c = &summary["counters"];
        assert!(
            c["lh2_frames_channel_from_workspace"].as_u64().unwrap() > 3000,
            "{c}"
        );
        assert!(c["lh2_offsets_derived"].as_u64().unwrap() > 3000, "{c}");
    }
}

/// `mocap.npy`: float64 rows of (time ms, x, y, z m); the mean of the rows with a marker.
fn mocap_mean(path: &Path) -> Point3<f64> {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..6], b"\x93NUMPY");
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
    assert!(
        header.contains("'<f8'") && header.contains("False"),
        "{header}"
    );
    let values: Vec<f64> = bytes[10 + header_len..]
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
        .collect();
    let (mut sum, mut n) = (nalgebra::Vector3::zeros(), 0);
    for row in values.chunks_exact(4) {
        if row[1..].iter().all(|v| v.is_finite()) {
            sum += nalgebra::Vector3::new(row[1], row[2], row[3]);
            n += 1;
        }
    }
    assert!(n > 1000, "{n} motion-capture rows");
    Point3::from(sum / n as f64)
}

fn mean(points: &[Point3<f64>]) -> Point3<f64> {
    let sum = points
        .iter()
        .fold(nalgebra::Vector3::zeros(), |s, p| s + p.coords);
    Point3::from(sum / points.len() as f64)
}

/// RMS of consecutive differences (m), the dataset's jitter.
fn jitter(points: &[Point3<f64>]) -> f64 {
    let sum: f64 = points
        .windows(2)
        .map(|w| (w[1] - w[0]).norm_squared())
        .sum();
    (sum / (points.len() - 1) as f64).sqrt()
}

/// Mean absolute error (m) of the five mean positions after one rigid fit onto the
/// motion-capture means.
fn absolute_error(estimates: &[Point3<f64>], truth: &[Point3<f64>]) -> (f64, Vec<f64>) {
    let fit = drivers::fit_rigid(truth.iter().copied().zip(estimates.iter().copied())).unwrap();
    let errors: Vec<f64> = estimates
        .iter()
        .zip(truth)
        .map(|(e, t)| (fit.a_from_b * e - t).norm())
        .collect();
    (errors.iter().sum::<f64>() / errors.len() as f64, errors)
}

fn position(v: &Value) -> Point3<f64> {
    let p: Vec<f64> = v["position"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    Point3::new(p[0], p[1], p[2])
}

/// What `track` gives on the five recordings with one stations file.
struct Tracked {
    /// Mean position per recording: the motion filter's (the default) and the per-sweep
    /// solves' (`--method full`) (m).
    ours: Vec<Point3<f64>>,
    per_sweep: Vec<Point3<f64>>,
    /// Jitter per recording, the filter's and the solves' (m).
    jitter: Vec<f64>,
    per_sweep_jitter: Vec<f64>,
    /// Sweeps in which the sweep's station saw all four sensors, and of those the filter
    /// published `ok`.
    full: usize,
    solved: usize,
}

/// Runs `track --pen crazyflie` (the filter and the per-sweep solves) on every recording
/// with `stations`.
fn track_all(data: &Path, stations: &Path) -> Tracked {
    let mut t = Tracked {
        ours: vec![],
        per_sweep: vec![],
        jitter: vec![],
        per_sweep_jitter: vec![],
        full: 0,
        solved: 0,
    };
    for k in 0..RECORDINGS {
        let stream = recording(data, k).join("stream.bin");
        let track = |extra: &[&str]| {
            let mut args = vec![
                "track",
                "--input",
                stream.to_str().unwrap(),
                "--stations",
                stations.to_str().unwrap(),
                "--pen",
                "crazyflie",
                "--json",
                "--all",
            ];
            args.extend_from_slice(extra);
            json_lines(&run(&args))
        };
        let filtered = track(&[]);
        let samples: Vec<&Value> = filtered
            .iter()
            .filter(|v| v.get("status").is_some())
            .collect();
        // Sweeps in which the station saw all four sensors, both planes. (At place 2 one
        // sensor never sees station 0's second plane: the Crazyflie, which needs all four,
        // gave station 0 one angle there.)
        let full: Vec<&&Value> = samples.iter().filter(|v| v["sensors_seen"] == 4).collect();
        let solved = full.iter().filter(|v| v["status"] == "ok").count();
        eprintln!(
            "{}, recording {k}: {solved} of {} sweeps with four sensors ok, {} of {} samples ok in all",
            stations.display(),
            full.len(),
            samples.iter().filter(|v| v["status"] == "ok").count(),
            samples.len()
        );
        if full.len() >= 100 {
            assert!(solved as f64 >= 0.95 * full.len() as f64, "recording {k}");
        }
        t.full += full.len();
        t.solved += solved;
        let positions: Vec<Point3<f64>> = samples
            .iter()
            .filter(|v| v["status"] == "ok")
            .map(|v| position(v))
            .collect();
        let solves: Vec<Point3<f64>> = track(&["--method", "full"])
            .iter()
            .filter(|v| v["status"] == "ok")
            .map(position)
            .collect();
        t.jitter.push(jitter(&positions));
        t.per_sweep_jitter.push(jitter(&solves));
        t.ours.push(mean(&positions));
        t.per_sweep.push(mean(&solves));
    }
    assert!(t.full > 3000, "{}", t.full);
    assert!(
        t.solved as f64 >= 0.95 * t.full as f64,
        "{} of {}",
        t.solved,
        t.full
    );
    t
}

/// The mean motion-capture position and the Crazyflie's mean Kalman position (after its
/// first 3 s, which it needs to settle) per recording.
fn references(data: &Path) -> (Vec<Point3<f64>>, Vec<Point3<f64>>) {
    let (mut truth, mut crazyflie) = (vec![], vec![]);
    for k in 0..RECORDINGS {
        let dir = recording(data, k);
        let kalman = json_lines(&std::fs::read_to_string(dir.join("cf_kalman.jsonl")).unwrap());
        let t_first = kalman[0]["t_s"].as_f64().unwrap();
        let settled: Vec<Point3<f64>> = kalman
            .iter()
            .filter(|v| v["t_s"].as_f64().unwrap() > t_first + 3.0)
            .map(position)
            .collect();
        crazyflie.push(mean(&settled));
        truth.push(mocap_mean(&dir.join("mocap.npy")));
    }
    (truth, crazyflie)
}

fn mm(v: &[f64]) -> Vec<String> {
    v.iter().map(|x| format!("{:.2}", x * 1e3)).collect()
}

/// Prints and returns the absolute errors (m) of `t`, the filter's and the per-sweep
/// solves', and checks the filter's jitter on each recording: at most `jitter_factor` times
/// the Crazyflie's.
fn report(
    label: &str,
    t: &Tracked,
    truth: &[Point3<f64>],
    crazyflie: &[Point3<f64>],
    jitter_factor: f64,
) -> (f64, f64, f64) {
    let (error, per_place) = absolute_error(&t.ours, truth);
    let (error_per_sweep, _) = absolute_error(&t.per_sweep, truth);
    let (error_crazyflie, per_place_crazyflie) = absolute_error(crazyflie, truth);
    eprintln!(
        "{label}: absolute error ours {:.2} mm (per-sweep solves {:.2}) per place {:?}; Crazyflie Kalman {:.2} mm per place {:?}",
        error * 1e3,
        error_per_sweep * 1e3,
        mm(&per_place),
        error_crazyflie * 1e3,
        mm(&per_place_crazyflie)
    );
    eprintln!(
        "{label}: jitter ours {:?} mm, per-sweep solves {:?} mm, Crazyflie {CRAZYFLIE_JITTER_MM:?} mm",
        mm(&t.jitter),
        mm(&t.per_sweep_jitter)
    );
    for (k, (jitter, crazyflie_mm)) in t.jitter.iter().zip(CRAZYFLIE_JITTER_MM).enumerate() {
        assert!(
            jitter * 1e3 <= jitter_factor * crazyflie_mm,
            "{label}, recording {k}: jitter {} mm",
            jitter * 1e3
        );
    }
    (error, error_per_sweep, error_crazyflie)
}

#[test]
fn track_matches_motion_capture_on_the_five_recordings() {
    let Some(data) = data("track_matches_motion_capture_on_the_five_recordings") else {
        return;
    };
    let tracked = track_all(&data, &data.join("system-config.yaml"));
    let (truth, crazyflie) = references(&data);
    // The file's stations disagree by up to 16 mm: the filter, taking one station's turn at
    // a time, is pulled between them (measured jitter 0.19 / 2.75 / 0.56 / 1.60 / 1.61 mm,
    // most of it in the first second; 0.08–0.10 mm once refined, the next test).
    let (error, error_per_sweep, _) =
        report("stations file as given", &tracked, &truth, &crazyflie, 10.0);
    // Measured 11.2 mm against the Crazyflie's 10.1 mm (BENCHMARKS.md): the stations
    // file's own inconsistency (rays of the two stations miss each other by up to 16 mm at
    // place 3) bounds both; `calibrate geometry` removes it (the next test).
    assert!(error <= 0.012, "absolute error {error} m");
    assert!(
        error_per_sweep <= 0.012,
        "absolute error of the per-sweep solves {error_per_sweep} m"
    );
}

/// Runs `calibrate geometry` on the recordings `places` into `out`; its JSON summary.
fn calibrate_geometry(data: &Path, places: &[usize], out: &Path) -> Value {
    let streams: Vec<String> = places
        .iter()
        .map(|&k| recording(data, k).join("stream.bin").display().to_string())
        .collect();
    let stations = data.join("system-config.yaml");
    let mut args = vec![
        "calibrate",
        "geometry",
        "--stations",
        stations.to_str().unwrap(),
        "--pen",
        "crazyflie",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ];
    for s in &streams {
        args.extend_from_slice(&["--place", s]);
    }
    serde_json::from_str(&run(&args)).unwrap()
}

/// The stations file's geometry refined from the recordings themselves (no motion capture
/// is used): below the Crazyflie's own Kalman error, also when the recording held out of
/// the refinement is the one that refines it most.
#[test]
fn refined_geometry_beats_the_crazyflies_kalman_error() {
    let Some(data) = data("refined_geometry_beats_the_crazyflies_kalman_error") else {
        return;
    };
    let dir = common::temp_dir("refined_geometry");
    let (truth, crazyflie) = references(&data);
    let all = dir.join("all.yaml");
    let summary = calibrate_geometry(&data, &[0, 1, 2, 3, 4], &all);
    eprintln!("calibrate geometry on all five: {summary}");
    let (before, after) = (
        summary["rms_before_rad"].as_f64().unwrap(),
        summary["rms_after_rad"].as_f64().unwrap(),
    );
    // Measured 713 → 43 µrad.
    assert!(after < 0.1 * before, "{before} → {after} rad");
    let (error, error_per_sweep, error_crazyflie) = report(
        "refined on all five",
        &track_all(&data, &all),
        &truth,
        &crazyflie,
        1.0,
    );
    // Measured 3.1 mm against the Crazyflie's 10.15 mm.
    assert!(error <= error_crazyflie, "{error} m > {error_crazyflie} m");
    assert!(error_per_sweep <= error_crazyflie, "{error_per_sweep} m");
    // Without recording 4 (the largest error of the five leave-one-out refinements, 7.8 mm).
    let four = dir.join("without_4.yaml");
    calibrate_geometry(&data, &[0, 1, 2, 3], &four);
    // Place 04 is the one this refinement did not see, and the stations disagree there:
    // the filter's jitter at 04 is 0.85 mm (the others 0.08–0.11), as with the file as
    // given (BENCHMARKS.md).
    let (error, _, _) = report(
        "refined without recording 4",
        &track_all(&data, &four),
        &truth,
        &crazyflie,
        10.0,
    );
    assert!(error <= error_crazyflie, "{error} m > {error_crazyflie} m");
}
