//! What an adversarial user tried, one test per class (issue 20). Data: nothing a user has
//! is lost or overwritten by mistake (an output over one of the command's inputs is
//! refused, every file is written atomically: a full disk leaves the old file and no
//! temporary behind and the error names the file; the service prefix cannot reach the file
//! system; the demo works in a fresh private folder). Runaways: numeric options have
//! ranges, file reads have size limits. Processes: the demo owns its children, one selector
//! per prefix, configurations that cannot work are refused at start and failed commits are
//! answered as failed. Validation and messages. The two-writer library case is in
//! `faults.rs` (it needs the teaching processes).

mod common;

use common::{pinpoint, temp_dir, unique_prefix};
use pinpoint::library::{GraspLibrary, TaughtEntry};
use std::path::Path;
use std::process::{Command, Stdio};

fn entry(i: u64) -> TaughtEntry {
    TaughtEntry {
        id: 0,
        priority: 0,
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
        approach_distance_m: None,
        retreat_distance_m: None,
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
    // The export over the candidate store it reads the part's symmetries from: the one
    // beside the library (`NAME.ppc` beside `NAME.grasps.json`) and one given with
    // `--candidates`. Before, both exited 0 with the store overwritten by JSON.
    let beside_store = dir.join("part.ppc");
    std::fs::copy(common::bundled_store(&dir), &beside_store).unwrap();
    let meta = grasp::CandidateStore::read(&beside_store).unwrap().meta;
    // The library of the store's own part, so that nothing but the check stops the export.
    let beside_library = dir.join("part.grasps.json");
    GraspLibrary::append_locked(&beside_library, meta.object_id, meta.mesh_hash, entry(0)).unwrap();
    let store_bytes = std::fs::read(&beside_store).unwrap();
    let given_store = dir.join("given.ppc");
    std::fs::copy(&beside_store, &given_store).unwrap();
    for (extra, store, option) in [
        (vec![], &beside_store, "the store beside LIBRARY"),
        (
            vec!["--candidates", given_store.to_str().unwrap()],
            &given_store,
            "--candidates",
        ),
    ] {
        let mut args = vec!["grasps", "export", beside_library.to_str().unwrap()];
        args.extend(extra);
        args.extend(["--out", store.to_str().unwrap()]);
        let stderr = failed(&pinpoint(&args));
        assert!(
            stderr.contains("refusing to overwrite an input") && stderr.contains(option),
            "{stderr}"
        );
        assert_eq!(std::fs::read(store).unwrap(), store_bytes, "store intact");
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
        "hardening::a_full_disk_keeps_the_old_file_leaves_no_temporary_and_names_the_file";
    let dir = temp_dir("fulldisk");
    let disk = dir.join("disk");
    std::fs::create_dir_all(&disk).unwrap();
    if !common::mount_small_tmpfs(&disk) {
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

/// Processes whose command line holds `--prefix PREFIX`.
fn processes_with_prefix(prefix: &str) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    entries
        .flatten()
        .filter_map(|e| std::fs::read(e.path().join("cmdline")).ok())
        .map(|c| String::from_utf8_lossy(&c).replace('\0', " "))
        .filter(|c| c.contains(&format!("--prefix {prefix} ")))
        .collect()
}

#[test]
fn sigterm_to_the_demo_stops_its_children_and_leaves_nothing_behind() {
    use std::io::BufRead;
    let prefix = unique_prefix("demoterm");
    let mut demo = common::Proc {
        child: Command::new(common::exe())
            .args(["--prefix", &prefix, "demo", "--seconds", "600", "--json"])
            .env("RUST_LOG", "warn")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    };
    let stderr_lines = std::sync::Arc::new(std::sync::Mutex::new(Vec::<String>::new()));
    let stderr_reader = {
        let lines = stderr_lines.clone();
        let stderr = std::io::BufReader::new(demo.child.stderr.take().unwrap());
        std::thread::spawn(move || {
            for line in stderr.lines().map_while(Result::ok) {
                lines.lock().unwrap().push(line);
            }
        })
    };
    // The watcher (a child) prints previews on the demo's standard output: once one is
    // there, the whole flow runs. The demo first computes its store (slow in a debug build).
    let mut previews = std::io::BufReader::new(demo.child.stdout.take().unwrap()).lines();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(previews.next());
        // Keep reading: a closed pipe would stop the watcher with EPIPE.
        for _ in previews.by_ref() {}
    });
    let started = |lines: &[String]| lines.iter().any(|l| l.contains("services under"));
    common::wait_for_long("the demo computes its store and starts", || {
        started(&stderr_lines.lock().unwrap())
    });
    rx.recv_timeout(common::EVENT_TIMEOUT)
        .expect("the demo's watcher prints a preview")
        .unwrap()
        .unwrap();
    assert!(
        processes_with_prefix(&prefix).len() >= 4,
        "demo, watcher, selector, driver"
    );
    let pid = nix::unistd::Pid::from_raw(demo.pid());
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM).unwrap();
    let status = demo.child.wait().unwrap();
    stderr_reader.join().unwrap();
    let stderr = stderr_lines.lock().unwrap().join("\n");
    assert!(status.success(), "{stderr}");
    let left = processes_with_prefix(&prefix);
    assert!(left.is_empty(), "left running: {left:?}");
    let shm: Vec<_> = std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.contains(&prefix))
                .collect()
        })
        .unwrap_or_default();
    assert!(shm.is_empty(), "shared memory left: {shm:?}");
    let folder = demo_folder(&stderr);
    assert!(!folder.exists(), "{} left behind", folder.display());
}

