#!/usr/bin/env python3
"""Make the tiny ONNX models that test blurnav-baselines' `onnx` feature.

They stand in for a monocular depth network (e.g. MiDaS v2.1 small) with
outputs that a test can predict exactly:

* tiny_inverse_luminance_nchw.onnx: input `image` f32 [1, 3, 24, 32] (NCHW),
  output `inverse_depth` f32 [1, 1, 24, 32] = 1 / (mean over channels + 0.1).
* tiny_depth_nhwc.onnx: input `image` f32 [1, 24, 32, 3] (NHWC), output
  `depth` f32 [1, 24, 32] = 4 * (mean over channels) + 0.5 (a "metric depth";
  the mean over the last axis only gives the right answer when the
  channels are interleaved, so a wrong layout shows).

Usage (needs `pip install onnx`; deterministic, no randomness):
    python3 scripts/make_tiny_onnx.py            # writes into ../testdata/
"""

import os

import onnx
from onnx import TensorProto, helper

H, W = 24, 32
OPSET = 13
HERE = os.path.dirname(os.path.abspath(__file__))
OUT_DIR = os.path.join(HERE, "..", "testdata")


def scalar(name, value):
    return helper.make_tensor(name, TensorProto.FLOAT, [], [value])


def save(graph, filename):
    model = helper.make_model(
        graph,
        producer_name="blurnav make_tiny_onnx.py",
        opset_imports=[helper.make_opsetid("", OPSET)],
    )
    model.ir_version = 8
    onnx.checker.check_model(model)
    path = os.path.join(OUT_DIR, filename)
    onnx.save(model, path)
    print("wrote", os.path.normpath(path))


def inverse_luminance_nchw():
    x = helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, H, W])
    y = helper.make_tensor_value_info("inverse_depth", TensorProto.FLOAT, [1, 1, H, W])
    nodes = [
        helper.make_node("ReduceMean", ["image"], ["mean"], axes=[1], keepdims=1),
        helper.make_node("Add", ["mean", "eps"], ["shifted"]),
        helper.make_node("Reciprocal", ["shifted"], ["inverse_depth"]),
    ]
    graph = helper.make_graph(
        nodes, "tiny_inverse_luminance", [x], [y], initializer=[scalar("eps", 0.1)]
    )
    save(graph, "tiny_inverse_luminance_nchw.onnx")


def depth_nhwc():
    x = helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, H, W, 3])
    y = helper.make_tensor_value_info("depth", TensorProto.FLOAT, [1, H, W])
    nodes = [
        helper.make_node("ReduceMean", ["image"], ["mean"], axes=[3], keepdims=0),
        helper.make_node("Mul", ["mean", "gain"], ["scaled"]),
        helper.make_node("Add", ["scaled", "offset"], ["depth"]),
    ]
    graph = helper.make_graph(
        nodes,
        "tiny_depth",
        [x],
        [y],
        initializer=[scalar("gain", 4.0), scalar("offset", 0.5)],
    )
    save(graph, "tiny_depth_nhwc.onnx")


if __name__ == "__main__":
    os.makedirs(OUT_DIR, exist_ok=True)
    inverse_luminance_nchw()
    depth_nhwc()
