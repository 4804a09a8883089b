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
