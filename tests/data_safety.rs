//! Nothing a user has is lost or overwritten by mistake: an output over one of the
//! command's inputs is refused, every file is written atomically (a full disk leaves the old
//! file and no temporary behind, and the error names the file), the service prefix cannot
//! reach the file system, and the demo works in a fresh private folder. The two-writer
//! library case is in `faults.rs` (it needs the teaching processes).

mod common;

use common::{pinpoint, temp_dir, unique_prefix};
use pinpoint::library::{GraspLibrary, TaughtEntry};
use std::path::Path;
use std::process::{Command, Stdio};

fn entry(i: u64) -> TaughtEntry {
    TaughtEntry {
        t_commit_ns: i,
        unix_time_s: 1.0,
        gripper: "suction".into(),
        position_in_object: [0.01, 0.0, 0.04],
        quaternion_object_from_grasp: [1.0, 0.0, 0.0, 0.0],
        position_in_robot: [0.5, 0.0, 0.04],
        quaternion_robot_from_grasp: [0.0, 1.0, 0.0, 0.0],
        width_m: 0.0,
        guess_in_object: [0.0, 0.0, 0.043],
        quality: 0.9,
        distance_m: 0.003,
        ugm: 0.9,
        view: 3,
        pixel_uv: [100.0, 120.0],
    }
}

fn failed(out: &std::process::Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "expected a refusal: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    stderr
}

#[test]
fn an_output_over_an_input_is_refused_and_the_input_kept() {
    let dir = temp_dir("outover");
    let library = dir.join("lib.json");
    GraspLibrary::append_locked(&library, 1, 2, entry(0)).unwrap();
    let original = std::fs::read(&library).unwrap();
    let link = dir.join("link.json");
    std::os::unix::fs::symlink(&library, &link).unwrap();
    for out in [&library, &link] {
        let stderr = failed(&pinpoint(&[
            "grasps",
            "export",
            library.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]));
        assert!(
            stderr.contains("--out") && stderr.contains("refusing to overwrite an input"),
            "{stderr}"
        );
        assert_eq!(std::fs::read(&library).unwrap(), original, "library intact");
    }
    // Two outputs of one command on one path.
    let sim = dir.join("sim.bin");
    let stderr = failed(&pinpoint(&[
        "simulate",
        "--out",
        sim.to_str().unwrap(),
        "--stations-out",
        sim.to_str().unwrap(),
        "--seconds",
        "0.1",
    ]));
    assert!(stderr.contains("--stations-out"), "{stderr}");
    assert!(!sim.exists());
    // The selector's library over its own candidate store.
    let store = common::bundled_store(&dir);
    let store_bytes = std::fs::read(&store).unwrap();
    let stderr = failed(&pinpoint(&[
        "select",
        "--candidates",
        store.to_str().unwrap(),
        "--library",
        store.to_str().unwrap(),
    ]));
    assert!(
        stderr.contains("--library") && stderr.contains("--candidates"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(&store).unwrap(), store_bytes);
    // A library in a folder that does not exist is refused at start, not at the first
    // commit.
    let stderr = failed(&pinpoint(&[
        "select",
        "--candidates",
        store.to_str().unwrap(),
        "--library",
        "/nonexistent-pinpoint/l.json",
    ]));
    assert!(stderr.contains("does not exist"), "{stderr}");
}

#[test]
fn a_prefix_cannot_reach_the_file_system() {
    for prefix in ["../x", "/tmp/abs", "a/b", "", "-x", "a b", "x\u{1b}[31m"] {
        let out = Command::new(common::exe())
            .arg(format!("--prefix={prefix}"))
            .arg("commit")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{prefix:?}: {stderr}");
        assert!(stderr.contains("service prefix"), "{prefix:?}: {stderr}");
    }
}

/// The folder the demo's last line names (`files in DIR`).
fn demo_folder(stderr: &str) -> std::path::PathBuf {
    let line = stderr
        .lines()
        .find(|l| l.contains("files in "))
        .unwrap_or_else(|| panic!("no `files in` line: {stderr}"));
    let rest = &line[line.find("files in ").unwrap() + "files in ".len()..];
    std::path::PathBuf::from(rest.split(" (").next().unwrap().trim())
}

#[test]
fn the_demo_works_in_a_fresh_private_folder_and_follows_no_planted_link() {
    use std::os::unix::fs::PermissionsExt;
    let dir = temp_dir("demo-private");
    let victim = dir.join("victim.txt");
    std::fs::write(&victim, "keep me\n").unwrap();
    // What an attacker could plant where the demo used to write: /tmp/PREFIX/stations.yaml.
    let prefix = unique_prefix("demolink");
    let planted = std::env::temp_dir().join(&prefix);
    std::fs::create_dir_all(&planted).unwrap();
    let _ = std::fs::remove_file(planted.join("stations.yaml"));
    std::os::unix::fs::symlink(&victim, planted.join("stations.yaml")).unwrap();
    let demo = |keep: bool| {
        let mut args = vec!["--prefix", &prefix, "demo", "--seconds", "0.3"];
        if keep {
            args.push("--keep");
        }
        let out = Command::new(common::exe())
            .args(&args)
            .env("RUST_LOG", "warn")
            .stdout(Stdio::null())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{stderr}");
        demo_folder(&stderr)
    };
    let kept = demo(true);
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep me\n");
    assert_ne!(kept, planted);
    let mode = std::fs::metadata(&kept).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o700, "{}", kept.display());
    assert!(kept.join("test_block.ppc").is_file() && kept.join("stations.yaml").is_file());
    std::fs::remove_dir_all(&kept).unwrap();
    let removed = demo(false);
    assert!(!removed.exists(), "{} left behind", removed.display());
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep me\n");
    std::fs::remove_dir_all(&planted).unwrap();
}

