"""Synthetic samples in the dataset layout, for tests, the Rust fixture and smoke runs.

Not a simulator: a smooth flow field on an elliptical object (a slanted plane plus
bumps, u around -300 px as on the real rig), rough flow A = B + noise + a bias at
albedo edges, with holes where the albedo is dark, and a texture pair in which the
right image is the left one warped by the flow. Enough to exercise shapes, losses,
the loader and the export, not to judge accuracy.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def _smooth_noise(rng, h, w, cells):
    """Bilinearly upsampled random grid in [0, 1], [h, w]."""
    gh, gw = cells + 2, max(2, int(round(cells * w / max(h, 1)))) + 2
    g = rng.random((gh, gw))
    ys = np.linspace(0, gh - 1.001, h)
    xs = np.linspace(0, gw - 1.001, w)
    y0, x0 = ys.astype(int), xs.astype(int)
    fy, fx = (ys - y0)[:, None], (xs - x0)[None, :]
    a = g[y0][:, x0]
    b = g[y0][:, x0 + 1]
    c = g[y0 + 1][:, x0]
    d = g[y0 + 1][:, x0 + 1]
    return (a * (1 - fy) * (1 - fx) + b * (1 - fy) * fx + c * fy * (1 - fx) + d * fy * fx).astype(np.float64)


def make_sample(h: int, w: int, seed: int = 0, noise_px: float = 0.03) -> dict:
    """One synthetic sample: textures uint8 [H, W, 3] x2, flows [2, H, W] float32 with NaN invalid."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    cy, cx = h * (0.45 + 0.1 * rng.random()), w * (0.45 + 0.1 * rng.random())
    ry, rx = h * (0.32 + 0.1 * rng.random()), w * (0.32 + 0.1 * rng.random())
    obj = ((yy - cy) / ry) ** 2 + ((xx - cx) / rx) ** 2 < 1.0
    # flow: slanted plane + bumps (px), v small (rectification is imperfect)
    u = (-300.0 + 40 * rng.standard_normal() + 0.05 * (xx - cx) + 0.02 * (yy - cy)
         + 3.0 * _smooth_noise(rng, h, w, 3))
    v = 0.5 + 0.01 * (xx - cx) + 0.3 * _smooth_noise(rng, h, w, 2)
    b = np.stack([u, v]).astype(np.float32)
    b[:, ~obj] = np.nan
    # albedo: smooth blobs, dark spots (where the line matcher loses the line)
    alb = 0.25 + 0.7 * _smooth_noise(rng, h, w, 6)
    dark = _smooth_noise(rng, h, w, 5) > 0.78
    alb[dark] *= 0.08
    edges = np.zeros((h, w), bool)
    edges[1:-1, 1:-1] = (np.abs(np.diff(dark.astype(np.int8), axis=0))[:-1, 1:-1]
                         | np.abs(np.diff(dark.astype(np.int8), axis=1))[1:-1, :-1]) > 0
    band = np.zeros_like(edges)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            band |= np.roll(np.roll(edges, dy, 0), dx, 1)
    band &= obj
    tint = 0.7 + 0.3 * rng.random(3)
    shade = np.where(obj, 1.0, 0.15)
    tex_l = np.clip(alb[..., None] * tint[None, None] * shade[..., None] * 255 + rng.normal(0, 1.0, (h, w, 3)), 0, 255)
    # right image: S_r(x + u, y + v) = S_l(x, y); approximated by pulling S_l at x - u(x)
    uf = np.where(obj, u, np.nanmean(u[obj]) if obj.any() else -300.0)
    vf = np.where(obj, v, 0.0)
    sx = np.clip(np.round(xx - (uf - np.round(uf.mean()))).astype(int), 0, w - 1)
    sy = np.clip(np.round(yy - vf).astype(int), 0, h - 1)
    tex_r = np.clip(tex_l[sy, sx] + rng.normal(0, 1.0, (h, w, 3)), 0, 255)
    # rough flow: noise, a bias at albedo edges, holes at dark albedo and a few outliers
    a = b + rng.normal(0, noise_px, b.shape).astype(np.float32)
    a[0][band] += 0.15
    a[:, dark] = np.nan
    a_sp = b + rng.normal(0, noise_px * 0.7, b.shape).astype(np.float32)
    a_sp[:, dark] = np.nan
    return {
        "S_l": tex_l.astype(np.uint8), "S_r": tex_r.astype(np.uint8),
        "B": b, "A": a.astype(np.float32), "A_spacetime": a_sp.astype(np.float32), "edge_band": band,
    }


def make_x(sample: dict, rough: str = "A") -> np.ndarray:
    """The contract input x [1, 9, H, W] float32 for a sample made by make_sample."""
    a = sample[rough]
    valid = np.isfinite(a).all(0)
    x = np.concatenate([
        np.where(valid[None], a, 0.0), valid[None].astype(np.float32),
        sample["S_l"].transpose(2, 0, 1) / 255.0, sample["S_r"].transpose(2, 0, 1) / 255.0,
    ]).astype(np.float32)
    return x[None]


def write_exr(path: Path, u: np.ndarray, v: np.ndarray) -> None:
    import OpenEXR

    hdr = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(hdr, {"u": np.ascontiguousarray(u, np.float32), "v": np.ascontiguousarray(v, np.float32)}).write(str(path))


def write_png(path: Path, arr: np.ndarray) -> None:
    from PIL import Image

    Image.fromarray(np.ascontiguousarray(arr)).save(str(path))


def write_sample(d: Path, s: dict) -> None:
    d.mkdir(parents=True, exist_ok=True)
    write_png(d / "S_l.png", s["S_l"])
    write_png(d / "S_r.png", s["S_r"])
    for stem in ("B", "A", "A_spacetime"):
        f = s[stem]
        write_exr(d / f"{stem}.exr", f[0], f[1])
        write_png(d / f"{stem}_valid.png", (np.isfinite(f).all(0) * 255).astype(np.uint8))
    write_png(d / "edge_band.png", (s["edge_band"] * 255).astype(np.uint8))
    (d / "meta.json").write_text(json.dumps({"object": "synthetic", "rough_flow_method": "paper"}))


def write_dataset(root: Path, h: int = 96, w: int = 128, splits=(("train", 3), ("val", 1), ("test", 1)),
                  seed: int = 0) -> Path:
    """A small dataset in the layout of `linematch dataset generate`."""
    root = Path(root)
    samples = []
    i = 0
    for split, n in splits:
        for _ in range(n):
            rel = f"{split}/{i:06d}"
            write_sample(root / rel, make_sample(h, w, seed * 1000 + i))
            samples.append({"path": rel, "split": split, "object": "synthetic"})
            i += 1
    (root / "dataset.json").write_text(json.dumps({"samples": samples, "width": w, "height": h, "seed": seed}))
    return root
