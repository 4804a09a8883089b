//! Compiles a C program against `include/pinpoint.h` with the system C compiler, runs it,
//! and compares every struct size, alignment and field offset with the Rust layout.

use core::mem::{align_of, offset_of, size_of};
use shm_types::{Command, Grasp, GraspPreview, ObjectPose, PenSample, TaughtGrasp};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::Command as Process;

/// (C struct, C field or "", Rust value) for every size, alignment and offset.
fn rust_layout() -> Vec<(&'static str, String, usize)> {
    let mut rows = Vec::new();
    macro_rules! layout {
        ($c:literal, $t:ty, [$($f:ident),* $(,)?]) => {
            rows.push(($c, "sizeof".to_string(), size_of::<$t>()));
            rows.push(($c, "alignof".to_string(), align_of::<$t>()));
            $(rows.push(($c, stringify!($f).to_string(), offset_of!($t, $f)));)*
        };
    }
    layout!(
        "pinpoint_pen_sample",
        PenSample,
        [
            version,
            status,
            seq,
            t_sample_ns,
            t_receive_ns,
            t_publish_ns,
            position_in_tracker,
            quaternion_tracker_from_pen,
            tip_in_tracker,
            rms_residual_rad,
            sensor_mask,
            station_mask,
            sweeps_used,
            buttons,
            tip_sigma_m,
            sweep_station,
            angles_rejected
        ]
    );
    layout!(
        "pinpoint_object_pose",
        ObjectPose,
        [
            version,
            object_id,
            seq,
            t_ns,
            position_in_camera,
            quaternion_camera_from_object
        ]
    );
    layout!(
        "pinpoint_grasp",
        Grasp,
        [
            gripper,
            view,
            pixel_uv,
            candidate_index,
            symmetry_copy,
            position_in_object,
            quaternion_object_from_grasp,
            position_in_robot,
            quaternion_robot_from_grasp,
            width_m,
            quality,
            distance_m,
            ugm,
            pre_grasp_in_object,
            retreat_in_object,
            pre_grasp_in_robot,
            retreat_in_robot
        ]
    );
    layout!(
        "pinpoint_grasp_preview",
        GraspPreview,
        [
            version,
            flags,
            seq,
            pen_seq,
            t_sample_ns,
            t_pen_publish_ns,
            t_receive_ns,
            t_publish_ns,
            object_id,
            candidates_examined,
            alternatives_count,
            epsilon_m,
            tip_in_object,
            nearest_distance_m,
            best,
            alternatives,
            pen_samples_too_old,
            candidates_refused,
            refusal,
            refused_candidate_index,
            refused_ugm,
            selected_alternative,
            _reserved
        ]
    );
    layout!(
        "pinpoint_command",
        Command,
        [version, kind, seq, t_ns, argument, _reserved]
    );
    layout!(
        "pinpoint_taught_grasp",
        TaughtGrasp,
        [
            version,
            object_id,
            seq,
            t_commit_ns,
            pen_seq,
            guess_in_object,
            library_index,
            status,
            grasp
        ]
    );
    rows
}

