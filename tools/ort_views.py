#!/usr/bin/env python3
"""The peer runtime for issue 17: onnxruntime (CPU) runs a Pinpoint FC-GQ-CNN ONNX file on
the views `pinpoint precompute --export-views DIR` wrote, whole, with the same input
normalisation as tract (the model's `pinpoint.*` metadata), and reports the time per view.

    pip install -r tools/requirements-peer.txt
    python3 tools/ort_views.py MODEL.onnx DIR [--threads 1 2] [--repeat 3]

Prints one JSON object per thread count: the median and total seconds over the views (each
view run `--repeat` times, the median kept), and the output shape. Timing only: the outputs
are not compared here (the Rust tests compare tract with TensorFlow's reference maps).
"""

import argparse
import glob
import json
import os
import statistics
import time

import numpy as np
import onnx
import onnxruntime as ort


def contract(path):
    meta = {p.key: p.value for p in onnx.load(path).metadata_props}
    return float(meta["pinpoint.im_mean"]), float(meta["pinpoint.im_std"])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model")
    parser.add_argument("views")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    mean, std = contract(args.model)
    files = sorted(glob.glob(os.path.join(args.views, "view_*_depth.npy")))
    if not files:
        raise SystemExit(f"{args.views}: no view_*_depth.npy (run precompute --export-views)")
    inputs = [((np.load(f).astype(np.float64) - mean) / std).astype(np.float32)[None, None] for f in files]
    for threads in args.threads:
        options = ort.SessionOptions()
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        session = ort.InferenceSession(args.model, options, providers=["CPUExecutionProvider"])
        name = session.get_inputs()[0].name
        shape = session.run(None, {name: inputs[0]})[0].shape  # warm-up
        per_view = []
        for x in inputs:
            times = []
            for _ in range(args.repeat):
                start = time.perf_counter()
                session.run(None, {name: x})
                times.append(time.perf_counter() - start)
            per_view.append(statistics.median(times))
        print(json.dumps({
            "runtime": f"onnxruntime {ort.__version__}",
            "threads": threads,
            "views": len(inputs),
            "input": list(inputs[0].shape),
            "output": list(shape),
            "median_s_per_view": statistics.median(per_view),
            "total_s": sum(per_view),
        }))


if __name__ == "__main__":
    main()
