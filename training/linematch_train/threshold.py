"""Validity head against the ground-truth mask as a function of the logit threshold.

For each checkpoint and threshold: validity IoU, false positives (pixels marked valid
outside the ground truth) and coverage (ground-truth pixels marked valid), both per
ground-truth pixel, pooled over the pixels of the first N samples of a split. The
contract's threshold is 0 (`valid_threshold_logit`); this shows what another would give
(the Rust pipeline sets it with `--valid-threshold` / `gan_refiner.valid_threshold_logit`).

    python -m linematch_train.threshold --dataset /data/zf60 --split val \\
        --ckpt ../models/checkpoints/lm-st-l1-f1.ckpt.pt --thresholds 0,1,2
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from .data import DatasetError, FlowDataset
from .export import load_generator
from .model import pad_to_multiple


def sweep(ckpt: Path, ds: FlowDataset, thresholds: list[float], limit: int = 0) -> list[dict]:
    G, _ = load_generator(ckpt)
    inter = np.zeros(len(thresholds))
    union = np.zeros(len(thresholds))
    fp = np.zeros(len(thresholds))
    gt_n = 0
    n = len(ds) if limit <= 0 else min(limit, len(ds))
    for i in range(n):
        s = ds[i]
        xp, (h, w) = pad_to_multiple(torch.from_numpy(s.x())[None], G.cfg.size_multiple)
        with torch.no_grad():
            _, logit = G(xp)
        lg = logit[0, 0, :h, :w].numpy()
        gt = s.b_valid
        gt_n += int(gt.sum())
        for j, t in enumerate(thresholds):
            v = lg > t
            inter[j] += (v & gt).sum()
            union[j] += (v | gt).sum()
            fp[j] += (v & ~gt).sum()
    g = max(gt_n, 1)
    return [{"threshold": t, "iou": float(inter[j] / max(union[j], 1)), "false_positive": float(fp[j] / g),
             "coverage": float(inter[j] / g), "samples": n} for j, t in enumerate(thresholds)]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m linematch_train.threshold", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--dataset", required=True, type=Path)
    p.add_argument("--split", default="val", choices=["train", "val", "test"])
    p.add_argument("--ckpt", required=True, type=Path, action="append", help="checkpoint (repeatable)")
    p.add_argument("--rough", default="spacetime", choices=["paper", "spacetime"])
    p.add_argument("--thresholds", default="0,0.5,1,2,3", help="comma-separated logit thresholds")
    p.add_argument("--limit", type=int, default=0, help="first N samples of the split (0 = all)")
    p.add_argument("--threads", type=int, default=2)
    a = p.parse_args(argv)
    torch.set_num_threads(max(1, a.threads))
    try:
        thresholds = [float(x) for x in a.thresholds.split(",")]
    except ValueError:
        print(f"error: --thresholds {a.thresholds!r}: not a comma-separated list of numbers", file=sys.stderr)
        return 2
    try:
        ds = FlowDataset(a.dataset, a.split, rough=a.rough)
        for c in a.ckpt:
            if not c.is_file():
                print(f"error: {c}: no such checkpoint", file=sys.stderr)
                return 2
            for r in sweep(c, ds, thresholds, a.limit):
                print(f"{c} threshold {r['threshold']:g}: IoU {r['iou']:.3f}, false positives "
                      f"{100 * r['false_positive']:.2f} %, coverage {100 * r['coverage']:.1f} % "
                      f"({r['samples']} samples)")
    except DatasetError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
