"""A pointwise model with the LineMatch contract, for the Rust padding and tiling tests.

    python -m linematch_train.pointwise_fixture --out scan/tests/fixtures/refine/pointwise.onnx

Each output pixel depends on its own input pixel only, so padding and tiling must
not change any value: whatever the library pads with or however it cuts tiles, the
output is the closed form below at every pixel (a convolutional model has no such
promise near tile seams and padded borders, so it cannot check them exactly).

    flow_u      = A_u + 0.25 * S_l_r        (S_* as the model sees them: 8-bit x texture_scale)
    flow_v      = A_v - 0.5  * S_r_g
    valid_logit = 2 * A_valid - 1           (valid exactly where the rough flow is)

size_multiple 16, so any size that is not a multiple is padded. Built with the onnx
package's helper API (no PyTorch), opset 17.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import onnx
from onnx import TensorProto, helper


CHANNELS = ["A_u_px", "A_v_px", "A_valid", "S_l_r", "S_l_g", "S_l_b", "S_r_r", "S_r_g", "S_r_b"]


def build() -> onnx.ModelProto:
    def const(name, values, dtype=TensorProto.INT64):
        return helper.make_node("Constant", [], [name], value=helper.make_tensor(name + "_t", dtype, [len(values)], values))

    def channel(name, c):
        return helper.make_node("Slice", ["x", f"s{c}", f"e{c}", "axis1"], [name])

    nodes = [const("axis1", [1])]
    for c in (0, 1, 2, 3, 7):
        nodes += [const(f"s{c}", [c]), const(f"e{c}", [c + 1])]
    nodes += [channel("a_u", 0), channel("a_v", 1), channel("a_valid", 2), channel("l_r", 3), channel("r_g", 7)]
    nodes += [const("k_lr", [0.25], TensorProto.FLOAT), const("k_rg", [-0.5], TensorProto.FLOAT),
              const("two", [2.0], TensorProto.FLOAT), const("one", [1.0], TensorProto.FLOAT)]
    nodes += [
        helper.make_node("Mul", ["l_r", "k_lr"], ["du"]),
        helper.make_node("Add", ["a_u", "du"], ["u"]),
        helper.make_node("Mul", ["r_g", "k_rg"], ["dv"]),
        helper.make_node("Add", ["a_v", "dv"], ["v"]),
        helper.make_node("Concat", ["u", "v"], ["flow"], axis=1),
        helper.make_node("Mul", ["a_valid", "two"], ["twice"]),
        helper.make_node("Sub", ["twice", "one"], ["valid_logit"]),
    ]
    graph = helper.make_graph(
        nodes, "pointwise",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 9, "H", "W"])],
        [helper.make_tensor_value_info("flow", TensorProto.FLOAT, [1, 2, "H", "W"]),
         helper.make_tensor_value_info("valid_logit", TensorProto.FLOAT, [1, 1, "H", "W"])],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="linematch_train.pointwise_fixture")
    model.ir_version = 8
    meta = {
        "contract_version": 1, "input": "x", "outputs": ["flow", "valid_logit"], "channels": CHANNELS,
        "texture_scale": 1.0 / 255.0, "size_multiple": 16, "flow_units": "px", "rough_method": "spacetime",
        "preset": "pointwise-test", "train_dataset_seed": None, "train_samples": 0,
        "closed_form": "flow_u = A_u + 0.25 S_l_r; flow_v = A_v - 0.5 S_r_g; valid_logit = 2 A_valid - 1",
    }
    helper.set_model_props(model, {"linematch.contract": json.dumps(meta)})
    onnx.checker.check_model(model)
    return model


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m linematch_train.pointwise_fixture", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, type=Path)
    a = p.parse_args(argv)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    onnx.save(build(), a.out)
    print(f"wrote {a.out} ({a.out.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