/// Files in `folder` whose name marks a temporary write.
fn temporaries(folder: &Path) -> Vec<String> {
    std::fs::read_dir(folder)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect()
}

#[test]
fn a_full_disk_keeps_the_old_file_leaves_no_temporary_and_names_the_file() {
    const TEST: &str =
        "data_safety::a_full_disk_keeps_the_old_file_leaves_no_temporary_and_names_the_file";
    let dir = temp_dir("fulldisk");
    let disk = dir.join("disk");
    std::fs::create_dir_all(&disk).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs"])
        .arg(&disk)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        common::skip::record(TEST, "cannot mount a small tmpfs here (needs root)");
        return;
    }
    let unmount = || {
        let _ = Command::new("umount").arg(&disk).status();
    };
    let sim = disk.join("sim.bin");
    let simulate = |seconds: &str| {
        pinpoint(&[
            "simulate",
            "--out",
            sim.to_str().unwrap(),
            "--seconds",
            seconds,
        ])
    };
    assert!(simulate("0.05").status.success());
    let old = std::fs::read(&sim).unwrap();
    let library = dir.join("lib.json");
    GraspLibrary::append_locked(&library, 1, 2, entry(0)).unwrap();
    let export = disk.join("export.json");
    assert!(pinpoint(&[
        "grasps",
        "export",
        library.to_str().unwrap(),
        "--out",
        export.to_str().unwrap()
    ])
    .status
    .success());
    let old_export = std::fs::read(&export).unwrap();
    // Fill the disk to the last byte.
    let _ = Command::new("dd")
        .args(["if=/dev/zero", "bs=1k", "count=1000"])
        .arg(format!("of={}", disk.join("filler").display()))
        .stderr(Stdio::null())
        .status();
    let stderr = failed(&simulate("2"));
    assert!(
        stderr.contains("sim.bin") && stderr.contains("No space left"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read(&sim).unwrap(),
        old,
        "the old recording is intact"
    );
    for _ in 0..3 {
        GraspLibrary::append_locked(&library, 1, 2, entry(1)).unwrap();
    }
    let stderr = failed(&pinpoint(&[
        "grasps",
        "export",
        library.to_str().unwrap(),
        "--out",
        export.to_str().unwrap(),
    ]));
    assert!(stderr.contains("export.json"), "{stderr}");
    assert_eq!(
        std::fs::read(&export).unwrap(),
        old_export,
        "the old export is intact"
    );
    // A store and exported views: refused with the file named, nothing left half-written.
    let mesh = common::part_obj(&dir, "test-block");
    let stderr = failed(&pinpoint(&[
        "precompute",
        "--mesh",
        mesh.to_str().unwrap(),
        "--model",
        "analytic",
        "--views",
        "3",
        "--out",
        disk.join("block.ppc").to_str().unwrap(),
    ]));
    assert!(stderr.contains("block.ppc"), "{stderr}");
    let views = disk.join("views");
    std::fs::create_dir_all(&views).ok();
    let stderr = failed(&pinpoint(&[
        "precompute",
        "--mesh",
        mesh.to_str().unwrap(),
        "--model",
        "analytic",
        "--views",
        "3",
        "--out",
        dir.join("block.ppc").to_str().unwrap(),
        "--export-views",
        views.to_str().unwrap(),
    ]));
    assert!(stderr.contains("view_00_depth"), "{stderr}");
    let mut left = temporaries(&disk);
    if views.is_dir() {
        left.extend(temporaries(&views));
        let empty: Vec<_> = std::fs::read_dir(&views)
            .unwrap()
            .flatten()
            .filter(|e| e.metadata().is_ok_and(|m| m.len() == 0))
            .map(|e| e.file_name())
            .collect();
        assert!(empty.is_empty(), "0-byte files left: {empty:?}");
    }
    assert!(left.is_empty(), "temporary files left: {left:?}");
    assert!(!disk.join("block.ppc").exists());
    unmount();
}
