//! The CLI on files: precompute on a written part, clear errors on bad input.

mod common;

use common::{exe, temp_dir};
use std::process::Command;

fn pinpoint(args: &[&str]) -> std::process::Output {
    Command::new(exe())
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .unwrap()
}

#[test]
fn part_then_precompute_writes_a_valid_store() {
    let dir = temp_dir("cli-precompute");
    let obj = dir.join("block.obj");
    let ppc = dir.join("block.ppc");
    assert!(
        pinpoint(&["part", "test-block", "--out", obj.to_str().unwrap()])
            .status
            .success()
    );
    let out = pinpoint(&[
        "precompute",
        "--mesh",
        obj.to_str().unwrap(),
        "--out",
        ppc.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("watertight") && stderr.contains("75.0 × 30.0 × 40.0 mm"),
        "{stderr}"
    );
    let store = grasp::store::CandidateStore::read(&ppc).unwrap();
    assert_eq!(store.meta.object_from_view.len(), 36);
    assert!(store.candidates.len() > 1000);
    // Every candidate lies on the block's surface: within its box, on a face.
    for p in &store.candidates.position {
        assert!(p[0].abs() <= 0.0376 && p[1].abs() <= 0.0151 && p[2] <= 0.0401 && p[2] >= -1e-4);
    }
}

#[test]
fn bad_inputs_get_clear_errors() {
    let dir = temp_dir("cli-errors");
    let bad = dir.join("bad.ppc");
    std::fs::write(&bad, vec![7u8; 300]).unwrap();
    let out = pinpoint(&["select", "--candidates", bad.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("bad.ppc") && stderr.contains("byte 0"),
        "{stderr}"
    );

    let obj = dir.join("broken.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nf 1 2 9\n").unwrap();
    let out = pinpoint(&[
        "precompute",
        "--mesh",
        obj.to_str().unwrap(),
        "--out",
        dir.join("x.ppc").to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("broken.obj:3:"), "{stderr}");

    let out = pinpoint(&[
        "--prefix",
        "pinpoint-test-nobody-listens",
        "commit",
        "--timeout-ms",
        "200",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("no selector"), "{stderr}");
}

#[test]
fn simulate_then_decode_prints_raw_and_corrected_angles() {
    let dir = temp_dir("cli-decode");
    let bin = dir.join("pen.bin");
    let yaml = dir.join("stations.yaml");
    let out = pinpoint(&[
        "simulate",
        "--out",
        bin.to_str().unwrap(),
        "--stations-out",
        yaml.to_str().unwrap(),
        "--seconds",
        "3",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = pinpoint(&[
        "decode",
        "--input",
        bin.to_str().unwrap(),
        "--stations",
        yaml.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let (summary, sweeps) = lines.split_last().unwrap();
    // 360 turns of 4 sensors × 2 planes.
    assert_eq!(sweeps.len(), 360 * 8);
    let stations = drivers::stations::StationSet::load(&yaml).unwrap();
    for pair in sweeps.chunks(2) {
        let (a, b) = (&pair[0], &pair[1]);
        assert_eq!(
            (a["sweep"].as_u64(), b["sweep"].as_u64()),
            (Some(0), Some(1))
        );
        assert_eq!(a["sensor"], b["sensor"]);
        let station = stations
            .by_id(a["station"].as_u64().unwrap() as u8)
            .unwrap();
        let measured = [a["angle"].as_f64().unwrap(), b["angle"].as_f64().unwrap()];
        let ideal = station
            .calibration
            .unwrap()
            .measured_to_ideal(drivers::calibration::Generation::Lh2, measured);
        assert!((a["corrected"].as_f64().unwrap() - ideal[0]).abs() < 1e-12);
        assert!((b["corrected"].as_f64().unwrap() - ideal[1]).abs() < 1e-12);
        assert!(a["t_s"].as_f64().unwrap() > 0.0);
    }
    let c = &summary["counters"];
    assert_eq!(c["frames"], 360 * 8);
    assert_eq!(c["bytes_dropped"], 0);
    assert_eq!(c["sync_frames"], 6);

    // A damaged recording: the decoder resynchronises and says what it dropped.
    let damaged = dir.join("damaged.bin");
    let out = pinpoint(&[
        "simulate",
        "--out",
        damaged.to_str().unwrap(),
        "--seconds",
        "3",
        "--drop-bytes",
        "1e-4",
        "--seed",
        "5",
    ]);
    assert!(out.status.success());
    let out = pinpoint(&["decode", "--input", damaged.to_str().unwrap(), "--json"]);
    let last: serde_json::Value = serde_json::from_str(
        String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .last()
            .unwrap(),
    )
    .unwrap();
    assert!(last["counters"]["resyncs"].as_u64().unwrap() > 0, "{last}");
    assert!(last["counters"]["bytes_dropped"].as_u64().unwrap() > 0);
}

#[test]
fn selector_refuses_a_store_of_another_part() {
    let dir = temp_dir("cli-cell");
    let store = common::bundled_store(&dir);
    let mut cell = pinpoint::cell::Cell::demo();
    cell.object_id = 2;
    let cell_path = dir.join("cell.toml");
    std::fs::write(&cell_path, cell.to_toml()).unwrap();
    let out = pinpoint(&[
        "--prefix",
        "pinpoint-test-refuse-id",
        "select",
        "--candidates",
        store.to_str().unwrap(),
        "--cell",
        cell_path.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("part 1") && stderr.contains("part 2"),
        "{stderr}"
    );
    cell.object_id = 1;
    cell.mesh_hash = Some(0x1234);
    std::fs::write(&cell_path, cell.to_toml()).unwrap();
    let out = pinpoint(&[
        "--prefix",
        "pinpoint-test-refuse-mesh",
        "select",
        "--candidates",
        store.to_str().unwrap(),
        "--cell",
        cell_path.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && stderr.contains("mesh"), "{stderr}");
    std::fs::write(
        &cell_path,
        cell.to_toml()
            .replace("epsilon_m = 0.05", "epsilon_m = 0.0"),
    )
    .unwrap();
    let out = pinpoint(&[
        "select",
        "--candidates",
        store.to_str().unwrap(),
        "--cell",
        cell_path.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("cell.toml") && stderr.contains("epsilon_m"),
        "{stderr}"
    );
}
