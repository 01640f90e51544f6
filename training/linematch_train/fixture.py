"""A tiny exported model with PyTorch reference outputs, for the Rust parity test.

    python -m linematch_train.fixture --out DIR [--height 48 --width 64 --seed 0]

Writes DIR/tiny.onnx (linematch preset, width 4, seeded, last layer randomised so the
output differs from the classical base), DIR/x.bin, DIR/flow.bin, DIR/valid_logit.bin
(raw little-endian float32, C order) and DIR/fixture.json (shapes, dtype, tolerances,
the PyTorch vs ONNX Runtime difference measured here).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

from . import model as M
from . import synth
from .export import contract, export_onnx, ort_session


def tiny_generator(seed: int = 0) -> M.LineMatchGenerator:
    torch.manual_seed(seed)
    cfg = M.preset_config("linematch", width=4, head_width=4, d_width=4)
    G = M.build_generator(cfg)
    with torch.no_grad():  # untrained, but not the identity on the base
        torch.nn.init.normal_(G.out.weight, std=0.2)
        torch.nn.init.normal_(G.out.bias, std=0.05)
    return G.eval()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m linematch_train.fixture", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--height", type=int, default=48)
    p.add_argument("--width", type=int, default=64)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=2)
    a = p.parse_args(argv)
    torch.set_num_threads(a.threads)
    G = tiny_generator(a.seed)
    k = G.cfg.size_multiple
    if a.height % k or a.width % k:
        print(f"error: height and width must be multiples of {k}", file=sys.stderr)
        return 2
    out: Path = a.out
    out.mkdir(parents=True, exist_ok=True)
    meta = contract(G.cfg, {"rough": "paper", "dataset_seed": None, "samples": 0, "git": None}, 0)
    export_onnx(G, out / "tiny.onnx", meta)
    x = synth.make_x(synth.make_sample(a.height, a.width, seed=a.seed + 11))
    with torch.no_grad():
        flow, logit = M.ExportWrapper(G)(torch.from_numpy(x))
        base = G.run(torch.from_numpy(x))["base"]
    flow, logit = flow.numpy(), logit.numpy()
    fo, vo = ort_session(out / "tiny.onnx", a.threads).run(["flow", "valid_logit"], {"x": x})
    for name, arr in (("x", x), ("flow", flow), ("valid_logit", logit)):
        np.ascontiguousarray(arr, dtype="<f4").tofile(out / f"{name}.bin")
    info = {
        "model": "tiny.onnx",
        "shape_x": list(x.shape), "shape_flow": list(flow.shape), "shape_valid_logit": list(logit.shape),
        "dtype": "float32", "byte_order": "little", "layout": "NCHW, C order",
        "files": {"x": "x.bin", "flow": "flow.bin", "valid_logit": "valid_logit.bin"},
        "size_multiple": k, "seed": a.seed, "reference": "PyTorch " + torch.__version__,
        "tolerance_flow_px": 1e-4, "tolerance_valid_logit": 1e-4,
        "ort_vs_torch_max_abs_diff": {"flow_px": float(np.abs(fo - flow).max()),
                                      "valid_logit": float(np.abs(vo - logit).max())},
        "max_abs_flow_minus_base_px": float(np.abs(flow - base.numpy()).max()),
        "a_valid_fraction": float(x[0, 2].mean()),
    }
    (out / "fixture.json").write_text(json.dumps(info, indent=2) + "\n")
    print(f"wrote {out}: x {x.shape}, flow - base up to {info['max_abs_flow_minus_base_px']:.3f} px, "
          f"ORT vs PyTorch flow {info['ort_vs_torch_max_abs_diff']['flow_px']:.3g} px")
    return 0


if __name__ == "__main__":
    sys.exit(main())
