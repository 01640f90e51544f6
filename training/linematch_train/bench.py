"""Timing: seconds per training iteration and ONNX Runtime inference time.

    python -m linematch_train.bench [--preset linematch|paper] [--width W] [--batch 8 --patch 128]
        [--steps 6] [--onnx-size 1024x768] [--threads 2] [--skip-train] [--skip-onnx]

Training: full pix2pix steps (D and G updates, cGAN on) on synthetic patches; the
first step (allocation, kernel set-up) is excluded; prints min and median. Inference:
the untrained generator exported to ONNX (a temp file), run on a W x H input with
`--threads` intra-op threads; prints min and median of --runs runs after one warm-up.
Results depend on the machine's load: `uptime` is printed with them.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

# Before torch starts OpenMP: threads that sleep instead of spinning at barriers. On a shared
# 2-core machine spinning made 2-thread training steps 3-5x slower (see README).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from . import model as M
from . import synth
from .train import train_step


def eager_of(a) -> int:
    """PyTorch eager forward time of the generator described by an exported model."""
    import json

    import onnx

    meta = {p.key: p.value for p in onnx.load(str(a.eager_of), load_external_data=False).metadata_props}
    c = json.loads(meta["linematch.contract"])
    cfg = M.ModelConfig.from_dict(c["model_config"])
    G = M.build_generator(cfg).eval()
    w, h = (int(v) for v in a.onnx_size.lower().split("x"))
    k = cfg.size_multiple
    w, h = -(-w // k) * k, -(-h // k) * k
    x = torch.from_numpy(synth.make_x(synth.make_sample(h, w, seed=3)))
    times = []
    with torch.no_grad():
        M.ExportWrapper(G)(x)  # warm-up
        for _ in range(a.runs):
            t = time.perf_counter()
            M.ExportWrapper(G)(x)
            times.append(time.perf_counter() - t)
    print(f"eager_seconds_min {min(times):.4f}")
    print(f"eager_seconds_median {statistics.median(times):.4f}")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m linematch_train.bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--preset", default="linematch", choices=sorted(M.PRESETS))
    p.add_argument("--width", type=int)
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--patch", type=int, default=128)
    p.add_argument("--steps", type=int, default=6)
    p.add_argument("--gan", type=float, default=1.0)
    p.add_argument("--onnx-size", default="1024x768", help="W x H of the inference benchmark")
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--skip-train", action="store_true")
    p.add_argument("--skip-onnx", action="store_true")
    p.add_argument("--eager-of", type=Path, metavar="MODEL.onnx",
                   help="only time PyTorch eager inference of the architecture in this model's contract "
                        "(weights do not change the cost); prints one line `eager_seconds_min S`")
    a = p.parse_args(argv)
    torch.set_num_threads(a.threads)
    if a.eager_of is not None:
        return eager_of(a)
    torch.manual_seed(0)
    cfg = M.preset_config(a.preset, width=a.width)
    G = M.build_generator(cfg)
    D = M.PatchDiscriminator(G.disc_channels, cfg.d_width, cfg.d_layers)
    print(f"preset {cfg.preset} width {cfg.width}: G {M.count_params(G) / 1e6:.3f} M params, "
          f"D {M.count_params(D) / 1e6:.3f} M; threads {a.threads}; load {os.getloadavg()}")
    if not a.skip_train:
        opt_g = torch.optim.Adam(G.parameters(), lr=2e-4, betas=(0.5, 0.999))
        opt_d = torch.optim.Adam(D.parameters(), lr=2e-4, betas=(0.5, 0.999))
        s = [synth.make_sample(a.patch, a.patch, i) for i in range(a.batch)]
        x = torch.from_numpy(np.concatenate([synth.make_x(si) for si in s]))
        b = torch.from_numpy(np.nan_to_num(np.stack([si["B"] for si in s])))
        v = torch.from_numpy(np.isfinite(np.stack([si["B"] for si in s])).all(1, keepdims=True).astype(np.float32))
        if a.preset == "paper":
            G.cfg.flow_offset_px, G.cfg.flow_range_px = -300.0, 200.0
        times = []
        for i in range(a.steps + 1):
            t = time.perf_counter()
            train_step(G, D, opt_g, opt_d, x, b, v, gan_weight=a.gan)
            if i:
                times.append(time.perf_counter() - t)
        print(f"train step, batch {a.batch} patch {a.patch}, gan {a.gan}: min {min(times):.3f} s, median "
              f"{statistics.median(times):.3f} s over {len(times)} steps; load {os.getloadavg()}")
    if not a.skip_onnx:
        from .export import contract, export_onnx, ort_session

        w, h = (int(t) for t in a.onnx_size.lower().split("x"))
        G.eval()
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "bench.onnx"
            export_onnx(G, path, contract(cfg, None, 0))
            k = cfg.size_multiple
            hp, wp = -(-h // k) * k, -(-w // k) * k
            x = synth.make_x(synth.make_sample(hp, wp, 1))
            for spin in ("1", "0"):
                sess = ort_session(path, a.threads)
                if spin == "0":
                    import onnxruntime as ort

                    so = ort.SessionOptions()
                    so.intra_op_num_threads, so.inter_op_num_threads = a.threads, 1
                    so.add_session_config_entry("session.intra_op.allow_spinning", "0")
                    sess = ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])
                sess.run(None, {"x": x})
                times = []
                for _ in range(a.runs):
                    t = time.perf_counter()
                    sess.run(None, {"x": x})
                    times.append(time.perf_counter() - t)
                print(f"ONNX Runtime {wp}x{hp}, {a.threads} threads, allow_spinning {spin}: min {min(times):.3f} s, "
                      f"median {statistics.median(times):.3f} s over {a.runs} runs; load {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
