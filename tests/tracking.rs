//! `pinpoint track` and `pinpoint calibrate` end to end, as a user runs them: a simulated
//! deck stream written to a file, the binary run on it, its output and files checked
//! against the simulation's ground truth.

mod common;

use common::{pinpoint, temp_dir};
use std::path::Path;

fn ok(out: &std::process::Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn simulate(out: &Path, extra: &[&str]) {
    let mut args = vec![
        "simulate",
        "--out",
        out.to_str().unwrap(),
        "--noise",
        "1e-4",
    ];
    args.extend_from_slice(extra);
    ok(&pinpoint(&args));
}

/// The solved samples of `track --json` (the closing summary lines have no `tip`).
fn samples(json_lines: &str) -> Vec<serde_json::Value> {
    json_lines
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v.get("status").is_some())
        .collect()
}

fn tips(json_lines: &str) -> Vec<(f64, [f64; 3])> {
    samples(json_lines)
        .into_iter()
        .map(|v| {
            let tip: Vec<f64> = v["tip"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            (v["t_s"].as_f64().unwrap(), [tip[0], tip[1], tip[2]])
        })
        .collect()
}

#[test]
fn track_prints_one_json_line_per_solved_sample_and_exits_at_the_end_of_the_file() {
    let dir = temp_dir("track-json");
    let stream = dir.join("hover.bin");
    simulate(&stream, &["--seconds", "3"]);
    let stdout = ok(&pinpoint(&[
        "track",
        "--input",
        stream.to_str().unwrap(),
        "--json",
    ]));
    let lines = samples(&stdout);
    // A real deck's frames lose ~1.4 % of the turns, and each costs the other station's
    // next sample its partner.
    assert!(lines.len() >= 340, "{} lines for 360 sweeps", lines.len());
    // The closing summary: one line per station, then the counters.
    let summary: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v.get("status").is_none())
        .collect();
    assert_eq!(summary.len(), 3, "{summary:?}");
    for (station, line) in summary[..2].iter().enumerate() {
        let s = &line["station_summary"];
        assert_eq!(s["station"], station);
        assert_eq!(s["sensors_seen"], serde_json::json!([0, 1, 2, 3]));
        // 120 turns a second, round robin over two stations, less the ~1.4 % a real deck's
        // frames lose.
        assert!(
            (s["sweeps_per_s"].as_f64().unwrap() - 59.2).abs() < 1.5,
            "{s}"
        );
        assert!(s["solved_fraction"].as_f64().unwrap() > 0.97, "{s}");
        assert!(s["median_rms_rad"].as_f64().unwrap() < 2e-4, "{s}");
    }
    let totals = &summary[2]["summary"];
    assert_eq!(
        totals["status"]["ok"].as_u64().unwrap() as usize,
        lines.len()
    );
    // The simulated deck sends channel-less first frames and frames without offset.
    let counters = &totals["counters"];
    assert!(
        counters["lh2_frames_channel_from_workspace"]
            .as_u64()
            .unwrap()
            > 700
    );
    assert!(counters["lh2_offsets_derived"].as_u64().unwrap() > 700);
    let mut last_t = 0.0;
    for line in &lines {
        assert_eq!(line["status"], "ok");
        for key in ["position", "tip"] {
            assert_eq!(line[key].as_array().unwrap().len(), 3);
        }
        let q: Vec<f64> = line["quaternion"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!((q.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-9);
        // The motion filter's sample of one station's turn: its four sensors, both planes.
        assert_eq!(line["sensors"], 4);
        assert_eq!(line["stations"], 1);
        assert_eq!(line["angles"], 8);
        assert_eq!(line["rejected"], 0);
        assert!(line["rms_rad"].as_f64().unwrap() < 1e-3);
        assert!(line["tip_sigma_m"].as_f64().unwrap() < 0.05, "{line}");
        let t = line["t_s"].as_f64().unwrap();
        assert!(t > last_t, "pen time increases");
        last_t = t;
    }
    // Once started (a centimetre at first), the filter knows the tip to a millimetre.
    let mut tip_sigmas: Vec<f64> = lines
        .iter()
        .map(|l| l["tip_sigma_m"].as_f64().unwrap())
        .collect();
    tip_sigmas.sort_by(f64::total_cmp);
    assert!(tip_sigmas[tip_sigmas.len() / 2] < 2e-3, "{tip_sigmas:?}");
    // The demo hover keeps the tip 43 mm above the table, within the part's footprint.
    for (_, tip) in tips(&stdout) {
        assert!((tip[2] - 0.043).abs() < 0.005, "{tip:?}");
    }
    // The per-sweep solves for comparison: every angle pair of both stations' latest turns.
    let per_sweep = ok(&pinpoint(&[
        "track",
        "--input",
        stream.to_str().unwrap(),
        "--json",
        "--method",
        "full",
    ]));
    for line in samples(&per_sweep) {
        assert_eq!(line["stations"], 2);
        assert_eq!(line["angle_pairs"], 8);
    }
    // Once the filter has settled (half a second), its tips and the solves' agree within
    // their noise (each solve's tip σ is about 2 mm at 0.1 mrad; measured median 1.7 mm,
    // largest 5.6 mm).
    let (filtered, solved) = (tips(&stdout), tips(&per_sweep));
    let mut differences = Vec::new();
    for (t, a) in filtered.iter().filter(|(t, _)| *t > 0.6) {
        if let Some((_, b)) = solved.iter().find(|(ts, _)| (ts - t).abs() < 0.004) {
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            differences.push(d);
        }
    }
    differences.sort_by(f64::total_cmp);
    assert!(
        differences.len() > 200,
        "{} samples compared",
        differences.len()
    );
    let median = differences[differences.len() / 2];
    let largest = differences[differences.len() - 1];
    assert!(median < 3e-3 && largest < 10e-3, "{median} / {largest} m");
    // Crossing beams for comparison: the same tips as the solves within a few millimetres.
    let crossing = ok(&pinpoint(&[
        "track",
        "--input",
        stream.to_str().unwrap(),
        "--json",
        "--method",
        "crossing-beams",
    ]));
    let (full, cb) = (solved, tips(&crossing));
    let mut matched = 0;
    for ((t1, a), (t2, b)) in full.iter().zip(&cb) {
        if t1 == t2 {
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            assert!(d < 0.01, "{d}");
            matched += 1;
        }
    }
    assert!(matched > 300);
}

#[test]
fn pivot_calibration_writes_the_tip_into_the_profile() {
    let dir = temp_dir("calibrate-pivot");
    let stream = dir.join("pivot.bin");
    simulate(&stream, &["--path", "pivot", "--seconds", "10"]);
    // The profile to calibrate: the deck with no tip yet.
    let bare = dir.join("bare.toml");
    let deck = drivers::PenProfile::lighthouse_deck();
    let mut no_tip = deck.clone();
    no_tip.tip_in_pen = nalgebra::Point3::origin();
    std::fs::write(&bare, no_tip.to_toml()).unwrap();
    let out_profile = dir.join("pen.toml");
    let stdout = ok(&pinpoint(&[
        "calibrate",
        "pivot",
        "--input",
        stream.to_str().unwrap(),
        "--pen",
        bare.to_str().unwrap(),
        "--out",
        out_profile.to_str().unwrap(),
        "--json",
    ]));
    let report: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert!(report["poses_used"].as_u64().unwrap() > 1000);
    let calibrated = drivers::PenProfile::load(&out_profile).unwrap();
    // The simulator pivots the deck about its nominal tip, 100 mm below the board.
    let error = (calibrated.tip_in_pen - deck.tip_in_pen).norm();
    assert!(error < 0.5e-3, "tip error {error} m");
    assert_eq!(calibrated.sensors_in_pen, deck.sensors_in_pen);
    // A pen held still is refused with a reason, and the profile is left alone.
    let still = dir.join("still.bin");
    simulate(
        &still,
        &["--path", "origin", "--still-seconds", "5", "--seconds", "4"],
    );
    let out = pinpoint(&[
        "calibrate",
        "pivot",
        "--input",
        still.to_str().unwrap(),
        "--out",
        out_profile.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("swing"), "{stderr}");
    assert_eq!(drivers::PenProfile::load(&out_profile).unwrap(), calibrated);
}

#[test]
fn stations_calibrated_at_the_origin_track_like_the_true_ones() {
    let dir = temp_dir("calibrate-stations");
    let stream = dir.join("origin.bin");
    simulate(
        &stream,
        &["--path", "origin", "--still-seconds", "3", "--seconds", "8"],
    );
    let yaml = dir.join("stations.yaml");
    let stdout = ok(&pinpoint(&[
        "calibrate",
        "stations",
        "--input",
        stream.to_str().unwrap(),
        "--out",
        yaml.to_str().unwrap(),
        "--still-seconds",
        "3",
        "--json",
    ]));
    let report: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(report["stations"].as_array().unwrap().len(), 2);
    let estimated = drivers::StationSet::load(&yaml).unwrap();
    let truth = drivers::StationSet::demo();
    for (e, t) in estimated.stations.iter().zip(&truth.stations) {
        assert_eq!(e.id, t.id);
        assert_eq!(e.calibration, t.calibration);
        assert!(
            e.tracker_from_station
                .rotation
                .angle_to(&t.tracker_from_station.rotation)
                < 1f64.to_radians()
        );
        assert!(
            (e.tracker_from_station.translation.vector - t.tracker_from_station.translation.vector)
                .norm()
                < 0.05
        );
    }
    // Tracking a hover with the estimated stations gives the tips the true ones give.
    let hover = dir.join("hover.bin");
    simulate(&hover, &["--seconds", "3"]);
    let with = |stations: &str| {
        tips(&ok(&pinpoint(&[
            "track",
            "--input",
            hover.to_str().unwrap(),
            "--json",
            "--stations",
            stations,
        ])))
    };
    let (a, b) = (with("demo"), with(yaml.to_str().unwrap()));
    let mut differences: Vec<f64> = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| x.0 == y.0)
        .map(|((_, p), (_, q))| {
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        })
        .collect();
    differences.sort_by(f64::total_cmp);
    assert!(differences.len() > 300);
    let p95 = differences[differences.len() * 95 / 100];
    assert!(p95 < 1e-3, "p95 tip difference {p95} m");
}

#[test]
fn tracker_robot_registration_recovers_the_transform_and_updates_the_cell() {
    let dir = temp_dir("calibrate-tracker-robot");
    let truth =
        base::frames::pose_from_parts([0.55, -0.02, 0.01], [0.0, 0.0, 0.9998477, 0.0174524]);
    let points = [
        [0.0, 0.0, 0.0],
        [0.2, 0.0, 0.0],
        [0.0, 0.15, 0.0],
        [0.1, 0.1, 0.12],
        [-0.1, 0.05, 0.02],
        [0.05, -0.12, 0.08],
    ];
    let noise = [0.0004, -0.0003, 0.0002, -0.0005, 0.0001, 0.0003];
    let mut csv = String::from("tracker_x,tracker_y,tracker_z,robot_x,robot_y,robot_z\n");
    for (p, n) in points.iter().zip(noise) {
        let r = truth * nalgebra::Point3::from(*p);
        csv.push_str(&format!(
            "{},{},{},{},{},{}\n",
            p[0],
            p[1],
            p[2],
            r.x + n,
            r.y - n,
            r.z + n
        ));
    }
    let pairs = dir.join("pairs.csv");
    std::fs::write(&pairs, csv).unwrap();
    let cell_path = dir.join("cell.toml");
    let demo = pinpoint::cell::Cell::demo();
    let original = format!("# my cell, commented\n{}", demo.to_toml());
    std::fs::write(&cell_path, &original).unwrap();
    let tracker_robot = |extra: &[&str]| {
        let mut args = vec![
            "calibrate",
            "tracker-robot",
            "--pairs",
            pairs.to_str().unwrap(),
            "--cell",
            cell_path.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        pinpoint(&args)
    };
    let stdout = ok(&tracker_robot(&["--json"]));
    let report: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(report["points"].as_array().unwrap().len(), 6);
    assert!(report["rms_m"].as_f64().unwrap() < 1e-3);
    let text = std::fs::read_to_string(&cell_path).unwrap();
    assert!(text.starts_with("# my cell, commented"), "comments kept");
    let cell = pinpoint::cell::Cell::parse(&text, "cell.toml").unwrap();
    let error = (cell.robot_from_tracker.translation.vector - truth.translation.vector).norm();
    assert!(error < 1e-3, "{error}");
    assert!(cell.robot_from_tracker.rotation.angle_to(&truth.rotation) < 0.2f64.to_radians());
    assert_eq!(
        cell.robot_from_camera, demo.robot_from_camera,
        "other fields kept"
    );
    // A fit whose pairs scatter more than --max-rms-mm (here 0.01 mm; the noise is 0.3 mm)
    // is refused too.
    let out = tracker_robot(&["--max-rms-mm", "0.01"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("--max-rms-mm"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_to_string(&cell_path).unwrap(), text);
    // One robot point 5 m off (line 5 of the file): refused, naming the line; the cell is
    // left alone. With --force the fit without it is written, as good as the clean one.
    let mut lines: Vec<String> = std::fs::read_to_string(&pairs)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    let mut fields: Vec<f64> = lines[4].split(',').map(|v| v.parse().unwrap()).collect();
    fields[3] += 5.0;
    lines[4] = fields
        .iter()
        .map(f64::to_string)
        .collect::<Vec<_>>()
        .join(",");
    std::fs::write(&pairs, lines.join("\n") + "\n").unwrap();
    let before = std::fs::read_to_string(&cell_path).unwrap();
    let out = tracker_robot(&[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("line 5 (") && stderr.contains("outlier") && stderr.contains("--force"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_to_string(&cell_path).unwrap(),
        before,
        "cell untouched"
    );
    let forced = tracker_robot(&["--force", "--json"]);
    let report: serde_json::Value = serde_json::from_str(ok(&forced).trim()).unwrap();
    assert_eq!(report["outlier_lines"], serde_json::json!([5]));
    assert!(report["rms_m"].as_f64().unwrap() < 1e-3);
    let cell = pinpoint::cell::Cell::load(&cell_path).unwrap();
    let error = (cell.robot_from_tracker.translation.vector - truth.translation.vector).norm();
    assert!(
        error < 1e-3,
        "forced fit without the outlier: {error} m off"
    );
    let text = std::fs::read_to_string(&cell_path).unwrap();

    // Collinear points are refused, and the cell is left alone.
    std::fs::write(
        &pairs,
        "0,0,0,1,0,0\n0.1,0,0,1.1,0,0\n0.2,0,0,1.2,0,0\n0.3,0,0,1.3,0,0\n",
    )
    .unwrap();
    let out = tracker_robot(&[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("not on one line"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&cell_path).unwrap(), text);
    // A bad number names its line and column.
    std::fs::write(&pairs, "0,0,0,1,0,0\n0.1,0,zero,1.1,0,0\n").unwrap();
    let out = pinpoint(&[
        "calibrate",
        "tracker-robot",
        "--pairs",
        pairs.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("pairs.csv:2: column 3"), "{stderr}");
}

/// `calibrate geometry` refuses what cannot refine stations, and writes nothing then: a
/// single place, and a place where the pen moved (the simulator's default hovering path).
/// (Its accuracy is checked on the real recordings, `real_recordings.rs`, and on exact
/// angles in `drivers::station_bundle`.)
#[test]
fn geometry_calibration_refuses_one_place_and_a_moving_pen() {
    let dir = temp_dir("geometry_refusals");
    let (still, moving) = (dir.join("still.bin"), dir.join("moving.bin"));
    let stations = dir.join("stations.yaml");
    let out = dir.join("refined.yaml");
    simulate(
        &still,
        &[
            "--path",
            "origin",
            "--still-seconds",
            "3",
            "--seconds",
            "3",
            "--stations-out",
            stations.to_str().unwrap(),
        ],
    );
    simulate(&moving, &["--seconds", "3"]);
    let geometry = |places: &[&Path]| {
        let mut args = vec![
            "calibrate",
            "geometry",
            "--stations",
            stations.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        for p in places {
            args.extend_from_slice(&["--place", p.to_str().unwrap()]);
        }
        let result = pinpoint(&args);
        assert_eq!(result.status.code(), Some(1), "{places:?}");
        String::from_utf8_lossy(&result.stderr).into_owned()
    };
    let stderr = geometry(&[&still]);
    assert!(stderr.contains("2 or more places"), "{stderr}");
    let stderr = geometry(&[&still, &moving]);
    assert!(
        stderr.contains("moving.bin") && stderr.contains("it moved"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing is written when refused");
}
