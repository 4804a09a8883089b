//! The closing reports of the commands that decode a pen stream (`decode`, `track`,
//! `driver`): every decoder counter, and the tracking health per station, as JSON.

use drivers::DecoderCounters;
use drivers::FilterCounters;
use drivers::{StationSummary, StatusCounts};
use serde_json::{json, Value};

/// Every counter of the decoding stages: bytes and frames, how the LH2 frames were
/// completed (channel from the workspace, offsets derived or from the beam word) and why
/// sweeps were rejected.
pub(crate) fn counters_json(c: &DecoderCounters) -> Value {
    let lh2 = &c.lh2;
    json!({
        "bytes": c.uart.bytes_in,
        "frames": c.uart.frames,
        "sync_frames": c.uart.sync_frames,
        "bytes_dropped": c.uart.bytes_dropped,
        "resyncs": c.uart.resyncs,
        "realignments": c.uart.realignments,
        "lh2_turns": lh2.sweeps,
        "lh2_workspaces": lh2.workspaces,
        "lh2_frames_channel_from_workspace": lh2.frames_channel_from_workspace,
        "lh2_frames_without_channel": lh2.frames_without_channel,
        "lh2_offsets_derived": lh2.offsets_derived,
        "lh2_offsets_from_beam": lh2.offsets_from_beam,
        "lh2_frames_bad_beam": lh2.frames_bad_beam,
        "lh2_frames_out_of_order": lh2.frames_out_of_order,
        "lh2_workspace_overflows": lh2.workspace_overflows,
        "lh2_blocks_without_offset": lh2.blocks_without_offset,
        "lh2_blocks_unpaired": lh2.blocks_unpaired,
        "lh2_blocks_bad_pair": lh2.blocks_bad_pair,
        "lh1_syncs": c.lh1.syncs,
        "lh1_sweeps": c.lh1.sweeps,
        "ootx_frames": c.ootx_frames,
        "ootx_errors": c.ootx_errors,
    })
}

/// Samples by solve status.
pub(crate) fn status_json(s: &StatusCounts) -> Value {
    json!({
        "ok": s.ok,
        "occluded": s.occluded,
        "too_few_sensors": s.too_few_sensors,
        "diverged": s.diverged,
        "degenerate": s.degenerate,
    })
}

/// One station's health: sweeps, sweeps per second, the sensors that saw it and, where
/// solved, the fraction of its sweeps solved `ok` and their median RMS residual (rad), the
/// fraction whose angles were used and the RMS of their residuals (the motion filter's
/// innovations), and the angles its gate rejected.
pub(crate) fn station_json(s: &StationSummary) -> Value {
    let sensors: Vec<u32> = (0..32).filter(|i| s.sensors_seen & (1 << i) != 0).collect();
    let mut v = json!({
        "station": s.station,
        "sweeps": s.sweeps,
        "sweeps_per_s": s.sweeps_per_s,
        "sensors_seen": sensors,
    });
    if let Some(f) = s.solved_fraction {
        v["solved_fraction"] = json!(f);
        v["median_rms_rad"] = json!(s.median_rms_rad);
    }
    if let Some(f) = s.used_fraction {
        v["used_fraction"] = json!(f);
        v["residual_rms_rad"] = json!(s.residual_rms_rad);
        v["angles_rejected"] = json!(s.angles_rejected);
    }
    v
}

/// What the motion filter did: angles used, rejected and late, its starts and losses.
pub(crate) fn filter_json(c: &FilterCounters) -> Value {
    json!({
        "angles_used": c.angles_used,
        "angles_rejected": c.angles_rejected,
        "angles_late": c.angles_late,
        "starts": c.starts,
        "losses": c.losses,
    })
}
