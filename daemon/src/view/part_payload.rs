//! `GET /part`: the part's mesh and its stored candidates once, compactly: arrays of
//! little-endian `f32`/`u32`/`u8` in base64 (object frame, m), which the page turns into
//! typed arrays without parsing numbers.

use grasp::{CandidateStore, Mesh};
use serde_json::{json, Value};
use shm_types::Gripper;

/// Most candidates sent; a larger store is thinned evenly (every k-th) and says so.
pub(crate) const MAX_POINTS: usize = 200_000;

/// RFC 4648 base64 of `bytes`, with padding.
pub(crate) fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(char::from(ALPHABET[(n >> (18 - 6 * i)) as usize & 63]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn f32s(values: impl Iterator<Item = f32>) -> String {
    let bytes: Vec<u8> = values.flat_map(f32::to_le_bytes).collect();
    base64(&bytes)
}

/// The `/part` document of `store`, with `mesh` when the part's mesh is known.
pub(crate) fn part_payload(
    store: &CandidateStore,
    mesh: Option<&Mesh>,
    max_points: usize,
) -> Value {
    let c = &store.candidates;
    let stride = c.len().div_ceil(max_points.max(1)).max(1);
    let shown: Vec<usize> = (0..c.len()).step_by(stride).collect();
    let mesh_json = mesh.map(|m| {
        let indices: Vec<u8> = m
            .triangles
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        json!({
            "vertices": m.vertices.len(),
            "triangles": m.triangles.len(),
            "positions_f32": f32s(m.vertices.iter().flatten().map(|&v| v as f32)),
            "indices_u32": base64(&indices),
        })
    });
    let grippers: Vec<u8> = shown.iter().map(|&i| c.gripper[i].wire() as u8).collect();
    json!({
        "object_id": store.meta.object_id,
        "mesh_hash": format!("{:016x}", store.meta.mesh_hash),
        "mesh": mesh_json,
        "candidates": {
            "total": c.len(),
            "shown": shown.len(),
            "stride": stride,
            "positions_f32": f32s(shown.iter().flat_map(|&i| c.position[i])),
            "approach_f32": f32s(shown.iter().flat_map(|&i| c.approach[i])),
            "quality_f32": f32s(shown.iter().map(|&i| c.quality[i])),
            "gripper_u8": base64(&grippers),
            "grippers": Gripper::ALL.iter().map(|g| json!({"code": g.wire(), "name": g.name()})).collect::<Vec<_>>(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_rfc_4648_vectors() {
        for (raw, encoded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(raw.as_bytes()), encoded);
        }
        assert_eq!(base64(&[0xfb, 0xff]), "+/8=");
    }
}
