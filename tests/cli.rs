//! The CLI on files: precompute on a written part, clear errors on bad input.

mod common;

use common::{part_obj, pinpoint, temp_dir};
use std::path::Path;
use std::process::Command;

/// Runs `pinpoint precompute --mesh OBJ [EXTRA…] --out PPC`.
fn precompute(obj: &Path, extra: &[&str], ppc: &Path) -> std::process::Output {
    let mut args = vec!["precompute", "--mesh", obj.to_str().unwrap()];
    args.extend_from_slice(extra);
    args.extend(["--out", ppc.to_str().unwrap()]);
    pinpoint(&args)
}

#[test]
fn precompute_warns_when_no_candidate_of_a_gripper_is_worth_teaching() {
    // No 10 mm cup seals anywhere on the shaft with flats (EVALUATION.md): the store is
    // still written, and the user is told before teaching.
    let dir = temp_dir("cli-weak-gripper");
    let obj = part_obj(&dir, "shaft-with-flats");
    let ppc = dir.join("shaft.ppc");
    let out = precompute(&obj, &["--gripper", "both"], &ppc);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning: no suction candidate is rated 0.5 or more (best Q 0.000 of")
            && stderr.contains("the 10.0 mm cup seals or holds almost nowhere"),
        "{stderr}"
    );
    // It says why: the analytic check fails every candidate on the seal, first on a lip
    // vertex that misses the part (EVALUATION.md), and none on the light shaft's weight.
    assert!(
        stderr.contains("; the analytic check: seal: gap ") && stderr.contains(", 0 hold): "),
        "{stderr}"
    );
    assert!(!stderr.contains("weight:"), "{stderr}");
    // The parallel jaw holds the shaft across its flats: no warning for it.
    assert!(!stderr.contains("no parallel-jaw candidate"), "{stderr}");
    let store = grasp::CandidateStore::read(&ppc).unwrap();
    let (jaw_count, jaw_best) = store
        .candidates
        .best_quality(shm_types::Gripper::ParallelJaw);
    assert!(jaw_count > 0 && jaw_best.unwrap() >= 0.5, "{jaw_best:?}");
}

