#!/usr/bin/env python3
"""Train Pinpoint's suction FC-GQ-CNN on its own synthetic data, with numpy on the CPU.

Data: `pinpoint dataset` writes depth patches (N, 32, 32) in metres of rendered views of
procedurally generated parts, each labelled with the analytic robust seal probability of a
suction cup at its centre pixel (the metric the evaluation uses). A second dataset from
disjoint part seeds is the test set of parts the network never saw.

Network (fully convolutional, so it runs on whole views; 32 px receptive field, stride 4):
    conv 5x5x8 (zero-sum filters: blind to the depth offset) + ReLU, max-pool 2
    conv 5x5x16 + ReLU, max-pool 2
    conv 5x5x32 + ReLU            (the "fully connected" layer of a 32 px patch)
    conv 1x1x2, softmax           -> P(seal holds)
Input: (depth - im_mean) / im_std with im_std = 5 mm (local relief matters, not distance).

Reproducible: fixed seeds, single-threaded BLAS with one kernel for every x86-64 CPU with
AVX2 (OPENBLAS_CORETYPE=Haswell), pinned packages (tools/requirements.txt), and the ONNX
graph written with the onnx helper API in a fixed order.

Usage: train_gqcnn.py TRAIN_DIR TEST_DIR OUT.onnx [--epochs 8] [--seed 1]
Prints the test AUC and writes a JSON report beside the model (OUT.json).
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
# numpy's OpenBLAS picks its kernels by CPU (DYNAMIC_ARCH), and kernels round sums
# differently: on another machine the same data trained other weights. One kernel, that
# of any x86-64 with AVX2, makes the weights the same bytes on every such machine.
os.environ.setdefault("OPENBLAS_CORETYPE", "Haswell")

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

PATCH = 32
IM_STD = 0.005  # m
LAYERS = [(1, 8, 5), (8, 16, 5), (16, 32, 5), (32, 2, 1)]  # (in, out, kernel)


def load(folder):
    folder = Path(folder)
    x = np.load(folder / "patches.npy").astype(np.float32)
    y = np.load(folder / "labels.npy").astype(np.float32)
    parts = np.load(folder / "parts.npy").astype(np.int64)
    if x.shape[1:] != (PATCH, PATCH) or len(x) != len(y):
        raise SystemExit(f"{folder}: patches {x.shape}, labels {y.shape}")
    return x, y, parts


def load_reachable(folder, n):
    """Whether the gripper's tool reaches each patch's grasp (`reachable.npy`, written by
    `pinpoint dataset` since 2026-12-18), or None for a dataset without it."""
    path = Path(folder) / "reachable.npy"
    if not path.exists():
        return None
    reachable = np.load(path) > 0.5
    if len(reachable) != n:
        raise SystemExit(f"{path}: {len(reachable)} entries, {n} patches")
    return reachable


def conv_forward(x, w, b):
    """x (N, C, H, W), w (F, C, k, k) -> (N, F, H-k+1, W-k+1), and the im2col matrix."""
    n, c, h, wd = x.shape
    f, _, k, _ = w.shape
    windows = np.lib.stride_tricks.sliding_window_view(x, (k, k), axis=(2, 3))
    ho, wo = h - k + 1, wd - k + 1
    cols = windows.transpose(0, 2, 3, 1, 4, 5).reshape(n * ho * wo, c * k * k)
    out = cols @ w.reshape(f, -1).T + b
    return out.reshape(n, ho, wo, f).transpose(0, 3, 1, 2), cols


def conv_backward(dout, cols, x_shape, w):
    n, c, h, wd = x_shape
    f, _, k, _ = w.shape
    ho, wo = h - k + 1, wd - k + 1
    d = dout.transpose(0, 2, 3, 1).reshape(n * ho * wo, f)
    dw = (d.T @ cols).reshape(w.shape)
    db = d.sum(axis=0)
    dcols = (d @ w.reshape(f, -1)).reshape(n, ho, wo, c, k, k)
    dx = np.zeros(x_shape, dtype=np.float32)
    for i in range(k):
        for j in range(k):
            dx[:, :, i:i + ho, j:j + wo] += dcols[:, :, :, :, i, j].transpose(0, 3, 1, 2)
    return dx, dw, db


def pool_forward(x):
    n, c, h, w = x.shape
    r = x[:, :, :h // 2 * 2, :w // 2 * 2].reshape(n, c, h // 2, 2, w // 2, 2)
    out = r.max(axis=(3, 5))
    return out, r


def pool_backward(dout, r, x_shape):
    n, c, h, w = x_shape
    mask = r == r.max(axis=(3, 5), keepdims=True)
    mask = mask / mask.sum(axis=(3, 5), keepdims=True)
    d = (mask * dout[:, :, :, None, :, None]).reshape(n, c, h // 2 * 2, w // 2 * 2)
    dx = np.zeros(x_shape, dtype=np.float32)
    dx[:, :, :h // 2 * 2, :w // 2 * 2] = d
    return dx


def forward(params, x):
    """Logits (N, 2) and the cache for backward."""
    cache = []
    a = x
    for i, (w, b) in enumerate(params):
        z, cols = conv_forward(a, w, b)
        entry = {"x_shape": a.shape, "cols": cols}
        if i < len(params) - 1:
            entry["relu"] = z > 0
            z = np.maximum(z, 0)
            if i < 2:
                entry["pre_pool_shape"] = z.shape
                z, entry["pool"] = pool_forward(z)
        cache.append(entry)
        a = z
    return a.reshape(len(x), 2), cache


def backward(params, cache, dlogits):
    grads = [None] * len(params)
    d = dlogits.reshape(len(dlogits), 2, 1, 1)
    for i in reversed(range(len(params))):
        entry = cache[i]
        if i < len(params) - 1:
            if i < 2:
                d = pool_backward(d, entry["pool"], entry["pre_pool_shape"])
            d = d * entry["relu"]
        d, dw, db = conv_backward(d, entry["cols"], entry["x_shape"], params[i][0])
        grads[i] = (dw, db)
    return grads


def zero_sum(w):
    return w - w.mean(axis=(1, 2, 3), keepdims=True)


def predict(params, x, batch=2048):
    out = []
    for s in range(0, len(x), batch):
        logits, _ = forward(params, x[s:s + batch])
        logits = logits - logits.max(axis=1, keepdims=True)
        p = np.exp(logits)
        out.append(p[:, 1] / p.sum(axis=1))
    return np.concatenate(out)


def auc(scores, positives):
    order = np.argsort(scores, kind="mergesort")
    ranks = np.empty(len(scores))
    sorted_scores = scores[order]
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and sorted_scores[j + 1] == sorted_scores[i]:
            j += 1
        ranks[order[i:j + 1]] = 0.5 * (i + j) + 1.0
        i = j + 1
    n_pos = positives.sum()
    n_neg = len(positives) - n_pos
    return float((ranks[positives].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def dihedral(x, k):
    """One of the 8 rotations/flips of the patches (a seal does not care)."""
    x = np.rot90(x, k % 4, axes=(2, 3))
    return x[:, :, :, ::-1] if k >= 4 else x


def logit_difference(params, x, batch=2048):
    """The network's logit of a seal against none, z1 - z0, per patch."""
    out = []
    for s in range(0, len(x), batch):
        logits, _ = forward([tuple(p) for p in params], x[s:s + batch])
        out.append(logits[:, 1] - logits[:, 0])
    return np.concatenate(out).astype(np.float64)


