"""Dataset reader (layout of `linematch dataset generate`) and random patch sampler.

DATASET/dataset.json lists {"path", "split", ...} samples; each sample folder holds
S_l.png, S_r.png (rgb8), B.exr (+ B_valid.png) ground-truth flow, A.exr (+ A_valid.png)
rough flow of the paper's matcher, A_spacetime.exr (+ _valid.png), optional
edge_band.png, meta.json. Flow EXRs have float32 channels `u`, `v` in px, NaN invalid.

A decoded sample is kept in memory compactly (textures uint8, flows float32, masks
bool): ~25 bytes per pixel, 8.7 MB for 664x524. The contract input x is built per
patch: [A u, A v (0 where invalid), A valid, S_l rgb / 255, S_r rgb / 255].
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROUGH_STEMS = {"paper": "A", "spacetime": "A_spacetime"}


class DatasetError(ValueError):
    """A dataset file is missing or malformed; the message names the file."""


@dataclass
class Sample:
    name: str  # relative path in the dataset, e.g. "train/000000"
    tex: np.ndarray  # uint8 [6, H, W]: S_l rgb, S_r rgb
    a: np.ndarray  # float32 [2, H, W] rough flow, 0 where invalid
    a_valid: np.ndarray  # bool [H, W]
    b: np.ndarray  # float32 [2, H, W] ground truth, 0 where invalid
    b_valid: np.ndarray  # bool [H, W]
    edge: np.ndarray | None  # bool [H, W] within 0.5 mm of an albedo edge, if the dataset has it

    @property
    def shape(self):
        return self.a_valid.shape

    def x(self, y0=0, x0=0, h=None, w=None, gain: float = 1.0) -> np.ndarray:
        """Contract input for a crop: float32 [9, h, w]."""
        H, W = self.shape
        h, w = h or H, w or W
        sl = (slice(y0, y0 + h), slice(x0, x0 + w))
        m = self.a_valid[sl]
        tex = self.tex[(slice(None),) + sl].astype(np.float32) * (gain / 255.0)
        if gain != 1.0:
            tex = np.clip(tex, 0.0, 1.0)
        return np.concatenate([self.a[(slice(None),) + sl], m[None].astype(np.float32), tex]).astype(np.float32)


def read_exr_flow(path: Path) -> np.ndarray:
    """float32 [2, H, W] (u, v) with NaN where invalid."""
    import OpenEXR

    if not path.is_file():
        raise DatasetError(f"{path}: missing")
    try:
        with OpenEXR.File(str(path)) as f:
            ch = f.channels()
            names = {k.split(".")[-1]: k for k in ch}  # accept a layer prefix ("flow.u")
            if "u" not in names or "v" not in names:
                raise DatasetError(f"{path}: expected channels u and v, found {sorted(ch)}")
            u = np.asarray(ch[names["u"]].pixels, np.float32)
            v = np.asarray(ch[names["v"]].pixels, np.float32)
    except DatasetError:
        raise
    except Exception as e:  # OpenEXR raises various types on bad files
        raise DatasetError(f"{path}: cannot read EXR ({e})") from e
    if u.ndim != 2 or u.shape != v.shape:
        raise DatasetError(f"{path}: channels u {u.shape} and v {v.shape} must be equal 2-D images")
    return np.stack([u, v])


def read_png(path: Path, mode: str) -> np.ndarray:
    """mode "RGB" -> uint8 [H, W, 3]; "L" -> uint8 [H, W]."""
    from PIL import Image

    if not path.is_file():
        raise DatasetError(f"{path}: missing")
    try:
        with Image.open(path) as im:
            if mode == "RGB" and im.mode not in ("RGB", "RGBA", "L"):
                raise DatasetError(f"{path}: expected an rgb8 image, found mode {im.mode}")
            return np.asarray(im.convert(mode))
    except DatasetError:
        raise
    except Exception as e:
        raise DatasetError(f"{path}: cannot read PNG ({e})") from e


def _mask(path: Path, shape) -> np.ndarray | None:
    if not path.is_file():
        return None
    m = read_png(path, "L")
    if m.shape != tuple(shape):
        raise DatasetError(f"{path}: size {m.shape[1]}x{m.shape[0]} disagrees with the flow's {shape[1]}x{shape[0]}")
    return m > 127


def load_sample(d: Path, rough: str = "paper", name: str | None = None) -> Sample:
    d = Path(d)
    stem = ROUGH_STEMS.get(rough)
    if stem is None:
        raise ValueError(f"rough must be one of {sorted(ROUGH_STEMS)}, got {rough!r}")
    b = read_exr_flow(d / "B.exr")
    shape = b.shape[1:]
    a = read_exr_flow(d / f"{stem}.exr")
    if a.shape != b.shape:
        raise DatasetError(f"{d / (stem + '.exr')}: size {a.shape[2]}x{a.shape[1]} disagrees with "
                           f"{d / 'B.exr'} ({shape[1]}x{shape[0]})")
    texs = []
    for f in ("S_l.png", "S_r.png"):
        t = read_png(d / f, "RGB")
        if t.shape[:2] != shape:
            raise DatasetError(f"{d / f}: texture size {t.shape[1]}x{t.shape[0]} disagrees with the flow "
                               f"{d / 'B.exr'} ({shape[1]}x{shape[0]})")
        texs.append(t.transpose(2, 0, 1))
    b_valid = np.isfinite(b).all(0)
    bm = _mask(d / "B_valid.png", shape)
    if bm is not None:
        b_valid &= bm
    a_valid = np.isfinite(a).all(0)
    am = _mask(d / f"{stem}_valid.png", shape)
    if am is not None:
        a_valid &= am
    edge = _mask(d / "edge_band.png", shape)
    return Sample(
        name=name or d.name,
        tex=np.ascontiguousarray(np.concatenate(texs)),
        a=np.where(a_valid[None], a, 0.0).astype(np.float32),
        a_valid=a_valid,
        b=np.where(b_valid[None], b, 0.0).astype(np.float32),
        b_valid=b_valid,
        edge=edge,
    )


def read_manifest(root: Path) -> dict:
    p = Path(root) / "dataset.json"
    if not p.is_file():
        raise DatasetError(f"{p}: missing (is {root} a dataset made by `linematch dataset generate`?)")
    try:
        man = json.loads(p.read_text())
    except json.JSONDecodeError as e:
        raise DatasetError(f"{p}: malformed JSON ({e})") from e
    if not isinstance(man.get("samples"), list):
        raise DatasetError(f"{p}: field `samples` must be a list")
    return man


class FlowDataset:
    """The samples of one split, decoded once and cached in memory."""

    def __init__(self, root, split: str = "train", rough: str = "paper", limit: int | None = None):
        self.root = Path(root)
        self.split = split
        self.rough = rough
        man = read_manifest(self.root)
        self.seed = man.get("seed")
        entries = [s for s in man["samples"] if s.get("split") == split]
        if not entries:
            raise DatasetError(f"{self.root / 'dataset.json'}: no samples in split {split!r}")
        if limit:
            entries = entries[:limit]
        self.names = [e["path"] for e in entries]
        self._cache: dict[int, Sample] = {}

    def __len__(self):
        return len(self.names)

    def __getitem__(self, i: int) -> Sample:
        s = self._cache.get(i)
        if s is None:
            s = load_sample(self.root / self.names[i], self.rough, self.names[i])
            self._cache[i] = s
        return s

    def load_all(self):
        for i in range(len(self)):
            self[i]
        return self


class ConcatDataset:
    """The train samples of several datasets as one (e.g. scale 0.5 plus full-size
    samples, or the built-in data plus a cell's own parts); `parts[k]` is the
    dataset index of each sample, for per-dataset patch shares."""

    def __init__(self, datasets: list[FlowDataset]):
        if not datasets:
            raise ValueError("ConcatDataset needs at least one dataset")
        self.datasets = list(datasets)
        self.root = self.datasets[0].root
        self.seed = self.datasets[0].seed
        self.index = [(k, i) for k, d in enumerate(self.datasets) for i in range(len(d))]
        # the first dataset's names stay relative (to `root`), the others' absolute
        self.names = [self.datasets[k].names[i] if k == 0 else str(self.datasets[k].root / self.datasets[k].names[i])
                      for k, i in self.index]
        self.parts = np.array([k for k, _ in self.index])

    def __len__(self):
        return len(self.index)

    def __getitem__(self, i: int) -> Sample:
        k, j = self.index[i]
        return self.datasets[k][j]

    def load_all(self):
        for d in self.datasets:
            d.load_all()
        return self


class PatchSampler:
    """Random crops for training: batches of x [N, 9, p, p], target [N, 2, p, p],
    b_valid [N, 1, p, p], edge [N, 1, p, p] (zeros when the dataset has no edge band).

    Only geometry-preserving augmentation: one photometric gain for both textures of a
    patch (no flips or rotations: they would break the epipolar geometry)."""

    def __init__(self, ds, patch: int = 128, gain: float = 0.0, min_valid: float = 0.1,
                 shares: list[float] | None = None):
        """`ds` a FlowDataset or ConcatDataset; `shares` (ConcatDataset only): the
        fraction of patches drawn from each of its datasets (summing to 1); without
        it every sample is equally likely."""
        self.ds, self.patch, self.gain, self.min_valid = ds, patch, gain, min_valid
        for i in range(len(ds)):
            h, w = ds[i].shape
            if h < patch or w < patch:
                raise DatasetError(f"{ds.root / ds.names[i]}: {w}x{h} is smaller than the patch {patch}")
        self.p = None
        if shares is not None:
            parts = getattr(ds, "parts", None)
            if parts is None or len(shares) != len(ds.datasets):
                raise ValueError("shares need a ConcatDataset with one share per dataset")
            if any(not (0.0 <= f <= 1.0) for f in shares) or abs(sum(shares) - 1.0) > 1e-6:
                raise ValueError(f"shares must lie in [0, 1] and sum to 1, got {shares}")
            counts = np.bincount(parts, minlength=len(shares)).astype(np.float64)
            self.p = np.array([shares[k] / counts[k] for k in parts])
            self.p /= self.p.sum()

    def _pick(self, rng: np.random.Generator) -> int:
        if self.p is None:
            return int(rng.integers(len(self.ds)))
        return int(rng.choice(len(self.ds), p=self.p))

    def batch(self, rng: np.random.Generator, n: int):
        p = self.patch
        xs, bs, vs, es = [], [], [], []
        for _ in range(n):
            for _attempt in range(10):  # prefer crops with some ground truth
                s = self.ds[self._pick(rng)]
                h, w = s.shape
                y0, x0 = int(rng.integers(h - p + 1)), int(rng.integers(w - p + 1))
                bv = s.b_valid[y0:y0 + p, x0:x0 + p]
                if bv.mean() >= self.min_valid:
                    break
            g = 1.0 + self.gain * (2.0 * rng.random() - 1.0) if self.gain > 0 else 1.0
            xs.append(s.x(y0, x0, p, p, gain=g))
            bs.append(s.b[:, y0:y0 + p, x0:x0 + p])
            vs.append(bv[None])
            es.append((s.edge[y0:y0 + p, x0:x0 + p] if s.edge is not None else np.zeros((p, p), bool))[None])
        f = np.float32
        return (np.stack(xs), np.stack(bs).astype(f), np.stack(vs).astype(f), np.stack(es).astype(f))
