"""Train a LineMatchGAN refiner.

    python -m linematch_train.train --dataset D --out RUN_DIR [--preset linematch|paper]
        [--rough paper|spacetime] [--iterations N] [--minutes M] [--resume] ...

Writes RUN_DIR/ckpt.pt (every --ckpt-every iterations, and at exit or SIGTERM),
RUN_DIR/best.pt (best validation EPE), RUN_DIR/log.jsonl (progress and validation
records, one JSON object a line) and RUN_DIR/curves.png.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

# Before torch starts OpenMP: threads that sleep instead of spinning at barriers. On a shared
# 2-core machine spinning made 2-thread training steps 3-5x slower (see README).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402
import torch  # noqa: E402
import torch.nn.functional as F

from . import model as M
from .data import ConcatDataset, FlowDataset, PatchSampler

BEST_METRICS = ("model_all", "model_common")


def git_revision() -> str | None:
    try:
        here = Path(__file__).resolve().parent
        rev = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=here, capture_output=True,
                             text=True, timeout=5)
        if rev.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "."], cwd=here, capture_output=True,
                               text=True, timeout=5)
        return rev.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except Exception:
        return None


def parse_args(argv=None):
    p = argparse.ArgumentParser(prog="python -m linematch_train.train", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--dataset", required=True, type=Path, help="dataset folder (with dataset.json)")
    p.add_argument("--out", required=True, type=Path, help="run folder (checkpoints, log, curves)")
    p.add_argument("--resume", action="store_true", help="continue from RUN_DIR/ckpt.pt (model, optimisers, "
                   "iteration, RNG); the model options then come from the checkpoint")
    p.add_argument("--init", type=Path, metavar="CKPT",
                   help="fine-tune: start from the weights and model config of this checkpoint (best.pt or "
                        "ckpt.pt of a run, e.g. models/checkpoints/*.ckpt.pt) with fresh optimisers at iteration 0; "
                        "--preset and the architecture options are then ignored")
    p.add_argument("--add-train", type=Path, action="append", default=[], metavar="DIR",
                   help="another dataset whose train split joins the training set (repeatable), e.g. full-size "
                        "samples beside scale-0.5 ones, or a cell's own parts; validation stays on --dataset")
    p.add_argument("--add-train-share", type=float, default=None, metavar="F",
                   help="fraction of the training patches drawn from the --add-train datasets together, 0-1 "
                        "(split between them by sample count); default: every sample equally likely")
    p.add_argument("--preset", default="linematch", choices=sorted(M.PRESETS))
    p.add_argument("--rough", default="paper", choices=["paper", "spacetime"], help="which rough flow A to feed")
    p.add_argument("--width", type=int, help="U-Net base width (preset default: linematch 16, paper 64)")
    p.add_argument("--depth", type=int, help="U-Net levels; size_multiple = 2**depth")
    p.add_argument("--d-width", type=int, help="discriminator base width")
    p.add_argument("--residual-scale", type=float, help="linematch: px per unit of network output")
    p.add_argument("--fill-order", type=int, choices=[0, 1],
                   help="linematch: hole fill of the classical base, 1 = plane pyramid (default), 0 = push-pull")
    p.add_argument("--gan", type=float, default=1.0, help="weight of the cGAN term (0 = off, pure L1 + BCE)")
    p.add_argument("--l1", type=float, default=100.0, help="lambda of the L1 term (px), relative to the cGAN term")
    p.add_argument("--valid-weight", type=float, default=1.0, help="weight of the validity BCE")
    p.add_argument("--lr", type=float, default=2e-4)
    p.add_argument("--lr-decay-start", type=float, default=1.0,
                   help="fraction of --iterations after which the learning rate decays linearly to 0 at "
                   "--iterations (pix2pix's schedule: 0.5); 1.0 = constant (the default). It counts "
                   "iterations, not --minutes: set --iterations to what the time budget reaches")
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--patch", type=int, default=128, help="crop size, a multiple of size_multiple")
    p.add_argument("--aug-gain", type=float, default=0.05,
                   help="photometric gain range +-g applied to both textures of a patch alike (0 = none)")
    p.add_argument("--iterations", type=int, default=20000, help="total iterations (counting resumed ones)")
    p.add_argument("--minutes", type=float, default=None, help="time budget of this invocation; stops cleanly")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=2, help="torch CPU threads")
    p.add_argument("--log-every", type=int, default=20)
    p.add_argument("--ckpt-every", type=int, default=500)
    p.add_argument("--val-every", type=int, default=500)
    p.add_argument("--val-samples", type=int, default=0, help="validate on the first N val samples (0 = all)")
    p.add_argument("--best-metric", default="model_all", choices=BEST_METRICS)
    p.add_argument("--limit-train", type=int, default=0, help="use only the first N train samples (0 = all)")
    args = p.parse_args(argv)
    if not 0.0 <= args.lr_decay_start <= 1.0:
        p.error(f"--lr-decay-start {args.lr_decay_start} is outside [0, 1]")
    return args


# -----------------------------------------------------------------------------
# losses and evaluation


def l1_px(flow, target, valid):
    """Mean absolute error in px over ground-truth-valid pixels and both channels."""
    return ((flow - target).abs() * valid).sum() / (2.0 * valid.sum()).clamp_min(1.0)


def lr_factor(it: int, iterations: int, decay_start: float) -> float:
    """Learning-rate multiplier at iteration `it`: 1 until `decay_start * iterations`, then linear
    to 0 at `iterations` (pix2pix's constant-then-linear schedule). `decay_start >= 1` = constant."""
    if decay_start >= 1.0 or iterations <= 0:
        return 1.0
    start = decay_start * iterations
    if it <= start:
        return 1.0
    return max(0.0, (iterations - it) / max(iterations - start, 1e-9))


def gan_loss(logits, real: bool):
    return F.binary_cross_entropy_with_logits(logits, torch.full_like(logits, 1.0 if real else 0.0))


def train_step(G, D, opt_g, opt_d, x, target, valid, l1_weight=100.0, valid_weight=1.0, gan_weight=1.0) -> dict:
    """One pix2pix step: update D on (real, fake), then G on lambda*L1(px) + BCE(validity) + cGAN."""
    r = G.run(x)
    flow, logit = r["flow"], r["valid_logit"]
    loss_d = torch.zeros(())
    g_adv = torch.zeros(())
    if gan_weight > 0:
        for p_ in D.parameters():
            p_.requires_grad_(True)
        real = G.disc_input(r, target, valid).detach()
        fake = G.disc_input(r, flow.detach(), valid).detach()
        loss_d = 0.5 * (gan_loss(D(real), True) + gan_loss(D(fake), False))
        opt_d.zero_grad(set_to_none=True)
        loss_d.backward()
        opt_d.step()
        for p_ in D.parameters():
            p_.requires_grad_(False)
        g_adv = gan_loss(D(G.disc_input(r, flow, valid)), True)
    l1 = l1_px(flow, target, valid)
    bce = F.binary_cross_entropy_with_logits(logit, valid)
    loss_g = l1_weight * l1 + valid_weight * bce + gan_weight * g_adv
    opt_g.zero_grad(set_to_none=True)
    loss_g.backward()
    opt_g.step()
    return {"loss_g": float(loss_g.detach()), "l1_px": float(l1.detach()), "bce_valid": float(bce.detach()),
            "gan_g": float(g_adv.detach()), "loss_d": float(loss_d.detach())}


class EpeAccumulator:
    """Pixel-pooled end-point errors over a set of images."""

    def __init__(self):
        self.sums: dict[str, float] = {}
        self.counts: dict[str, int] = {}

    def add(self, key, epe: torch.Tensor, mask: torch.Tensor):
        self.sums[key] = self.sums.get(key, 0.0) + float(epe[mask].double().sum())
        self.counts[key] = self.counts.get(key, 0) + int(mask.sum())

    def result(self) -> dict:
        return {k: (self.sums[k] / self.counts[k] if self.counts[k] else None) for k in self.sums}


@torch.no_grad()
def evaluate(G, ds: FlowDataset, max_samples: int = 0) -> dict:
    """EPE (px) on full images of a split, for the rough input A, the classical base and the model.

    `common`: pixels valid in B and in A; `all`: all B-valid pixels (A has no value in its
    holes, so the rough input has only `common`, and `rough_coverage` = |common| / |all|);
    `edge`: B-valid pixels in the edge band (where the dataset has one)."""
    was_training = G.training
    G.eval()
    cfg = G.cfg
    base_mod = G.base if cfg.preset == "linematch" else M.ClassicalBase(M.ModelConfig())
    acc = EpeAccumulator()
    valid_hits = valid_total = 0
    n = len(ds) if not max_samples else min(max_samples, len(ds))
    for i in range(n):
        s = ds[i]
        x = torch.from_numpy(s.x())[None]
        xp, (h, w) = M.pad_to_multiple(x, cfg.size_multiple)
        flow, logit = G(xp)
        flow, logit = flow[..., :h, :w], logit[..., :h, :w]
        base = base_mod(xp[:, 0:2] * xp[:, 2:3], xp[:, 2:3])["base"][..., :h, :w]
        b = torch.from_numpy(s.b)
        bv = torch.from_numpy(s.b_valid)
        common = bv & torch.from_numpy(s.a_valid)

        def epe(f):
            return ((f[0] - b) ** 2).sum(0).sqrt()

        e_rough, e_base, e_model = epe(x[:, 0:2]), epe(base), epe(flow)
        acc.add("rough_common", e_rough, common)
        acc.add("base_common", e_base, common)
        acc.add("model_common", e_model, common)
        acc.add("base_all", e_base, bv)
        acc.add("model_all", e_model, bv)
        if s.edge is not None:
            eb = torch.from_numpy(s.edge) & bv
            ec = eb & common
            acc.add("rough_edge_common", e_rough, ec)
            acc.add("base_edge", e_base, eb)
            acc.add("model_edge", e_model, eb)
        valid_hits += int(((logit[0, 0] > 0) == bv).sum())
        valid_total += bv.numel()
    r = acc.result()
    r["rough_coverage"] = acc.counts["rough_common"] / max(acc.counts["model_all"], 1)
    r["valid_accuracy"] = valid_hits / max(valid_total, 1)
    r["samples"] = n
    G.train(was_training)
    return r


# -----------------------------------------------------------------------------
# checkpoints and curves


def save_atomic(obj, path: Path):
    tmp = path.with_name(path.name + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def plot_curves(run_dir: Path, log_path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    it, l1, vit, val = [], [], [], {}
    for line in log_path.read_text().splitlines():
        rec = json.loads(line)
        if rec.get("kind") == "train":
            it.append(rec["iter"])
            l1.append(rec["l1_px"])
        elif rec.get("kind") == "val":
            vit.append(rec["iter"])
            for k in ("rough_common", "base_common", "model_common", "base_all", "model_all"):
                val.setdefault(k, []).append(rec["val"].get(k))
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    if it:
        ax[0].plot(it, l1, lw=0.8)
    ax[0].set_yscale("log")
    ax[0].set_xlabel("iteration")
    ax[0].set_ylabel("train L1 (px, GT-valid pixels)")
    ax[0].grid(alpha=0.3)
    styles = {"rough_common": "k:", "base_common": "b--", "model_common": "b-", "base_all": "r--", "model_all": "r-"}
    for k, ys in val.items():
        pts = [(a, b) for a, b in zip(vit, ys) if b is not None]
        if pts:
            ax[1].plot(*zip(*pts), styles[k], label=k, marker="." if len(pts) < 30 else None)
    ax[1].set_yscale("log")
    ax[1].set_xlabel("iteration")
    ax[1].set_ylabel("val EPE (px)")
    ax[1].grid(alpha=0.3)
    if val:
        ax[1].legend(fontsize=8)
    fig.tight_layout()
    tmp = run_dir / "curves.tmp.png"
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, run_dir / "curves.png")


# -----------------------------------------------------------------------------
# main loop


def main(argv=None) -> int:
    args = parse_args(argv)
    torch.set_num_threads(max(1, args.threads))
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path, best_path, log_path = out / "ckpt.pt", out / "best.pt", out / "log.jsonl"

    if args.resume and args.init:
        print("error: --resume and --init exclude each other (resume continues a run, init starts one)",
              file=sys.stderr)
        return 2
    ckpt = None
    if args.resume:
        if not ckpt_path.is_file():
            print(f"error: --resume but {ckpt_path} does not exist", file=sys.stderr)
            return 2
        ckpt = torch.load(ckpt_path, map_location="cpu", weights_only=False)

    if args.add_train_share is not None and not (args.add_train and 0.0 <= args.add_train_share <= 1.0):
        print("error: --add-train-share needs --add-train and a value in [0, 1]", file=sys.stderr)
        return 2
    init = None
    if args.init:
        if not args.init.is_file():
            print(f"error: --init {args.init}: no such checkpoint", file=sys.stderr)
            return 2
        init = torch.load(args.init, map_location="cpu", weights_only=False)
        if not isinstance(init, dict) or "G" not in init or "model_config" not in init:
            print(f"error: --init {args.init}: not a training checkpoint (no G / model_config)", file=sys.stderr)
            return 2

    main_ds = FlowDataset(args.dataset, "train", args.rough, args.limit_train or None).load_all()
    if args.add_train:
        train_ds = ConcatDataset([main_ds] + [FlowDataset(d, "train", args.rough).load_all()
                                              for d in args.add_train])
    else:
        train_ds = main_ds
    try:
        val_ds = FlowDataset(args.dataset, "val", args.rough)
    except ValueError as e:
        print(f"warning: no validation ({e})")
        val_ds = None

    if ckpt is not None or init is not None:
        cfg = M.ModelConfig.from_dict((ckpt or init)["model_config"])
    else:
        cfg = M.preset_config(args.preset, width=args.width, depth=args.depth, d_width=args.d_width,
                              residual_scale_px=args.residual_scale, fill_order=args.fill_order)
        if cfg.preset == "paper":  # fixed affine map of the flow range seen in training, with a margin
            vals = np.concatenate([s.b[:, s.b_valid].ravel() for s in (train_ds[i] for i in range(len(train_ds)))])
            lo, hi = float(vals.min()), float(vals.max())
            cfg.flow_offset_px = 0.5 * (lo + hi)
            cfg.flow_range_px = max(0.5 * (hi - lo) * 1.25, 1.0)
    if args.patch % cfg.size_multiple:
        print(f"error: --patch {args.patch} must be a multiple of size_multiple {cfg.size_multiple}", file=sys.stderr)
        return 2

    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    G = M.build_generator(cfg)
    D = M.PatchDiscriminator(G.disc_channels, cfg.d_width, cfg.d_layers)
    opt_g = torch.optim.Adam(G.parameters(), lr=args.lr, betas=(0.5, 0.999))
    opt_d = torch.optim.Adam(D.parameters(), lr=args.lr, betas=(0.5, 0.999))
    it, best, elapsed_before = 0, math.inf, 0.0
    if init is not None:
        G.load_state_dict(init["G"])
        if "D" in init:
            D.load_state_dict(init["D"])
        print(f"initialised from {args.init} (its iteration {init.get('iteration')}); fresh optimisers")
    if ckpt is not None:
        G.load_state_dict(ckpt["G"])
        D.load_state_dict(ckpt["D"])
        opt_g.load_state_dict(ckpt["opt_g"])
        opt_d.load_state_dict(ckpt["opt_d"])
        it, best = ckpt["iteration"], ckpt.get("best", math.inf)
        elapsed_before = ckpt.get("train_seconds", 0.0)
        before = ckpt.get("train", {}).get("args", {})
        for k in ("lr", "lr_decay_start", "iterations"):
            if k in before and before[k] != str(getattr(args, k)):
                print(f"warning: --resume with {k} {getattr(args, k)} (the checkpoint's run had {before[k]}): "
                      "the learning-rate schedule follows this command line", file=sys.stderr)
        rng.bit_generator.state = ckpt["numpy_rng"]
        torch.set_rng_state(ckpt["torch_rng"])
        print(f"resumed {ckpt_path} at iteration {it}")
    shares = None
    if args.add_train_share is not None:  # the added datasets share their fraction by sample count
        added = train_ds.datasets[1:]
        n_added = sum(len(d) for d in added)
        shares = [1.0 - args.add_train_share] + [args.add_train_share * len(d) / n_added for d in added]
    sampler = PatchSampler(train_ds, args.patch, gain=args.aug_gain, shares=shares)
    git = git_revision()
    print(f"preset {cfg.preset} rough {args.rough}: G {M.count_params(G) / 1e6:.3f} M params, "
          f"D {M.count_params(D) / 1e6:.3f} M; {len(train_ds)} train samples, "
          f"{len(val_ds) if val_ds else 0} val; batch {args.batch} patch {args.patch}; "
          f"size_multiple {cfg.size_multiple}; threads {torch.get_num_threads()}", flush=True)

    stop = {"signal": None}

    def on_signal(signum, _frame):
        stop["signal"] = signum

    old_handlers = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}

    def state(kind: str) -> dict:
        return {
            "kind": kind, "model_config": cfg.to_dict(), "G": G.state_dict(), "D": D.state_dict(),
            "opt_g": opt_g.state_dict(), "opt_d": opt_d.state_dict(), "iteration": it, "best": best,
            "numpy_rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
            "train_seconds": elapsed_before + (time.time() - t_start),
            "train": {"dataset": str(args.dataset), "dataset_seed": train_ds.seed, "samples": len(train_ds),
                      "added_datasets": [{"dataset": str(d.root), "dataset_seed": d.seed, "samples": len(d)}
                                         for d in getattr(train_ds, "datasets", [])[1:]],
                      "init": str(args.init) if args.init else None,
                      "split": "train", "rough": args.rough, "args": {k: str(v) for k, v in vars(args).items()},
                      "git": git},
        }

    def log(rec: dict):
        with open(log_path, "a") as f:
            f.write(json.dumps(rec) + "\n")

    def validate():
        nonlocal best
        if val_ds is None:
            return
        t0 = time.time()
        r = evaluate(G, val_ds, args.val_samples)
        log({"kind": "val", "iter": it, "val": r, "seconds": time.time() - t0})
        paused["s"] += time.time() - t0
        metric = r.get(args.best_metric)

        def f(k):
            v = r.get(k)
            return "  -   " if v is None else f"{v:.4f}"

        print(f"val it {it}: EPE common rough {f('rough_common')} base {f('base_common')} model "
              f"{f('model_common')} | all base {f('base_all')} model {f('model_all')} | coverage "
              f"{r['rough_coverage']:.3f} valid-acc {r['valid_accuracy']:.4f} ({time.time() - t0:.1f} s)", flush=True)
        if metric is not None and metric < best:
            best = metric
            save_atomic(state("best"), best_path)
        plot_curves(out, log_path)
        plotted["it"] = it

    t_start = time.time()
    paused = {"s": 0.0}  # validation seconds inside the current logging window
    plotted = {"it": None}
    sums = {}
    G.train()
    D.train()
    if it == 0 and val_ds is not None:
        validate()  # the untrained model: the classical base (linematch)
    t_log, it_log = time.time(), it
    paused["s"] = 0.0
    reason = "iterations"
    while it < args.iterations:
        if stop["signal"] is not None:
            reason = f"signal {stop['signal']}"
            break
        if args.minutes is not None and time.time() - t_start > 60.0 * args.minutes:
            reason = "time budget"
            break
        xb, tb, vb, _eb = (torch.from_numpy(a) for a in sampler.batch(rng, args.batch))
        lr_now = args.lr * lr_factor(it, args.iterations, args.lr_decay_start)
        for opt in (opt_g, opt_d):
            for group in opt.param_groups:
                group["lr"] = lr_now
        losses = train_step(G, D, opt_g, opt_d, xb, tb, vb, args.l1, args.valid_weight, args.gan)
        it += 1
        for k, v in losses.items():
            sums[k] = sums.get(k, 0.0) + v
        if it % args.log_every == 0 or it == args.iterations:
            n = it - it_log
            dt = time.time() - t_log - paused["s"]
            rec = {"kind": "train", "iter": it, **{k: v / max(n, 1) for k, v in sums.items()},
                   "it_per_s": n / max(dt, 1e-9), "s_per_it": dt / max(n, 1), "lr": lr_now, "time": time.time()}
            log(rec)
            print(f"it {it:6d} | {rec['it_per_s']:.2f} it/s ({rec['s_per_it']:.3f} s/it) | loss_g "
                  f"{rec['loss_g']:.4f} l1 {rec['l1_px']:.4f} px bce {rec['bce_valid']:.4f} gan_g "
                  f"{rec['gan_g']:.3f} d {rec['loss_d']:.3f}", flush=True)
            t_log, it_log, sums = time.time(), it, {}
            paused["s"] = 0.0
        if val_ds is not None and it % args.val_every == 0:
            validate()
        if it % args.ckpt_every == 0:
            t0 = time.time()
            save_atomic(state("ckpt"), ckpt_path)
            paused["s"] += time.time() - t0
    if val_ds is not None and (it % args.val_every != 0) and reason in ("iterations", "time budget"):
        validate()
    save_atomic(state("ckpt"), ckpt_path)
    if not best_path.exists():  # no validation split: the last state is the best we know
        save_atomic(state("best"), best_path)
    if log_path.exists() and plotted["it"] != it:
        plot_curves(out, log_path)
    for s_, h in old_handlers.items():
        signal.signal(s_, h)
    print(f"stopped at iteration {it} ({reason}); saved {ckpt_path}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