def platt(s, y, iterations=50):
    """(a, b) minimising the cross-entropy of sigmoid(a * s + b) against the soft labels y
    (Newton's method on a convex problem; deterministic)."""
    a, b = 1.0, 0.0
    y = y.astype(np.float64)
    for _ in range(iterations):
        p = 1.0 / (1.0 + np.exp(-(a * s + b)))
        r = p - y
        w = p * (1 - p) + 1e-12
        gradient = np.array([(r * s).sum(), r.sum()])
        hessian = np.array([[(w * s * s).sum(), (w * s).sum()], [(w * s).sum(), w.sum()]])
        step = np.linalg.solve(hessian + 1e-9 * np.eye(2), gradient)
        a, b = a - step[0], b - step[1]
        if np.abs(step).max() < 1e-10:
            break
    return float(a), float(b)


def train(train_dir, test_dir, epochs, seed):
    rng = np.random.default_rng(seed)
    x, y, parts = load(train_dir)
    x_test, y_test, _ = load(test_dir)
    im_mean = float(x.mean())
    norm = lambda a: ((a - im_mean) / IM_STD)[:, None, :, :].astype(np.float32)
    # Hold out a tenth of the training parts for validation.
    part_ids = np.unique(parts)
    val_parts = rng.choice(part_ids, size=max(1, len(part_ids) // 10), replace=False)
    val = np.isin(parts, val_parts)
    xt, yt = norm(x[~val]), y[~val]
    xv, yv = norm(x[val]), y[val]
    params = []
    for cin, cout, k in LAYERS:
        w = rng.normal(0, np.sqrt(2.0 / (cin * k * k)), size=(cout, cin, k, k)).astype(np.float32)
        params.append([w, np.zeros(cout, dtype=np.float32)])
    params[0][0] = zero_sum(params[0][0])
    moments = [[np.zeros_like(p) for p in layer] for layer in params]
    squares = [[np.zeros_like(p) for p in layer] for layer in params]
    lr, beta1, beta2, eps, batch, step = 2e-3, 0.9, 0.999, 1e-8, 128, 0
    # Balance the classes: a sealing patch weighs as much as the non-sealing ones together.
    positive_rate = float((yt >= 0.5).mean())
    history = []
    for epoch in range(epochs):
        order = rng.permutation(len(xt))
        total = 0.0
        for s in range(0, len(order), batch):
            idx = order[s:s + batch]
            xb = dihedral(xt[idx], int(rng.integers(8))).copy()
            yb = yt[idx]
            weight = np.where(yb >= 0.5, 0.5 / positive_rate, 0.5 / (1 - positive_rate)).astype(np.float32)
            logits, cache = forward([tuple(p) for p in params], xb)
            logits = logits - logits.max(axis=1, keepdims=True)
            p = np.exp(logits)
            p /= p.sum(axis=1, keepdims=True)
            target = np.stack([1 - yb, yb], axis=1)
            total += float(-(weight[:, None] * target * np.log(p + 1e-9)).sum())
            dlogits = (weight[:, None] * (p - target) / len(idx)).astype(np.float32)
            grads = backward([tuple(p_) for p_ in params], cache, dlogits)
            step += 1
            for layer, g in enumerate(grads):
                for j in range(2):
                    moments[layer][j] = beta1 * moments[layer][j] + (1 - beta1) * g[j]
                    squares[layer][j] = beta2 * squares[layer][j] + (1 - beta2) * g[j] ** 2
                    m_hat = moments[layer][j] / (1 - beta1 ** step)
                    v_hat = squares[layer][j] / (1 - beta2 ** step)
                    params[layer][j] = (params[layer][j] - lr * m_hat / (np.sqrt(v_hat) + eps)).astype(np.float32)
            params[0][0] = zero_sum(params[0][0])
        val_auc = auc(predict([tuple(p) for p in params], xv), yv >= 0.5)
        history.append({"epoch": epoch + 1, "loss": total / len(xt), "validation_auc": val_auc})
        print(f"epoch {epoch + 1}: loss {total / len(xt):.4f}, validation AUC {val_auc:.3f}", flush=True)
        lr *= 0.7
    # The balanced loss inflates the odds of a seal by (1 - rate) / rate, and a small
    # network's confidence is off besides. Platt scaling on the validation parts (never
    # trained on): fit P = sigmoid(a * s + b) to their labels, s the network's logit
    # difference, and fold a and b into the last layer, so that the output is a probability
    # again for parts like the training ones. a > 0, so the ranking (and every AUC) is
    # unchanged.
    a, b = platt(logit_difference(params, xv), yv)
    params[-1][0] = (params[-1][0] * np.float32(a)).astype(np.float32)
    params[-1][1] = (params[-1][1] * np.float32(a)).astype(np.float32)
    params[-1][1][1] += np.float32(b)
    test_scores = predict([tuple(p) for p in params], norm(x_test))
    test_auc = auc(test_scores, y_test >= 0.5)
    validation_scores = predict([tuple(p) for p in params], xv)
    # The selector and `evaluate --tool-check` choose only grasps the tool reaches: how the
    # calibration holds there, and the Platt fit those patches alone would give (reported,
    # not applied).
    reachable = load_reachable(train_dir, len(y))
    by_reach = {}
    if reachable is not None:
        rv = reachable[val]
        for name, mask in [("reachable", rv), ("unreachable", ~rv)]:
            by_reach[name] = {
                "patches": int(mask.sum()),
                "mean_prediction": float(validation_scores[mask].mean()),
                "mean_label": float(yv[mask].mean()),
            }
        ar, br = platt(logit_difference(params, xv[rv]), yv[rv])
        by_reach["reachable"]["platt_scale"] = ar
        by_reach["reachable"]["platt_shift"] = br
    report = {
        "train_patches": int(len(xt)),
        "validation_patches": int(len(xv)),
        "test_patches": int(len(x_test)),
        "train_positive_rate": positive_rate,
        "test_positive_rate": float((y_test >= 0.5).mean()),
        "test_auc": test_auc,
        "platt_scale": a,
        "platt_shift": b,
        "validation_mean_prediction": float(validation_scores.mean()),
        "validation_mean_label": float(yv.mean()),
        "validation_by_reach": by_reach,
        "test_mean_prediction": float(test_scores.mean()),
        "test_mean_label": float(y_test.mean()),
        "history": history,
        "im_mean": im_mean,
        "im_std": IM_STD,
        "seed": seed,
        "epochs": epochs,
    }
    return params, im_mean, report


def export(params, im_mean, report, path):
    nodes, inits = [], []
    current = "depth"
    for i, (w, b) in enumerate(params):
        inits.append(numpy_helper.from_array(w.astype(np.float32), f"w{i}"))
        inits.append(numpy_helper.from_array(b.astype(np.float32), f"b{i}"))
        nodes.append(helper.make_node("Conv", [current, f"w{i}", f"b{i}"], [f"conv{i}"], pads=[0, 0, 0, 0]))
        current = f"conv{i}"
        if i < len(params) - 1:
            nodes.append(helper.make_node("Relu", [current], [f"relu{i}"]))
            current = f"relu{i}"
            if i < 2:
                nodes.append(helper.make_node("MaxPool", [current], [f"pool{i}"], kernel_shape=[2, 2], strides=[2, 2]))
                current = f"pool{i}"
    for name, values in [("one", [1]), ("two", [2]), ("axis1", [1])]:
        inits.append(numpy_helper.from_array(np.array(values, dtype=np.int64), name))
    nodes.append(helper.make_node("Softmax", [current], ["p"], axis=1))
    nodes.append(helper.make_node("Slice", ["p", "one", "two", "axis1"], ["q"]))
    graph = helper.make_graph(
        nodes,
        "pinpoint_suction_fcgqcnn",
        [helper.make_tensor_value_info("depth", TensorProto.FLOAT, ["N", 1, "H", "W"])],
        [helper.make_tensor_value_info("q", TensorProto.FLOAT, ["N", 1, "Hq", "Wq"])],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_operatorsetid("", 13)], producer_name="pinpoint tools/train_gqcnn.py")
    helper.set_model_props(model, {
        "pinpoint.contract": "fc-gqcnn-1",
        "pinpoint.gripper": "suction",
        "pinpoint.normalisation": "depth",
        "pinpoint.im_mean": repr(im_mean),
        "pinpoint.im_std": repr(IM_STD),
        "pinpoint.receptive_field_px": str(PATCH),
        "pinpoint.stride_px": "4",
        "pinpoint.offset_px": "16",
        "pinpoint.angle_bins": "1",
        "pinpoint.quality": "seal",
        "pinpoint.label": "analytic robust seal probability (2 mm, 2 deg, 8 samples), cup radius 10 mm",
        "pinpoint.test_auc": f"{report['test_auc']:.4f}",
        "pinpoint.calibration": f"Platt scaling on the validation parts (logit x {report['platt_scale']:.4f} {report['platt_shift']:+.4f})",
        "pinpoint.source": "Pinpoint's own synthetic data (pinpoint dataset); licence as the project",
    })
    onnx.checker.check_model(model)
    Path(path).write_bytes(model.SerializeToString())


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("train_dir")
    parser.add_argument("test_dir")
    parser.add_argument("out")
    parser.add_argument("--epochs", type=int, default=8)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    params, im_mean, report = train(args.train_dir, args.test_dir, args.epochs, args.seed)
    export(params, im_mean, report, args.out)
    # The bytes written, so that a test can tell the shipped model is this run's.
    report["model_sha256"] = hashlib.sha256(Path(args.out).read_bytes()).hexdigest()
    Path(args.out).with_suffix(".json").write_text(json.dumps(report, indent=2) + "\n")
    print(f"test AUC on unseen parts {report['test_auc']:.3f}; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
