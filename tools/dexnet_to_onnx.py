#!/usr/bin/env python3
"""Convert a Dex-Net 4.0 FC-GQ-CNN checkpoint into an ONNX model with Pinpoint's contract.

Reads the TensorFlow 1 checkpoint bundle (model.ckpt.index / model.ckpt.data-*) with numpy
alone -- no TensorFlow -- plus architecture.json and the normalisation arrays, and writes
an ONNX graph that tract runs:

    input  "depth"  float32 [N, 1, H, W]   normalised depth (see the metadata)
    output "q"      float32 [N, K, H', W'] success probability; K = 1 (suction) or 16
                                           (parallel jaw, one per angle bin)

with H' = ceil((ceil((H - 12) / 2) - 8) / 2) - 16 and likewise W' (386 x 516 -> 74 x 106).
The contract is written into the ONNX metadata (keys "pinpoint.*", see CONTRACT_KEYS) and
checked by the Rust side before use.

Usage: dexnet_to_onnx.py MODEL_DIR OUT.onnx
The Dex-Net 4.0 weights are for research use only: never commit them or this output.
"""

import json
import struct
import sys
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

TABLE_MAGIC = 0xDB4775248B80FB57
FOOTER_LEN = 48
DT_FLOAT = 1


class FormatError(Exception):
    """A checkpoint file that is not what it should be."""


def varint(buf, pos):
    """Decodes a protobuf/LevelDB varint at pos; returns (value, next_pos)."""
    value, shift = 0, 0
    while True:
        if pos >= len(buf):
            raise FormatError(f"varint runs past the end at byte {pos}")
        b = buf[pos]
        value |= (b & 0x7F) << shift
        pos += 1
        if b < 0x80:
            return value, pos
        shift += 7
        if shift > 63:
            raise FormatError(f"varint too long at byte {pos}")


def block_entries(buf, offset, size):
    """Yields (key, value) of one LevelDB table block (prefix-compressed keys)."""
    block = buf[offset:offset + size]
    if len(block) < 4:
        raise FormatError(f"block at byte {offset} is truncated")
    (restarts,) = struct.unpack_from("<I", block, len(block) - 4)
    end = len(block) - 4 - 4 * restarts
    pos, key = 0, b""
    while pos < end:
        shared, pos = varint(block, pos)
        unshared, pos = varint(block, pos)
        value_len, pos = varint(block, pos)
        key = key[:shared] + block[pos:pos + unshared]
        pos += unshared
        yield key, block[pos:pos + value_len]
        pos += value_len


def block_handle(buf, pos=0):
    offset, pos = varint(buf, pos)
    size, pos = varint(buf, pos)
    return offset, size, pos


def read_table(path):
    """All (key, value) pairs of a LevelDB-format table file, as TensorFlow writes .index."""
    buf = Path(path).read_bytes()
    if len(buf) < FOOTER_LEN:
        raise FormatError(f"{path}: {len(buf)} bytes, shorter than a table footer")
    (magic,) = struct.unpack_from("<Q", buf, len(buf) - 8)
    if magic != TABLE_MAGIC:
        raise FormatError(f"{path}: bad table magic {magic:#x}")
    footer = buf[len(buf) - FOOTER_LEN:]
    _, _, pos = block_handle(footer)  # metaindex (unused)
    index_offset, index_size, _ = block_handle(footer, pos)
    entries = {}
    for _, handle in block_entries(buf, index_offset, index_size):
        offset, size, _ = block_handle(handle)
        if buf[offset + size] != 0:
            raise FormatError(f"{path}: block at byte {offset} is compressed; only raw blocks are read")
        for key, value in block_entries(buf, offset, size):
            entries[key.decode()] = value
    return entries