#[test]
fn a_second_selector_on_a_prefix_is_refused_naming_the_first() {
    let prefix = unique_prefix("twosel");
    let dir = temp_dir("twosel");
    let store = common::bundled_store(&dir);
    let store_arg = store.to_str().unwrap();
    let mut first = common::Proc::start(&prefix, &["select", "--candidates", store_arg]);
    common::wait_for_selector(&prefix);
    let second = |extra: &[&str]| {
        let mut args = vec!["--prefix", &prefix, "select", "--candidates", store_arg];
        args.extend_from_slice(extra);
        Command::new(common::exe()).args(&args).output().unwrap()
    };
    let stderr = failed(&second(&[]));
    assert!(
        stderr.contains("another selector") && stderr.contains(&first.pid().to_string()),
        "{stderr}"
    );
    // A commit before any pen sample is answered at once as refused, with the reason.
    let stderr = failed(
        &Command::new(common::exe())
            .args(["--prefix", &prefix, "commit", "--timeout-ms", "60000"])
            .output()
            .unwrap(),
    );
    assert!(
        stderr.contains("refused the commit: no grasp near the pen yet"),
        "{stderr}"
    );
    // Killed outright, the first leaves no lock behind: a new selector starts.
    first.kill_hard();
    let mut again = common::Proc::start(&prefix, &["select", "--candidates", store_arg]);
    common::wait_for_selector(&prefix);
    assert!(again.is_running());
    again.kill_hard();
    // A cell whose gripper the store has no candidate for is refused at start.
    let cell = dir.join("jaw.toml");
    let text = pinpoint::cell::Cell::demo()
        .to_toml()
        .replace("gripper = \"suction\"", "gripper = \"parallel-jaw\"");
    assert!(text.contains("parallel-jaw"));
    std::fs::write(&cell, text).unwrap();
    let stderr = failed(&second(&["--cell", cell.to_str().unwrap()]));
    assert!(
        stderr.contains("gripper is parallel-jaw") && stderr.contains("suction candidates"),
        "{stderr}"
    );
}

