"""Small ONNX models whose outputs are known by construction, for the mecha10-vision tests.

Usage: make_models.py OUT_DIR. Writes:
- classifier.onnx: logits = mean colour (per input plane) @ W + B; input [N, 3, H, W] symbolic.
- classifier_probs.onnx: the same, then softmax.
- fixed64.onnx: the classifier with its input fixed at [1, 3, 64, 64].
- detector.onnx: a YOLOv8-shaped [1, 4 + 2, 5] output, DETECTIONS below, whatever the input
  (which is still read, so the graph has symbolic input dims to fix).
- models.json: W, B and DETECTIONS, for the Rust side.
"""
import json
import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

W = [[2.0, 0.0, 0.0, -1.0], [0.0, 2.0, 0.0, -1.0], [0.0, 0.0, 2.0, -1.0]]
B = [0.0, 0.0, 0.0, 1.5]
# Per anchor: cx, cy, w, h (input pixels of a 64x64 input), score class 0, score class 1.
DETECTIONS = [
    [20.0, 30.0, 10.0, 10.0, 0.9, 0.1],
    [21.0, 30.0, 10.0, 10.0, 0.8, 0.0],
    [21.0, 30.0, 10.0, 10.0, 0.0, 0.7],
    [50.0, 40.0, 8.0, 4.0, 0.05, 0.6],
    [10.0, 10.0, 4.0, 4.0, 0.2, 0.1],
]


def image_input(dims):
    return helper.make_tensor_value_info("images", TensorProto.FLOAT, dims)


def classifier(dims, softmax):
    nodes = [
        helper.make_node("ReduceMean", ["images"], ["mean"], axes=[2, 3], keepdims=0),
        helper.make_node("MatMul", ["mean", "w"], ["scaled"]),
        helper.make_node("Add", ["scaled", "b"], ["logits"]),
    ]
    out = "logits"
    if softmax:
        nodes.append(helper.make_node("Softmax", ["logits"], ["probs"], axis=1))
        out = "probs"
    graph = helper.make_graph(
        nodes,
        "classifier",
        [image_input(dims)],
        [helper.make_tensor_value_info(out, TensorProto.FLOAT, [dims[0], 4])],
        [
            numpy_helper.from_array(np.array(W, dtype=np.float32), "w"),
            numpy_helper.from_array(np.array(B, dtype=np.float32), "b"),
        ],
    )
    return helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])


def detector():
    anchors = np.array(DETECTIONS, dtype=np.float32).T[None]  # [1, 6, 5]
    nodes = [
        helper.make_node("ReduceMean", ["images"], ["all"], keepdims=0),
        helper.make_node("Mul", ["all", "zero"], ["nothing"]),
        helper.make_node("Add", ["anchors", "nothing"], ["output0"]),
    ]
    graph = helper.make_graph(
        nodes,
        "detector",
        [image_input(["batch", 3, "height", "width"])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, [1, 6, 5])],
        [
            numpy_helper.from_array(anchors, "anchors"),
            numpy_helper.from_array(np.array(0.0, dtype=np.float32), "zero"),
        ],
    )
    return helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])


def save(model, path):
    # An old IR version, so any onnxruntime from 1.17 on loads it.
    model.ir_version = 8
    onnx.checker.check_model(model)
    onnx.save(model, path)


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    save(classifier(["N", 3, "H", "W"], False), os.path.join(out, "classifier.onnx"))
    save(classifier(["N", 3, "H", "W"], True), os.path.join(out, "classifier_probs.onnx"))
    save(classifier([1, 3, 64, 64], False), os.path.join(out, "fixed64.onnx"))
    save(detector(), os.path.join(out, "detector.onnx"))
    with open(os.path.join(out, "models.json"), "w") as f:
        json.dump({"w": W, "b": B, "detections": DETECTIONS}, f)


if __name__ == "__main__":
    main()