/// Compiles `source` against `include/pinpoint.h` with the system C compiler (`$CC` or
/// `cc`, C11, warnings as errors), runs it and returns what it printed.
fn compile_and_run(name: &str, source: &str) -> String {
    let compiler = std::env::var("CC").unwrap_or_else(|_| "cc".to_string());
    let include = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("include");
    let dir = std::env::temp_dir().join(format!("pinpoint-c-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (file, exe) = (dir.join(format!("{name}.c")), dir.join(name));
    std::fs::write(&file, source).unwrap();
    let status = Process::new(&compiler)
        .args(["-std=c11", "-Wall", "-Werror", "-I"])
        .arg(&include)
        .arg(&file)
        .arg("-o")
        .arg(&exe)
        .status()
        .unwrap_or_else(|e| panic!("cannot run the C compiler `{compiler}`: {e}"));
    assert!(status.success(), "{compiler} failed on pinpoint.h");
    let output = Process::new(&exe).output().unwrap();
    assert!(output.status.success());
    std::fs::remove_dir_all(&dir).ok();
    String::from_utf8(output.stdout).unwrap()
}

fn c_program(rows: &[(&'static str, String, usize)]) -> String {
    let mut body = String::from(
        "#include <stddef.h>\n#include <stdio.h>\n#include \"pinpoint.h\"\nint main(void) {\n",
    );
    for (ty, field, _) in rows {
        let expr = match field.as_str() {
            "sizeof" => format!("sizeof({ty})"),
            "alignof" => format!("_Alignof({ty})"),
            f => format!("offsetof({ty}, {f})"),
        };
        body.push_str(&format!(
            "  printf(\"{ty} {field} %zu\\n\", (size_t)({expr}));\n"
        ));
    }
    body.push_str("  return 0;\n}\n");
    body
}

#[test]
fn c_header_matches_rust_layout() {
    let rows = rust_layout();
    let stdout = compile_and_run("layout", &c_program(&rows));
    let c_values: BTreeMap<(String, String), usize> = stdout
        .lines()
        .map(|line| {
            let mut parts = line.split_whitespace();
            let ty = parts.next().unwrap().to_string();
            let field = parts.next().unwrap().to_string();
            let value = parts.next().unwrap().parse().unwrap();
            ((ty, field), value)
        })
        .collect();
    assert_eq!(c_values.len(), rows.len());
    for (ty, field, rust_value) in &rows {
        let c_value = c_values[&(ty.to_string(), field.clone())];
        assert_eq!(
            c_value, *rust_value,
            "{ty}.{field}: C {c_value}, Rust {rust_value}"
        );
    }
}

/// Every enumerated wire value the header names, with the Rust value it must equal: the
/// vocabulary (pen status, gripper, command, flags) is pinned, not only the layout.
#[test]
fn c_header_constants_match_rust_values() {
    use shm_types::{CommandKind, Gripper, PenStatus, PreviewFlags, NO_GRIPPER};
    let rows: Vec<(&str, u32)> = vec![
        ("PINPOINT_PEN_OK", PenStatus::Ok as u32),
        ("PINPOINT_PEN_OCCLUDED", PenStatus::Occluded as u32),
        (
            "PINPOINT_PEN_TOO_FEW_SENSORS",
            PenStatus::TooFewSensors as u32,
        ),
        ("PINPOINT_PEN_DIVERGED", PenStatus::Diverged as u32),
        ("PINPOINT_PEN_DISCONNECTED", PenStatus::Disconnected as u32),
        ("PINPOINT_PEN_DEGENERATE", PenStatus::Degenerate as u32),
        ("PINPOINT_GRIPPER_NONE", NO_GRIPPER),
        ("PINPOINT_GRIPPER_SUCTION", Gripper::Suction.wire()),
        ("PINPOINT_GRIPPER_PARALLEL_JAW", Gripper::ParallelJaw.wire()),
        ("PINPOINT_PREVIEW_STALE", PreviewFlags::STALE),
        (
            "PINPOINT_PREVIEW_NONE_WITHIN_EPSILON",
            PreviewFlags::NONE_WITHIN_EPSILON,
        ),
        (
            "PINPOINT_PREVIEW_DEFAULT_OBJECT_POSE",
            PreviewFlags::DEFAULT_OBJECT_POSE,
        ),
        ("PINPOINT_COMMAND_COMMIT", CommandKind::Commit as u32),
        ("PINPOINT_COMMAND_CLEAR", CommandKind::Clear as u32),
        (
            "PINPOINT_COMMAND_SELECT_ALTERNATIVE",
            CommandKind::SelectAlternative as u32,
        ),
        (
            "PINPOINT_COMMAND_NEXT_ALTERNATIVE",
            CommandKind::NextAlternative as u32,
        ),
    ];
    // Every status and gripper of the Rust side is in the list.
    for code in 0..16 {
        if let Some(s) = PenStatus::from_u32(code) {
            assert!(
                rows.iter()
                    .any(|r| r.1 == code && r.0.starts_with("PINPOINT_PEN_")),
                "{s:?}"
            );
        }
        if let Some(g) = Gripper::from_code(code) {
            assert!(
                rows.iter()
                    .any(|r| r.1 == code && r.0.starts_with("PINPOINT_GRIPPER_")),
                "{g:?}"
            );
        }
    }
    let mut body = String::from("#include <stdio.h>\n#include \"pinpoint.h\"\nint main(void) {\n");
    for (name, _) in &rows {
        body.push_str(&format!("  printf(\"%u\\n\", (unsigned)({name}));\n"));
    }
    body.push_str("  return 0;\n}\n");
    let stdout = compile_and_run("constants", &body);
    let values: Vec<u32> = stdout.lines().map(|l| l.parse().unwrap()).collect();
    assert_eq!(values.len(), rows.len());
    for ((name, rust), c) in rows.iter().zip(&values) {
        assert_eq!(c, rust, "{name}: C {c}, Rust {rust}");
    }
}