def parse_fields(buf):
    """Minimal protobuf wire decoding: {field number: [values]} (varints, bytes, fixed32/64)."""
    fields, pos = {}, 0
    while pos < len(buf):
        tag, pos = varint(buf, pos)
        number, wire = tag >> 3, tag & 7
        if wire == 0:
            value, pos = varint(buf, pos)
        elif wire == 1:
            value = buf[pos:pos + 8]
            pos += 8
        elif wire == 2:
            length, pos = varint(buf, pos)
            value = buf[pos:pos + length]
            pos += length
        elif wire == 5:
            value = buf[pos:pos + 4]
            pos += 4
        else:
            raise FormatError(f"unsupported protobuf wire type {wire}")
        fields.setdefault(number, []).append(value)
    return fields


def read_checkpoint(prefix):
    """Every float tensor of a TF1 checkpoint bundle, by name, as numpy arrays."""
    index = read_table(f"{prefix}.index")
    header = parse_fields(index.pop(""))
    shards = header.get(1, [1])[0]
    data = [Path(f"{prefix}.data-{i:05d}-of-{shards:05d}").read_bytes() for i in range(shards)]
    tensors = {}
    for name, entry in index.items():
        f = parse_fields(entry)
        dtype = f.get(1, [0])[0]
        if dtype != DT_FLOAT:
            continue
        shape = []
        for shape_bytes in f.get(2, [b""]):
            for dim in parse_fields(shape_bytes).get(2, []):
                shape.append(parse_fields(dim).get(1, [0])[0])
        shard = f.get(3, [0])[0]
        offset = f.get(4, [0])[0]
        size = f.get(5, [0])[0]
        raw = data[shard][offset:offset + size]
        if len(raw) != size or size != 4 * int(np.prod(shape, dtype=np.int64)):
            raise FormatError(f"{name}: {len(raw)} bytes for shape {shape}")
        tensors[name] = np.frombuffer(raw, dtype="<f4").reshape(shape).copy()
    return tensors


def find(tensors, suffix):
    """The one tensor whose name ends with suffix."""
    hits = [n for n in tensors if n.endswith(suffix)]
    if len(hits) != 1:
        raise FormatError(f"expected one tensor ending in {suffix!r}, found {hits}")
    return tensors[hits[0]]


def scalar(path):
    value = np.load(path)
    return float(np.asarray(value).reshape(-1)[0])


