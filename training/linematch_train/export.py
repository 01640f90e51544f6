"""Export a trained generator to ONNX with the LineMatch contract, and check parity.

    python -m linematch_train.export --ckpt RUN_DIR/best.pt --out model.onnx [--tol 1e-4]

The graph: input `x` float32 [N, 9, H, W] (H, W multiples of size_multiple), outputs
`flow` [N, 2, H, W] (px) and `valid_logit` [N, 1, H, W]; opset 17; dynamic N, H, W;
metadata_props `linematch.contract` (JSON). After writing, the model is run in ONNX
Runtime and in PyTorch on a synthetic input of a random size; the max abs difference
is printed, and the export fails (exit 1) when it exceeds --tol px.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np
import torch

from . import CONTRACT_VERSION
from . import model as M
from . import synth

OPSET = 17
CONTRACT_KEY = "linematch.contract"


def contract(cfg: M.ModelConfig, train: dict | None, iterations: int | None) -> dict:
    train = train or {}
    return {
        "contract_version": CONTRACT_VERSION,
        "input": "x",
        "outputs": ["flow", "valid_logit"],
        "channels": list(M.CHANNELS),
        "texture_scale": 1.0 / 255.0,
        "size_multiple": cfg.size_multiple,
        "flow_units": "px",
        "rough_method": train.get("rough", "paper"),
        "preset": cfg.preset,
        "residual_scale_px": cfg.residual_scale_px if cfg.preset == "linematch" else None,
        "train_dataset_seed": train.get("dataset_seed"),
        "train_samples": train.get("samples"),
        "train_split": "train",
        "train_added_datasets": train.get("added_datasets") or [],
        "init_checkpoint": train.get("init"),
        "iterations": iterations,
        "git": train.get("git"),
        "padding": "edge replication at the bottom/right to multiples of size_multiple, crop after",
        "valid_threshold_logit": 0.0,
        "model_config": cfg.to_dict(),
    }


def export_onnx(G: torch.nn.Module, path: Path, meta: dict) -> None:
    """Write G (eval mode) as ONNX with dynamic N, H, W and the contract metadata."""
    import onnx

    G.eval()
    k = G.cfg.size_multiple
    x = torch.from_numpy(synth.make_x(synth.make_sample(2 * k, 3 * k, seed=7)))
    wrapper = M.ExportWrapper(G).eval()
    dyn = {0: "N", 2: "H", 3: "W"}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(wrapper, (x,), str(path), dynamo=False, opset_version=OPSET, input_names=["x"],
                          output_names=["flow", "valid_logit"],
                          dynamic_axes={"x": dyn, "flow": dyn, "valid_logit": dyn})
    m = onnx.load(str(path))
    del m.metadata_props[:]
    entry = m.metadata_props.add()
    entry.key = CONTRACT_KEY
    entry.value = json.dumps(meta)
    m.producer_name = "linematch_train"
    onnx.checker.check_model(m)
    onnx.save(m, str(path))


def ort_session(path: Path, threads: int = 2):
    import onnxruntime as ort

    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    return ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])


def parity(G: torch.nn.Module, path: Path, h: int, w: int, seed: int = 0, threads: int = 2) -> dict:
    """Max abs difference PyTorch vs ONNX Runtime on a synthetic input [1, 9, h, w]."""
    G.eval()
    x = synth.make_x(synth.make_sample(h, w, seed=seed))
    with torch.no_grad():
        f, v = M.ExportWrapper(G)(torch.from_numpy(x))
    fo, vo = ort_session(path, threads).run(["flow", "valid_logit"], {"x": x})
    return {"h": h, "w": w, "flow_max_abs_diff_px": float(np.abs(fo - f.numpy()).max()),
            "valid_logit_max_abs_diff": float(np.abs(vo - v.numpy()).max())}


def load_generator(ckpt_path: Path):
    ck = torch.load(ckpt_path, map_location="cpu", weights_only=False)
    cfg = M.ModelConfig.from_dict(ck["model_config"])
    G = M.build_generator(cfg)
    G.load_state_dict(ck["G"])
    return G.eval(), ck


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m linematch_train.export", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--ckpt", required=True, type=Path, help="checkpoint (best.pt or ckpt.pt of a run)")
    p.add_argument("--out", required=True, type=Path, help="ONNX file to write")
    p.add_argument("--tol", type=float, default=1e-4, help="parity tolerance, px (flow) and logit units")
    p.add_argument("--seed", type=int, default=0, help="seed of the random parity-check size")
    p.add_argument("--threads", type=int, default=2)
    a = p.parse_args(argv)
    torch.set_num_threads(a.threads)
    if not a.ckpt.is_file():
        print(f"error: {a.ckpt}: no such checkpoint", file=sys.stderr)
        return 2
    G, ck = load_generator(a.ckpt)
    meta = contract(G.cfg, ck.get("train"), ck.get("iteration"))
    export_onnx(G, a.out, meta)
    k = G.cfg.size_multiple
    rng = np.random.default_rng(a.seed)
    lo, hi = max(1, 128 // k), max(2, 640 // k)  # a random size between ~128 and 640 px
    h, w = int(rng.integers(lo, hi + 1)) * k, int(rng.integers(lo, hi + 1)) * k
    r = parity(G, a.out, h, w, seed=a.seed, threads=a.threads)
    print(f"wrote {a.out} (preset {G.cfg.preset}, size_multiple {k}, iteration {ck.get('iteration')})")
    print(f"parity PyTorch vs ONNX Runtime at {w}x{h}: flow max abs diff {r['flow_max_abs_diff_px']:.3g} px, "
          f"valid_logit {r['valid_logit_max_abs_diff']:.3g}")
    if r["flow_max_abs_diff_px"] > a.tol or r["valid_logit_max_abs_diff"] > a.tol:
        hint = (" (the paper preset regresses absolute flow through tanh x flow_range_px in float32, so a "
                "few float32 ulps of the range; pass a larger --tol knowingly)" if G.cfg.preset == "paper" else "")
        print(f"error: parity above {a.tol}{hint}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