/// Runs `pinpoint ARGS` and returns its exit code and standard error.
fn run(args: &[&str]) -> (Option<i32>, String) {
    let out = pinpoint(args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    (out.status.code(), stderr)
}

#[test]
fn numeric_options_outside_their_range_are_refused_by_the_parser() {
    let mesh = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/test_block.obj");
    let cases: &[&[&str]] = &[
        &["evaluate", "--guesses", "18446744073709551615"],
        &["evaluate", "--guesses", "4294967295"],
        &[
            "precompute",
            "--mesh",
            mesh,
            "--out",
            "y.ppc",
            "--views",
            "4294967295",
        ],
        &[
            "precompute",
            "--mesh",
            mesh,
            "--out",
            "y.ppc",
            "--views",
            "99999",
        ],
        &[
            "precompute",
            "--mesh",
            mesh,
            "--out",
            "y.ppc",
            "--scale",
            "nan",
        ],
        &[
            "precompute",
            "--mesh",
            mesh,
            "--out",
            "y.ppc",
            "--scale",
            "0",
        ],
        &["demo", "--rate", "0"],
        &["demo", "--rate", "nan"],
        &["demo", "--rate=-5"],
        &["demo", "--seconds", "inf"],
        &["simulate", "--out", "x.bin", "--occlusion", "2"],
        &["commit", "--timeout-ms", "0"],
    ];
    for args in cases {
        let (code, stderr) = run(args);
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains("is outside") || stderr.contains("is not a number"),
            "{args:?}: {stderr}"
        );
    }
}

#[test]
fn gripper_names_are_parsed_once_by_the_parser() {
    let mesh = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/test_block.obj");
    let cases: &[(&[&str], &str)] = &[
        (
            &["evaluate", "--gripper", "vacuum"],
            "suction, parallel-jaw, both",
        ),
        (
            &[
                "figure",
                "--mesh",
                mesh,
                "--out",
                "x.png",
                "--gripper",
                "both",
            ],
            "suction, parallel-jaw]",
        ),
        (
            &[
                "precompute",
                "--mesh",
                mesh,
                "--out",
                "y.ppc",
                "--gripper",
                "jaw",
            ],
            "suction, parallel-jaw, both",
        ),
    ];
    for (args, values) in cases {
        let (code, stderr) = run(args);
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains("invalid value") && stderr.contains(values),
            "{args:?}: {stderr}"
        );
    }
}