def build(model_dir):
    model_dir = Path(model_dir)
    arch = json.loads((model_dir / "architecture.json").read_text())["im_stream"]
    tensors = read_checkpoint(model_dir / "model.ckpt")
    suction = (model_dir / "im_mean.npy").exists()
    nodes, inits = [], []
    current = "depth"

    def init(name, array):
        inits.append(numpy_helper.from_array(array.astype(np.float32), name))
        return name

    def conv(name, weights_hwio, bias, relu=True):
        nonlocal current
        w = init(f"{name}_w", np.transpose(weights_hwio, (3, 2, 0, 1)))
        b = init(f"{name}_b", bias)
        out = f"{name}_conv"
        nodes.append(helper.make_node("Conv", [current, w, b], [out], name=name, pads=[0, 0, 0, 0]))
        current = out
        if relu:
            nodes.append(helper.make_node("Relu", [current], [f"{name}_relu"]))
            current = f"{name}_relu"

    for layer in ["conv1_1", "conv1_2", "conv2_1", "conv2_2"]:
        spec = arch[layer]
        if spec["pad"] != "VALID":
            raise FormatError(f"{layer}: padding {spec['pad']} not supported")
        conv(layer, find(tensors, f"{layer}_weights"), find(tensors, f"{layer}_bias"))
        if spec["pool_size"] > 1:
            k, s = spec["pool_size"], spec["pool_stride"]
            out = f"{layer}_pool"
            nodes.append(helper.make_node("MaxPool", [current], [out], kernel_shape=[k, k], strides=[s, s], auto_pad="SAME_UPPER"))
            current = out
    fc3 = find(tensors, "fc3_weights")
    channels = find(tensors, "conv2_2_bias").shape[0]
    side = int(round((fc3.shape[0] / channels) ** 0.5))
    if side * side * channels != fc3.shape[0]:
        raise FormatError(f"fc3 input {fc3.shape[0]} is not a square of {channels} channels")
    conv("fc3", fc3.reshape(side, side, channels, fc3.shape[1]), find(tensors, "fc3_bias"))
    fc4 = find(tensors, "fc4_weights")
    conv("fc4", fc4.reshape(1, 1, *fc4.shape), find(tensors, "fc4_bias"))
    fc5 = find(tensors, "fc5_weights")
    conv("fc5", fc5.reshape(1, 1, *fc5.shape), find(tensors, "fc5_bias"), relu=False)
    pairs = fc5.shape[1] // 2

    def const(name, values):
        inits.append(numpy_helper.from_array(np.array(values, dtype=np.int64), name))
        return name

    # Softmax over each (fail, success) channel pair, keep P(success), as [N, K, H', W'].
    nodes += [
        helper.make_node("Shape", [current], ["fc5_shape"]),
        helper.make_node("Reshape", [current, const("pair_shape", [0, pairs, 2, -1])], ["pairs"]),
        helper.make_node("Softmax", ["pairs"], ["pairs_p"], axis=2),
        helper.make_node("Slice", ["pairs_p", const("one", [1]), const("two", [2]), const("axis2", [2])], ["success"]),
        helper.make_node("Slice", ["fc5_shape", const("zero", [0]), "one"], ["n"]),
        helper.make_node("Slice", ["fc5_shape", "two", const("four", [4])], ["hw"]),
        helper.make_node("Concat", ["n", const("k", [pairs]), "hw"], ["q_shape"], axis=0),
        helper.make_node("Reshape", ["success", "q_shape"], ["q"]),
    ]
    graph = helper.make_graph(
        nodes,
        "fc_gqcnn",
        [helper.make_tensor_value_info("depth", TensorProto.FLOAT, ["N", 1, "H", "W"])],
        [helper.make_tensor_value_info("q", TensorProto.FLOAT, ["N", pairs, "Hq", "Wq"])],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_operatorsetid("", 13)], producer_name="pinpoint tools/dexnet_to_onnx.py")
    if suction:
        meta = {
            "pinpoint.gripper": "suction",
            "pinpoint.normalisation": "depth",
            "pinpoint.im_mean": repr(scalar(model_dir / "im_mean.npy")),
            "pinpoint.im_std": repr(scalar(model_dir / "im_std.npy")),
        }
    else:
        meta = {
            "pinpoint.gripper": "parallel-jaw",
            "pinpoint.normalisation": "depth_minus_gripper_depth",
            "pinpoint.im_mean": repr(scalar(model_dir / "im_depth_sub_mean.npy")),
            "pinpoint.im_std": repr(scalar(model_dir / "im_depth_sub_std.npy")),
            "pinpoint.gripper_depth_bins": "16",
        }
    meta.update({
        "pinpoint.contract": "fc-gqcnn-1",
        "pinpoint.input": "depth [N,1,H,W] float32, metres, normalised (x - im_mean) / im_std",
        "pinpoint.output": "q [N,K,H',W'] P(success); K angle bins (1 for suction)",
        "pinpoint.receptive_field_px": "96",
        "pinpoint.stride_px": "4",
        "pinpoint.offset_px": "48",
        "pinpoint.angle_bins": str(pairs),
        "pinpoint.source": "Dex-Net 4.0 FC-GQ-CNN (research use only)",
    })
    helper.set_model_props(model, meta)
    onnx.checker.check_model(model)
    return model


CONTRACT_KEYS = [
    "pinpoint.contract", "pinpoint.gripper", "pinpoint.normalisation", "pinpoint.im_mean",
    "pinpoint.im_std", "pinpoint.receptive_field_px", "pinpoint.stride_px", "pinpoint.offset_px",
    "pinpoint.angle_bins",
]


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        model = build(argv[1])
    except (FormatError, OSError, KeyError, ValueError) as e:
        print(f"dexnet_to_onnx: {e}", file=sys.stderr)
        return 1
    Path(argv[2]).write_bytes(model.SerializeToString())
    print(f"wrote {argv[2]}: {len(model.graph.node)} nodes, gripper {dict((p.key, p.value) for p in model.metadata_props)['pinpoint.gripper']}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