#[test]
fn part_then_precompute_writes_a_valid_store() {
    let dir = temp_dir("cli-precompute");
    let obj = part_obj(&dir, "test-block");
    let ppc = dir.join("block.ppc");
    let out = precompute(&obj, &[], &ppc);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("watertight") && stderr.contains("75.0 × 30.0 × 40.0 mm"),
        "{stderr}"
    );
    // The cup seals on the block's faces: no warning.
    assert!(!stderr.contains("warning: no suction"), "{stderr}");
    let store = grasp::CandidateStore::read(&ppc).unwrap();
    assert_eq!(store.meta.object_from_view.len(), 36);
    assert!(store.candidates.len() > 1000);
    // Every candidate lies on the block's surface: within its box, on a face.
    for p in &store.candidates.position {
        assert!(p[0].abs() <= 0.0376 && p[1].abs() <= 0.0151 && p[2] <= 0.0401 && p[2] >= -1e-4);
    }
    // Aluminium by default: 78.4 cm³ of it weigh 0.212 kg.
    assert_eq!(store.meta.density_kg_m3, 2700.0);
    assert!(stderr.contains("part 0.212 kg at 2700 kg/m³"), "{stderr}");

    // The same block in steel: the same candidates, none rated higher, more than a tenth
    // lower (617 of 4 296 when written; the cups far from the centre of mass).
    let steel_ppc = dir.join("steel.ppc");
    let out = precompute(&obj, &["--density", "7850"], &steel_ppc);
    assert!(out.status.success());
    let steel = grasp::CandidateStore::read(&steel_ppc).unwrap();
    assert_eq!(steel.meta.density_kg_m3, 7850.0);
    assert_eq!(steel.candidates.position, store.candidates.position);
    let (light, heavy) = (&store.candidates.quality, &steel.candidates.quality);
    assert!(light.iter().zip(heavy).all(|(l, h)| h <= l));
    let lower = light.iter().zip(heavy).filter(|(l, h)| h < l).count();
    assert!(lower * 10 > light.len(), "{lower} of {} lower", light.len());
    let inspect = pinpoint(&["inspect", steel_ppc.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(text.contains("part of 7850 kg/m³"), "{text}");

    let out = pinpoint(&[
        "precompute",
        "--mesh",
        obj.to_str().unwrap(),
        "--density=-3",
        "--out",
        steel_ppc.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("--density") && stderr.contains("not a density in kg/m³"),
        "{stderr}"
    );

    // An open mesh (one triangle removed) still precomputes, with a warning that its mass
    // is approximate.
    let text = std::fs::read_to_string(&obj).unwrap();
    let last_face = text.rfind("\nf ").unwrap();
    let open = dir.join("open.obj");
    std::fs::write(&open, &text[..last_face + 1]).unwrap();
    let out = pinpoint(&[
        "precompute",
        "--mesh",
        open.to_str().unwrap(),
        "--views",
        "3",
        "--out",
        dir.join("open.ppc").to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("NOT watertight") && stderr.contains("the mesh is open, so its volume"),
        "{stderr}"
    );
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

    // Grippers are one enumerated option: a figure is of one gripper, not of `both`, and
    // an unknown name is refused with the list (exit status 2, nothing written).
    let figure = dir.join("figure.png");
    for (name, choices) in [
        ("both", "[possible values: suction, parallel-jaw]"),
        ("laser", "[possible values: suction, parallel-jaw]"),
    ] {
        let out = pinpoint(&[
            "figure",
            "--mesh",
            obj.to_str().unwrap(),
            "--gripper",
            name,
            "--out",
            figure.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.contains("--gripper") && stderr.contains(choices),
            "{stderr}"
        );
        assert!(!figure.exists());
    }
    let part = dir.join("part.obj");
    let out = pinpoint(&["part", "bolt", "--out", part.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("[possible values: test-block, l-bracket,") && !part.exists(),
        "{stderr}"
    );
    let out = pinpoint(&["evaluate", "--gripper", "laser"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("[possible values: suction, parallel-jaw, both]"),
        "{stderr}"
    );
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
    // 360 turns of 4 sensors × 2 planes; a real deck's frames lose the few blocks in which
    // no frame carries a channel (0.19³ of them).
    assert!(sweeps.len() >= 360 * 8 * 97 / 100, "{}", sweeps.len());
    assert_eq!(sweeps.len() % 8, 0);
    // The corrected angles against the simulation's truth: the ideal plane angles of each
    // sensor where the pen was at that hit's own light time (`t_light_s`; the simulator
    // starts the demo hover at 0.1 s of deck time, and angles each hit where the pen is
    // when that plane's light reaches it).
    let stations = drivers::StationSet::load(&yaml).unwrap();
    let profile = drivers::PenProfile::lighthouse_deck();
    let hover = pinpoint::pen_player::demo_path(&pinpoint::cell::Cell::demo(), false);
    let (mut corrected_errors, mut raw_errors) = (Vec::new(), Vec::new());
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
        let sensor = a["sensor"].as_u64().unwrap() as usize;
        // The second plane lights the sensor after the first, and the turn ends with it.
        let (t_a, t_b) = (
            a["t_light_s"].as_f64().unwrap(),
            b["t_light_s"].as_f64().unwrap(),
        );
        assert!(
            t_a < t_b && t_b <= a["t_s"].as_f64().unwrap() + 1e-6,
            "{a} {b}"
        );
        for (k, (line, t_light)) in [(a, t_a), (b, t_b)].into_iter().enumerate() {
            let pose = hover.tracker_from_pen(t_light - 0.1, &profile.tip_in_pen);
            let p = station
                .tracker_from_station
                .inverse_transform_point(&(pose * profile.sensors_in_pen[sensor]));
            let ideal = drivers::ideal_plane_angles([p.x, p.y, p.z]).unwrap();
            let ideal = if k == 0 { ideal.0 } else { ideal.1 };
            corrected_errors.push((line["corrected"].as_f64().unwrap() - ideal).abs());
            raw_errors.push((line["angle"].as_f64().unwrap() - ideal).abs());
        }
    }
    // The raw angles are the calibrated model's, far from the ideal ones.
    raw_errors.sort_by(f64::total_cmp);
    assert!(
        raw_errors[raw_errors.len() / 2] > 1e-3,
        "{}",
        raw_errors[raw_errors.len() / 2]
    );
    // Within about one 6 MHz offset tick (5.2e-5 rad; derived offsets are up to one off).
    corrected_errors.sort_by(f64::total_cmp);
    let worst = corrected_errors[corrected_errors.len() - 1];
    let median = corrected_errors[corrected_errors.len() / 2];
    assert!(
        median < 3e-5 && worst < 6e-5,
        "median {median}, worst {worst}"
    );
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
    assert!(
        last["counters"]["realignments"].as_u64().unwrap() > 0,
        "{last}"
    );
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

#[test]
fn a_gripper_file_rates_the_candidates_is_recorded_and_a_cell_of_another_gripper_refuses_them() {
    let dir = temp_dir("cli-gripper");
    let mesh = dir.join("block.obj");
    std::fs::write(&mesh, pinpoint::parts::test_block_obj()).unwrap();
    // A cup twice as wide as the built-in one finds fewer faces it seals on.
    let gripper = dir.join("wide_cup.toml");
    std::fs::write(
        &gripper,
        "[suction]\ncup_radius_m = 0.02\nvacuum_pa = 70000\n",
    )
    .unwrap();
    let precompute = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "precompute",
            "--mesh",
            mesh.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--views",
            "6",
        ];
        args.extend_from_slice(extra);
        let result = pinpoint(&args);
        assert!(
            result.status.success(),
            "{}",
            String::from_utf8_lossy(&result.stderr)
        );
    };
    let built_in = dir.join("built_in.ppc");
    let wide = dir.join("wide.ppc");
    precompute(&built_in, &[]);
    precompute(&wide, &["--gripper-config", gripper.to_str().unwrap()]);
    let stores: Vec<grasp::CandidateStore> = [&built_in, &wide]
        .iter()
        .map(|p| grasp::CandidateStore::read(p).unwrap())
        .collect();
    assert_eq!(stores[0].meta.gripper, grasp::GripperModel::default());
    assert_eq!(stores[1].meta.gripper.cup.radius_m, 0.02);
    assert_eq!(stores[1].meta.gripper.cup.vacuum_pa, 70_000.0);
    let sealing =
        |s: &grasp::CandidateStore| s.candidates.quality.iter().filter(|q| **q > 0.5).count();
    assert!(
        sealing(&stores[1]) < sealing(&stores[0]),
        "{} vs {}",
        sealing(&stores[1]),
        sealing(&stores[0])
    );
    let out = pinpoint(&["inspect", wide.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success()
            && stdout.contains(&format!("gripper {:016x}", stores[1].meta.gripper.hash()))
            && stdout.contains("cup radius 20.0 mm, vacuum 70 kPa"),
        "{stdout}"
    );
    // The demo cell has the built-in gripper: the wide cup's store is refused by name.
    let out = pinpoint(&[
        "--prefix",
        "pinpoint-test-refuse-gripper",
        "select",
        "--candidates",
        wide.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && stderr.contains("wide.ppc")
            && stderr.contains("another gripper")
            && stderr.contains("cup radius 20.0 mm"),
        "{stderr}"
    );
    // A typo in the gripper file is an error naming the file and the key.
    std::fs::write(&gripper, "[suction]\ncup_radios_m = 0.02\n").unwrap();
    let out = pinpoint(&[
        "precompute",
        "--mesh",
        mesh.to_str().unwrap(),
        "--out",
        dir.join("typo.ppc").to_str().unwrap(),
        "--gripper-config",
        gripper.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && stderr.contains("wide_cup.toml")
            && stderr.contains("cup_radios_m"),
        "{stderr}"
    );
    assert!(!dir.join("typo.ppc").exists());
}

#[test]
fn precompute_reads_stl_exports_views_and_inspect_validates_the_store() {
    let dir = temp_dir("cli-precompute-stl");
    let mesh = grasp::Mesh::parse_obj(&pinpoint::parts::test_block_obj(), "block", 1.0).unwrap();
    // A binary STL in millimetres.
    let mut stl = vec![0u8; 80];
    stl.extend_from_slice(&(mesh.triangles.len() as u32).to_le_bytes());
    for t in &mesh.triangles {
        stl.extend_from_slice(&[0u8; 12]);
        for &i in t {
            for v in mesh.vertices[i as usize] {
                stl.extend_from_slice(&((v * 1000.0) as f32).to_le_bytes());
            }
        }
        stl.extend_from_slice(&[0, 0]);
    }
    let path = dir.join("block_mm.stl");
    std::fs::write(&path, &stl).unwrap();
    let ppc = dir.join("block.ppc");
    let views = dir.join("views");
    let npy = dir.join("npy");
    let out = pinpoint(&[
        "precompute",
        "--mesh",
        path.to_str().unwrap(),
        "--scale",
        "0.001",
        "--views",
        "6",
        "--out",
        ppc.to_str().unwrap(),
        "--export-views",
        views.to_str().unwrap(),
        "--npy",
        npy.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("75.0 × 30.0 × 40.0 mm") && stderr.contains("watertight"),
        "{stderr}"
    );
    let store = grasp::CandidateStore::read(&ppc).unwrap();
    assert_eq!(store.meta.object_from_view.len(), 6);
    // `--symmetry auto` (the default) found and reported the test block's one symmetry, the
    // mirror across its extrusion's middle plane, and stored it.
    assert!(
        stderr.contains("symmetry: mirror plane normal to [0.000 1.000 0.000]")
            && stderr.contains("symmetry: 1 symmetric copies"),
        "{stderr}"
    );
    assert_eq!(store.meta.symmetries.len(), 1);
    assert!(store.meta.symmetries[0].is_mirror());
    // A symmetry the part does not have is refused by name.
    let refused = pinpoint(&[
        "precompute",
        "--mesh",
        path.to_str().unwrap(),
        "--scale",
        "0.001",
        "--views",
        "3",
        "--symmetry",
        "z:2",
        "--out",
        dir.join("z2.ppc").to_str().unwrap(),
    ]);
    let refusal = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && refusal.contains("`z:2` is not a symmetry of the mesh"),
        "{refusal}"
    );
    assert!(!dir.join("z2.ppc").exists());
    // Exported views: 16-bit PNG and .npy of every view; the .npy depth of the image centre
    // is the camera's distance to the part's top (0.55 m ring: ≈ 0.53 m).
    for k in 0..6 {
        assert!(views.join(format!("view_{k:02}_depth.png")).is_file());
    }
    let depth = grasp::DepthImage::read_npy(&views.join("view_00_depth.npy")).unwrap();
    assert_eq!((depth.width, depth.height), (516, 386));
    let centre = depth.at(258, 193);
    assert!((0.50..0.56).contains(&centre), "{centre}");
    let quality = grasp::read_npy(&npy.join("quality.npy")).unwrap();
    assert_eq!(quality.shape, vec![store.candidates.len()]);
    let position = grasp::read_npy(&npy.join("position.npy")).unwrap();
    assert_eq!(position.shape, vec![store.candidates.len(), 3]);
    // Without --scale the millimetre file is flagged.
    let out = pinpoint(&[
        "precompute",
        "--mesh",
        path.to_str().unwrap(),
        "--views",
        "3",
        "--out",
        dir.join("x.ppc").to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--scale 0.001"));
    // inspect: valid store summarised; a damaged one refused with its byte offset.
    let out = pinpoint(&["inspect", ppc.to_str().unwrap(), "--json"]);
    assert!(out.status.success());
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        summary["candidates"].as_u64().unwrap() as usize,
        store.candidates.len()
    );
    assert_eq!(summary["views"], 6);
    assert_eq!(
        summary["symmetries"],
        serde_json::json!({"count": 1, "mirrors": 1})
    );
    let mut bytes = std::fs::read(&ppc).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0x40;
    std::fs::write(dir.join("bad.ppc"), &bytes).unwrap();
    let out = pinpoint(&["inspect", dir.join("bad.ppc").to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.ppc"));
}

#[test]
fn precompute_with_a_converted_fc_gqcnn_rates_the_block() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let model_dir = root.join("../shared/data/dexnet4/FC-GQCNN-4.0-SUCTION");
    if !model_dir.is_dir() {
        common::skip::record(
            "cli::precompute_with_a_converted_fc_gqcnn_rates_the_block",
            &format!(
                "{} is absent (a fresh clone has no ../shared/data)",
                model_dir.display()
            ),
        );
        return;
    }
    let python = Command::new("python3")
        .args(["-c", "import numpy, onnx"])
        .output();
    assert!(
        python.is_ok_and(|o| o.status.success()),
        "{} is here but python3 cannot import numpy and onnx: pip install -r tools/requirements.txt",
        model_dir.display()
    );
    let dir = temp_dir("cli-precompute-model");
    let onnx = dir.join("suction.onnx");
    assert!(Command::new("python3")
        .arg(root.join("tools/dexnet_to_onnx.py"))
        .arg(&model_dir)
        .arg(&onnx)
        .status()
        .unwrap()
        .success());
    let obj = part_obj(&dir, "test-block");
    // Precompute of the block on 6 views rated by the converted model, into `out`.
    let precompute = |out: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "precompute",
            "--mesh",
            obj.to_str().unwrap(),
            "--model",
            onnx.to_str().unwrap(),
            "--views",
            "6",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        pinpoint(&args)
    };
    let ppc = dir.join("block.ppc");
    let out = precompute(&ppc, &["--check-samples", "0"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let store = grasp::CandidateStore::read(&ppc).unwrap();
    // The network's own Q (`--check-samples 0`); by default the mesh checks it and the
    // store says so.
    assert_eq!(store.meta.model_name, "suction");
    assert_ne!(store.meta.model_hash, 0);
    let n = store.candidates.len();
    assert!(n > 300, "{n} candidates");
    // Seen from nearly above (the first ring, 5° from vertical: views 0 and 1), the network
    // likes the block's broad flat top more than the faces it sees obliquely.
    let mean = |top: bool| {
        let q: Vec<f32> = (0..n)
            .filter(|&i| store.candidates.view[i] < 2)
            .filter(|&i| (store.candidates.approach[i][2] < -0.9) == top)
            .map(|i| store.candidates.quality[i])
            .collect();
        q.iter().sum::<f32>() / q.len().max(1) as f32
    };
    let (top, sides) = (mean(true), mean(false));
    eprintln!("mean network quality: top faces {top:.3}, other faces {sides:.3}");
    assert!(top > sides, "top {top} vs sides {sides}");
    let checked = dir.join("checked.ppc");
    let out = precompute(&checked, &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("the mesh checked"), "{stderr}");
    let checked = grasp::CandidateStore::read(&checked).unwrap();
    assert_eq!(checked.meta.model_name, "suction+check");
    // A parallel-jaw model is refused for suction.
    let pj = dir.join("pj.onnx");
    assert!(Command::new("python3")
        .arg(root.join("tools/dexnet_to_onnx.py"))
        .arg(root.join("../shared/data/dexnet4/FC-GQCNN-4.0-PJ"))
        .arg(&pj)
        .status()
        .unwrap()
        .success());
    let out = pinpoint(&[
        "precompute",
        "--mesh",
        obj.to_str().unwrap(),
        "--model",
        pj.to_str().unwrap(),
        "--views",
        "3",
        "--out",
        dir.join("pj.ppc").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("parallel-jaw"));
    // With --gripper parallel-jaw it rates 16 angles at each gripper depth. The block is
    // 30 mm deep and 75 mm long and the gripper opens 50 mm, so the only grasps that can
    // work close across y: the network's ten best all do, and the jaws meet the faces.
    let pj_ppc = dir.join("pj.ppc");
    let out = pinpoint(&[
        "precompute",
        "--mesh",
        obj.to_str().unwrap(),
        "--model",
        pj.to_str().unwrap(),
        "--gripper",
        "parallel-jaw",
        "--views",
        "3",
        "--depth-bins",
        "4",
        "--out",
        pj_ppc.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let store = grasp::CandidateStore::read(&pj_ppc).unwrap();
    let c = &store.candidates;
    assert_eq!(store.meta.model_name, "pj");
    assert!(c
        .gripper
        .iter()
        .all(|g| *g == shm_types::Gripper::ParallelJaw));
    let mut order: Vec<usize> = (0..c.len()).collect();
    order.sort_by(|&a, &b| c.quality[b].total_cmp(&c.quality[a]));
    for &i in &order[..10] {
        assert!(
            c.axis[i][1].abs() > 0.9,
            "axis {:?} q {}",
            c.axis[i],
            c.quality[i]
        );
        assert!((0.029..0.033).contains(&c.width[i]), "width {}", c.width[i]);
    }
}

/// `pinpoint evaluate --json` of `obj` with the analytic quality, `guesses` guesses and
/// `extra` arguments; panics, printing stderr, when it fails.
fn evaluate_json(obj: &Path, guesses: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "evaluate",
        "--mesh",
        obj.to_str().unwrap(),
        "--guesses",
        guesses,
        "--model",
        "analytic",
        "--json",
    ];
    args.extend_from_slice(extra);
    let out = pinpoint(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn evaluate_prints_the_table_as_json() {
    let dir = temp_dir("cli-evaluate");
    let obj = part_obj(&dir, "l-bracket");
    let v = evaluate_json(&obj, "30", &[]);
    assert_eq!(v["parts"].as_array().unwrap().len(), 1);
    assert_eq!(v["density_kg_m3"], 2700.0, "the default part is aluminium");
    let overall = &v["overall"];
    assert_eq!(overall["guesses"], 30);
    let d_raw = overall["distance_m"]["raw"]["mean"].as_f64().unwrap();
    let d_ugm = overall["distance_m"]["ugm"]["mean"].as_f64().unwrap();
    assert!(d_ugm < d_raw, "{d_ugm} vs {d_raw}");
    assert!(
        overall["mann_whitney"]["distance"]["p_value"]
            .as_f64()
            .unwrap()
            < 0.05
    );
    let out = pinpoint(&[
        "part",
        "flange",
        "--out",
        dir.join("x.obj").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("l-bracket"));
}

#[test]
fn evaluate_counts_the_choices_the_tool_cannot_reach_and_can_avoid_them() {
    // The hex bar stands 60 mm tall: its best analytic grasps lie on its side faces, so
    // low that the tool, approaching them horizontally, would put its wrist below the
    // table. The selector refuses those; `evaluate` counts them, and with `--tool-check`
    // chooses as the selector does.
    let dir = temp_dir("cli-evaluate-reach");
    let obj = part_obj(&dir, "hex-bar");
    let every = evaluate_json(&obj, "20", &["--density", "1050"]);
    assert_eq!(every["tool_check"], false);
    let overall = &every["overall"];
    assert_eq!(overall["blocked"]["raw"], 20, "{overall}");
    let reachable = overall["reachable_candidates"].as_u64().unwrap();
    let candidates = overall["candidates"].as_u64().unwrap();
    assert!(
        0 < reachable && reachable < candidates,
        "{reachable} of {candidates}"
    );
    let checked = evaluate_json(&obj, "20", &["--density", "1050", "--tool-check"]);
    assert_eq!(checked["tool_check"], true);
    let overall = &checked["overall"];
    assert_eq!(overall["blocked"]["raw"], 0, "{overall}");
    assert_eq!(overall["blocked"]["ugm"], 0, "{overall}");
    assert_eq!(overall["reachable_candidates"].as_u64(), Some(reachable));
    assert!(overall["success"]["raw"]["mean"].as_f64().unwrap() >= 0.5);
}

#[test]
fn evaluate_names_why_the_chosen_grasps_fail() {
    // No 10 mm cup seals anywhere on the shaft with flats: every raw choice fails, and
    // the JSON says which check of the seal each fails first.
    let dir = temp_dir("cli-evaluate-failures");
    let obj = part_obj(&dir, "shaft-with-flats");
    let v = evaluate_json(&obj, "20", &[]);
    let overall = &v["overall"];
    assert!(overall["success"]["raw"]["mean"].as_f64().unwrap() < 0.5);
    let rows = overall["failures"]["raw"].as_array().unwrap();
    let count = |row: &serde_json::Value| row["count"].as_u64().unwrap();
    assert_eq!(rows.iter().map(count).sum::<u64>(), 20, "{rows:?}");
    for row in rows {
        let why = row["why"].as_str().unwrap();
        assert!(
            why.starts_with("seal: ") || why == "pose error",
            "{why}: the shaft is light, so no cup that seals fails by its weight"
        );
    }
    assert!(rows.windows(2).all(|w| count(&w[0]) >= count(&w[1])));
    let ugm_failing: u64 = overall["failures"]["ugm"]
        .as_array()
        .unwrap()
        .iter()
        .map(count)
        .sum();
    assert!(ugm_failing <= overall["ugm_found"].as_u64().unwrap());
}

#[test]
fn precompute_both_grippers_then_inspect_and_evaluate_parallel_jaw() {
    let dir = temp_dir("cli-parallel-jaw");
    let obj = part_obj(&dir, "test-block");
    let ppc = dir.join("block.ppc");
    let npy = dir.join("npy");
    let out = pinpoint(&[
        "precompute",
        "--mesh",
        obj.to_str().unwrap(),
        "--gripper",
        "both",
        "--views",
        "6",
        "--out",
        ppc.to_str().unwrap(),
        "--npy",
        npy.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let store = grasp::CandidateStore::read(&ppc).unwrap();
    let c = &store.candidates;
    let jaw: Vec<usize> = (0..c.len())
        .filter(|&i| c.gripper[i] == shm_types::Gripper::ParallelJaw)
        .collect();
    let suction = c.len() - jaw.len();
    assert!(
        suction > 300 && jaw.len() > 100,
        "{suction} suction, {} jaw",
        jaw.len()
    );
    assert_eq!(store.meta.model_name, "analytic-seal+antipodal");
    // Every jaw grasp closes within the 50 mm opening; from the first ring (views 0 and 1,
    // 5° from vertical) the block is 30 mm deep, 75 mm long and its step section 25 mm
    // long, so no closing there is wider than the 30 mm depth seen along an axis at most
    // two angle bins (16.9°) from y in a view tilted at most 15°: 30 mm / cos 31.9° =
    // 35.3 mm.
    for &i in &jaw {
        let widest = if c.view[i] < 2 { 0.0354 } else { 0.050 };
        assert!(
            (0.002..=widest).contains(&c.width[i]),
            "width {}",
            c.width[i]
        );
        let [x, y, z] = c.axis[i];
        let [a, b, d] = c.approach[i];
        assert!(((x * x + y * y + z * z).sqrt() - 1.0).abs() < 1e-4);
        assert!((x * a + y * b + z * d).abs() < 1e-4);
    }
    let axis = grasp::read_npy(&npy.join("axis.npy")).unwrap();
    assert_eq!(axis.shape, vec![c.len(), 3]);
    let out = pinpoint(&["inspect", ppc.to_str().unwrap(), "--json"]);
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["grippers"]["parallel_jaw"], jaw.len());
    assert_eq!(summary["grippers"]["suction"], suction);
    // The shipped model rates suction only: asked for parallel jaw alone it is refused.
    let out = pinpoint(&[
        "precompute",
        "--mesh",
        obj.to_str().unwrap(),
        "--model",
        "shipped",
        "--gripper",
        "parallel-jaw",
        "--views",
        "3",
        "--out",
        dir.join("x.ppc").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("a suction model"));
    // Evaluate both grippers: one experiment each; the jaw's raw best-Q grasp is robust.
    let v = evaluate_json(&obj, "20", &["--gripper", "both"]);
    let experiments = v["experiments"].as_array().unwrap();
    assert_eq!(experiments.len(), 2);
    assert_eq!(experiments[0]["gripper"], "suction");
    assert_eq!(experiments[1]["gripper"], "parallel-jaw");
    let jaw = &experiments[1]["overall"];
    assert_eq!(jaw["guesses"], 20);
    assert!(
        jaw["success"]["raw"]["mean"].as_f64().unwrap() > 0.8,
        "{jaw}"
    );
    assert!(
        jaw["distance_m"]["ugm"]["mean"].as_f64().unwrap()
            < jaw["distance_m"]["raw"]["mean"].as_f64().unwrap()
    );
}

/// A taught entry for the library tests: `gripper` at `x` (m) on the part, seen from the
/// robot 0.5 m away with its z axis turned.
fn taught(gripper: &str, x: f64) -> pinpoint::library::TaughtEntry {
    pinpoint::library::TaughtEntry {
        id: 0,
        priority: 0,
        t_commit_ns: 1,
        unix_time_s: 1_765_000_000.0,
        gripper: gripper.into(),
        position_in_object: [x, 0.0, 0.04],
        quaternion_object_from_grasp: [1.0, 0.0, 0.0, 0.0],
        position_in_robot: [0.5 + x, 0.0, 0.04],
        quaternion_robot_from_grasp: [0.0, 1.0, 0.0, 0.0],
        width_m: if gripper == "suction" { 0.0 } else { 0.03 },
        guess_in_object: [x, 0.001, 0.043],
        quality: 0.9,
        distance_m: 0.003,
        ugm: 0.93,
        view: 3,
        pixel_uv: [100.0, 120.0],
        approach_distance_m: Some(0.1),
        retreat_distance_m: Some(0.1),
    }
}

/// `grasps set-priority` reorders the export and keeps the ids; the export validates
/// against the schema shipped in `schema/` (checked by Python's `jsonschema`, an
/// implementation of the standard independent of this code), and a document that breaks
/// the schema is refused by it.
#[test]
fn grasps_export_follows_the_priorities_and_its_schema() {
    let dir = temp_dir("cli-grasps-export");
    let library = dir.join("part.grasps.json");
    for (gripper, x) in [("suction", 0.0), ("parallel_jaw", 0.01), ("suction", 0.02)] {
        pinpoint::library::GraspLibrary::append_locked(&library, 1, 0xabc, taught(gripper, x))
            .unwrap();
    }
    // The part's store beside the library, with a four-fold axis and a mirror plane (the
    // symmetries of a square bar along z): 7 copies of every grasp on export.
    let centre = nalgebra::Point3::new(0.0, 0.0, 0.02);
    let quarter = grasp::Symmetry::rotation(
        &nalgebra::Vector3::z_axis(),
        std::f64::consts::FRAC_PI_2,
        &centre,
    );
    let mirror = grasp::Symmetry::mirror(&nalgebra::Vector3::x_axis(), &centre);
    let group = grasp::SymmetryGroup::from_symmetries(&[quarter, mirror]);
    assert_eq!(group.symmetries.len(), 7);
    let mut store = grasp::CandidateStore::read(&common::bundled_store(&dir)).unwrap();
    store.meta.object_id = 1;
    store.meta.mesh_hash = 0xabc;
    store.meta.symmetries = group.symmetries.clone();
    std::fs::write(dir.join("part.ppc"), store.to_bytes()).unwrap();
    let lib = library.to_str().unwrap();
    let set = pinpoint(&["grasps", "set-priority", lib, "2", "0"]);
    assert!(
        set.status.success(),
        "{}",
        String::from_utf8_lossy(&set.stderr)
    );
    let missing = pinpoint(&["grasps", "set-priority", lib, "9", "0"]);
    let stderr = String::from_utf8_lossy(&missing.stderr);
    assert!(
        !missing.status.success() && stderr.contains("no grasp has id 9"),
        "{stderr}"
    );
    let list = pinpoint(&["grasps", "list", lib]);
    let text = String::from_utf8_lossy(&list.stdout);
    assert!(text.contains("id 2    priority 0"), "{text}");

    let export = dir.join("export.json");
    let out = pinpoint(&[
        "grasps",
        "export",
        lib,
        "--out",
        export.to_str().unwrap(),
        "--approach-distance-m",
        "0.05",
        "--retreat-distance-m",
        "0.08",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&export).unwrap()).unwrap();
    assert_eq!(
        (doc["format"].as_str(), doc["version"].as_u64()),
        (Some("pinpoint-grasp-export"), Some(3))
    );
    let grasps = doc["grasps"].as_array().unwrap();
    // The store beside the library gave the symmetries: each grasp has its 7 copies, the
    // first a quarter turn about the part's z axis.
    assert_eq!(doc["symmetries"].as_array().unwrap().len(), 7);
    for g in grasps {
        let copies = g["symmetric_copies"].as_array().unwrap();
        assert_eq!(copies.len(), 7);
        let p = nalgebra::Point3::new(
            g["position_m"][0].as_f64().unwrap(),
            g["position_m"][1].as_f64().unwrap(),
            g["position_m"][2].as_f64().unwrap(),
        );
        let turned = group.symmetries[0].point(&p);
        for k in 0..3 {
            assert!((copies[0]["position_m"][k].as_f64().unwrap() - turned[k]).abs() < 1e-12);
        }
    }
    let order: Vec<(u64, u64)> = grasps
        .iter()
        .map(|g| (g["id"].as_u64().unwrap(), g["priority"].as_u64().unwrap()))
        .collect();
    assert_eq!(order, vec![(0, 0), (2, 0), (1, 1)], "priority, then id");
    // The jaw (id 1) carries its closing axis in both frames, suction none; the robot-frame
    // pose is the one taught: robot_from_grasp turned half a turn about y.
    let jaw = &grasps[2];
    assert_eq!(jaw["closing_axis"], serde_json::json!([1.0, 0.0, 0.0]));
    assert_eq!(
        jaw["in_robot"]["position_m"],
        serde_json::json!([0.51, 0.0, 0.04])
    );
    let approach_z = jaw["in_robot"]["approach"][2].as_f64().unwrap();
    assert!((approach_z + 1.0).abs() < 1e-12, "{approach_z}");
    assert!(grasps[0]["closing_axis"].is_null() && grasps[0]["in_robot"]["closing_axis"].is_null());
    assert_eq!(jaw["ugm"].as_f64(), Some(0.93));
    // Pre-grasp and retreat lie on the approach axis, behind the grasp, at the distances
    // asked for, in both frames.
    let vector = |v: &serde_json::Value| -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::from_iterator(v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
    };
    for g in grasps {
        for frame in [g, &g["in_robot"]] {
            let grasp_at = vector(&frame["position_m"]);
            let approach = vector(&frame["approach"]);
            for (key, distance) in [("pre_grasp_position_m", 0.05), ("retreat_position_m", 0.08)] {
                let offset = vector(&frame[key]) - grasp_at;
                assert!((offset.norm() - distance).abs() < 1e-12, "{key}: {offset}");
                assert!(
                    (offset.normalize() + approach).norm() < 1e-12,
                    "{key}: {offset}"
                );
            }
        }
    }
    // Without the options, each grasp's own distances from its commit (0.1 m here); one
    // option alone changes only its distance.
    let own = pinpoint(&["grasps", "export", lib, "--retreat-distance-m", "0.2"]);
    let own: serde_json::Value = serde_json::from_slice(&own.stdout).unwrap();
    for g in own["grasps"].as_array().unwrap() {
        assert_eq!(g["approach_distance_m"].as_f64(), Some(0.1));
        assert_eq!(g["retreat_distance_m"].as_f64(), Some(0.2));
    }
    // A store of another part is refused by name.
    let other = dir.join("other.ppc");
    store.meta.object_id = 2;
    std::fs::write(&other, store.to_bytes()).unwrap();
    let foreign = pinpoint(&[
        "grasps",
        "export",
        lib,
        "--candidates",
        other.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&foreign.stderr);
    assert!(
        !foreign.status.success() && stderr.contains("the store is of part 2"),
        "{stderr}"
    );
    let refused = pinpoint(&["grasps", "export", lib, "--approach-distance-m=-0.1"]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && stderr.contains("not a distance of 0 to 1 m"),
        "{stderr}"
    );

    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let schema = root.join("schema/grasp-export.schema.json");
    let has_jsonschema = Command::new("python3")
        .args(["-c", "import jsonschema"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_jsonschema {
        common::skip::record(
            "cli::grasps_export_follows_the_priorities_and_its_schema",
            "python3 cannot import jsonschema (pip install -r tools/requirements.txt): the export was checked, not validated against its schema",
        );
        return;
    }
    let validate = |document: &Path| {
        Command::new("python3")
            .args([
                "-c",
                "import json, sys, jsonschema\n\
                 schema = json.load(open(sys.argv[1]))\n\
                 jsonschema.Draft202012Validator.check_schema(schema)\n\
                 jsonschema.Draft202012Validator(schema).validate(json.load(open(sys.argv[2])))",
            ])
            .arg(&schema)
            .arg(document)
            .output()
            .unwrap()
    };
    let valid = validate(&export);
    assert!(
        valid.status.success(),
        "{}",
        String::from_utf8_lossy(&valid.stderr)
    );
    // Without a priority, or with a gripper the schema does not know, or without its
    // symmetric copies, it is refused.
    for (field, value) in [
        ("priority", None),
        ("gripper", Some(serde_json::json!("laser"))),
        ("symmetric_copies", None),
    ] {
        let mut broken = doc.clone();
        let grasp = broken["grasps"][1].as_object_mut().unwrap();
        match value {
            Some(v) => grasp.insert(field.into(), v),
            None => grasp.remove(field),
        };
        let path = dir.join(format!("broken-{field}.json"));
        std::fs::write(&path, broken.to_string()).unwrap();
        let refused = validate(&path);
        let stderr = String::from_utf8_lossy(&refused.stderr);
        assert!(
            !refused.status.success() && stderr.contains("ValidationError"),
            "{field}: {stderr}"
        );
    }
}

#[test]
fn evaluate_refuses_when_every_part_was_skipped() {
    // A 1 mm cube: no view's output grid hits it, so it has no candidates. Before, evaluate
    // printed tables of NaN and exited 0.
    let dir = temp_dir("cli-evaluate-none");
    let cube = dir.join("tiny.obj");
    let h = 0.0005;
    let mut obj = String::new();
    for x in [-h, h] {
        for y in [-h, h] {
            for z in [0.0, 2.0 * h] {
                obj.push_str(&format!("v {x} {y} {z}\n"));
            }
        }
    }
    for [a, b, c, d] in [
        [1, 3, 4, 2],
        [5, 6, 8, 7],
        [1, 2, 6, 5],
        [3, 7, 8, 4],
        [1, 5, 7, 3],
        [2, 4, 8, 6],
    ] {
        obj.push_str(&format!("f {a} {b} {c}\nf {a} {c} {d}\n"));
    }
    std::fs::write(&cube, obj).unwrap();
    let out = pinpoint(&[
        "evaluate",
        "--model",
        "analytic",
        "--mesh",
        cube.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("none of the 1 parts could be evaluated"),
        "{stderr}"
    );
    assert!(!String::from_utf8_lossy(&out.stdout).contains("NaN"));
}