#[test]
fn file_reads_are_bounded_and_binary_headers_checked_first() {
    let readme = concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md");
    for option in ["--stations", "--pen"] {
        let (code, stderr) = run(&["track", "--input", readme, option, "/dev/zero"]);
        assert_eq!(code, Some(1), "{stderr}");
        assert!(
            stderr.contains("/dev/zero") && stderr.contains("not a regular file"),
            "{option}: {stderr}"
        );
    }
    // A regular file past the limit is refused by its size.
    let dir = temp_dir("bounded");
    let big_stations = dir.join("stations.yaml");
    std::fs::write(&big_stations, vec![b'#'; (1 << 20) + 1]).unwrap();
    let (code, stderr) = run(&[
        "track",
        "--input",
        readme,
        "--stations",
        big_stations.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("more than the 1048576"), "{stderr}");
    // A 3 GB file (sparse) given as a store: refused by its first 8 bytes.
    let dir = temp_dir("bigstore");
    let big = dir.join("big.ppc");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(3 << 30)
        .unwrap();
    let (code, stderr) = run(&["inspect", big.to_str().unwrap()]);
    assert_eq!(code, Some(1));
    assert!(
        stderr.contains("byte 0: not a Pinpoint candidate store"),
        "{stderr}"
    );
}

#[test]
fn implausible_values_are_refused_where_they_are_read() {
    let dir = temp_dir("implausible");
    let readme = concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md");
    // A pen tip 1e300 m away.
    let mut pen = drivers::PenProfile::lighthouse_deck();
    pen.tip_in_pen.z = 1e300;
    let pen_file = dir.join("pen.toml");
    std::fs::write(&pen_file, pen.to_toml()).unwrap();
    let track_refuses = |option: &str, file: &Path, expected: &[&str]| {
        let (code, stderr) = run(&["track", "--input", readme, option, file.to_str().unwrap()]);
        assert_eq!(code, Some(1), "{stderr}");
        assert!(expected.iter().all(|e| stderr.contains(e)), "{stderr}");
    };
    track_refuses("--pen", &pen_file, &["tip_in_pen", "within 1 m"]);
    // A station 1e308 m away.
    let mut stations = drivers::StationSet::demo();
    stations.stations[0]
        .tracker_from_station
        .translation
        .vector
        .x = 1e308;
    let stations_file = dir.join("stations.yaml");
    std::fs::write(&stations_file, stations.to_yaml()).unwrap();
    track_refuses("--stations", &stations_file, &["origin", "100 m"]);
    // A resting pose 1e300 m away.
    let (code, stderr) = run(&[
        "calibrate",
        "stations",
        "--input",
        readme,
        "--out",
        dir.join("s.yaml").to_str().unwrap(),
        "--pose",
        "1e300,0,0",
    ]);
    // Refused by the option's parser, as every out-of-range number is (exit status 2).
    assert_eq!(code, Some(2));
    assert!(
        stderr.contains("--pose") && stderr.contains("from the tracker origin"),
        "{stderr}"
    );
    // A mesh of no size: refused, no store written.
    let flat = dir.join("point.obj");
    std::fs::write(&flat, "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n").unwrap();
    let out = dir.join("point.ppc");
    let (code, stderr) = run(&[
        "precompute",
        "--mesh",
        flat.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1));
    assert!(stderr.contains("mm long"), "{stderr}");
    assert!(!out.exists());
}

#[test]
fn messages_name_what_is_wrong_once_and_safely() {
    let dir = temp_dir("messages");
    let folder = dir.to_str().unwrap();
    // A folder where a file is expected is called a folder.
    let cases: &[&[&str]] = &[
        &["track", "--input", folder],
        &["calibrate", "tracker-robot", "--pairs", folder],
        &["select", "--candidates", folder],
        &["grasps", "list", folder],
    ];
    for args in cases {
        let (code, stderr) = run(args);
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains("is a folder, not a file"),
            "{args:?}: {stderr}"
        );
    }
    // An OS error is printed once.
    let readme = concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md");
    let (_, stderr) = run(&[
        "track",
        "--input",
        readme,
        "--stations",
        "/nonexistent.yaml",
    ]);
    assert_eq!(
        stderr.matches("No such file or directory").count(),
        1,
        "{stderr}"
    );
    // A CSV saved with a byte-order mark reads like one without.
    let pairs = dir.join("bom.csv");
    std::fs::write(
        &pairs,
        "\u{feff}0,0,0,1,0,0\n0.1,0,0,1.1,0,0\n0,0.1,0,1,0.1,0\n0,0,0.1,1,0,0.1\n",
    )
    .unwrap();
    let (code, stderr) = run(&[
        "calibrate",
        "tracker-robot",
        "--pairs",
        pairs.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    // A model name with terminal escapes is printed escaped.
    let mesh = grasp::Mesh::parse_obj(&pinpoint::parts::test_block_obj(), "block", 1.0).unwrap();
    let mut store = pinpoint::offline::compute_store(&mesh, 1, "analytic", 1, false).unwrap();
    store.meta.model_name = "evil\u{1b}[2J".into();
    let path = dir.join("evil.ppc");
    std::fs::write(&path, store.to_bytes()).unwrap();
    let out = pinpoint(&["inspect", path.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        !stdout.contains('\u{1b}') && stdout.contains("evil\\u{1b}[2J"),
        "{stdout}"
    );
}

/// `decode … | head` stops when the pipe closes, long before the stream ends (it once
/// hung, when a reader thread blocked on its full channel was waited for).
#[test]
fn decode_exits_when_its_output_pipe_closes() {
    use std::io::{BufRead, BufReader};
    let dir = common::temp_dir("decode_pipe");
    let stream = dir.join("stream.bin");
    // 30 s of two stations: far more bytes than one read takes, so reading is still
    // going on when the pipe closes.
    let out = pinpoint(&[
        "simulate",
        "--out",
        stream.to_str().unwrap(),
        "--seconds",
        "30",
    ]);
    let bytes = std::fs::metadata(&stream).unwrap().len();
    assert!(bytes > 2 * 256 * 480, "{bytes} bytes");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut child = Command::new(common::exe())
        .args(["decode", "--input", stream.to_str().unwrap(), "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.contains("\"station\""), "{first}");
    // The reader is dropped here: the pipe is closed after one line.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            panic!("decode still running 60 s after its output pipe closed");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    // Ended by SIGPIPE at its first write after the reader went, as every command that
    // writes a result is (`closed_output`).
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(status.signal(), Some(nix::libc::SIGPIPE), "{status}");
}

#[test]
fn a_cell_whose_part_mesh_is_a_device_or_a_fifo_is_refused_at_once() {
    // Before, `/dev/urandom` was read to the 2 GiB data limit and a FIFO blocked `select`
    // in open() for ever. Every file a path names is now looked up first: regular files
    // only (`files::open`).
    let dir = temp_dir("part-mesh-kind");
    let store = common::bundled_store(&dir);
    let fifo = dir.join("mesh.obj");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    for (name, mesh) in [("fifo", fifo.to_str().unwrap()), ("device", "/dev/urandom")] {
        let mut cell = pinpoint::cell::Cell::demo();
        cell.part_mesh = Some(mesh.to_string());
        let cell_path = dir.join(format!("cell-{name}.toml"));
        std::fs::write(&cell_path, cell.to_toml()).unwrap();
        let mut child = Command::new(common::exe())
            .args([
                "--prefix",
                &unique_prefix(&format!("part-mesh-{name}")),
                "select",
                "--candidates",
                store.to_str().unwrap(),
                "--cell",
                cell_path.to_str().unwrap(),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let started = std::time::Instant::now();
        let status = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break status;
            }
            if started.elapsed() > std::time::Duration::from_secs(20) {
                child.kill().ok();
                panic!("{name}: select still running after 20 s");
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        };
        let mut stderr = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
        assert_eq!(status.code(), Some(1), "{name}: {stderr}");
        assert!(
            stderr.contains(mesh) && stderr.contains("not a regular file"),
            "{name}: {stderr}"
        );
    }
}

#[test]
fn a_reader_that_goes_early_ends_a_command_quietly() {
    // `pinpoint grasps list … | head` panicked with "failed printing to stdout" and exit
    // status 101. Every command that writes a result now ends as Unix filters do, by
    // SIGPIPE at the first write after its reader has gone (`closed_output`).
    use std::os::unix::process::ExitStatusExt;
    let dir = temp_dir("broken-pipe");
    let store = common::bundled_store(&dir);
    let library = dir.join("grasps.json");
    for i in 0..3 {
        GraspLibrary::append_locked(&library, 1, 2, entry(i)).unwrap();
    }
    let sim = dir.join("sim.bin");
    assert!(
        pinpoint(&["simulate", "--out", sim.to_str().unwrap(), "--seconds", "1"])
            .status
            .success()
    );
    let commands: [&[&str]; 4] = [
        &["inspect", store.to_str().unwrap()],
        &["grasps", "list", library.to_str().unwrap()],
        &["grasps", "export", library.to_str().unwrap()],
        &["decode", "--input", sim.to_str().unwrap(), "--json"],
    ];
    for args in commands {
        let mut child = Command::new(common::exe())
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // The reader goes before the command writes a byte.
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert_ne!(out.status.code(), Some(101), "{args:?}: {stderr}");
        assert_eq!(
            out.status.signal(),
            Some(nix::libc::SIGPIPE),
            "{args:?}: {:?} {stderr}",
            out.status
        );
    }
}

#[test]
fn a_priority_beyond_its_range_is_refused_and_new_grasps_stay_in_order() {
    // `set-priority … 4294967295` was taken, and every grasp taught after it inherited
    // u32::MAX (one more than the largest, saturated): they all tied, in no order.
    let dir = temp_dir("priority-range");
    let library = dir.join("lib.grasps.json");
    GraspLibrary::append_locked(&library, 1, 2, entry(0)).unwrap();
    let lib = library.to_str().unwrap();
    let out = pinpoint(&["grasps", "set-priority", lib, "0", "4294967295"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("outside [0, 1000000]"), "{stderr}");
    let out = pinpoint(&["grasps", "set-priority", lib, "0", "1000000"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for i in 1..3 {
        GraspLibrary::append_locked(&library, 1, 2, entry(i)).unwrap();
    }
    let priorities: Vec<u32> = GraspLibrary::load(&library)
        .unwrap()
        .grasps
        .iter()
        .map(|g| g.priority)
        .collect();
    assert_eq!(priorities, [1_000_000, 1_000_001, 1_000_002]);
}
