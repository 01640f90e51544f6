"""LineMatchGAN: generator, discriminator and in-graph preprocessing, in one file.

The generator maps the contract input x [N, 9, H, W] to (flow [N, 2, H, W] in px,
valid_logit [N, 1, H, W]). Channels of x: 0,1 = rough flow A (u, v) in px with invalid
pixels set to 0; 2 = validity of A (1/0); 3-5 = S_l rgb / 255; 6-8 = S_r rgb / 255.
Everything between x and the outputs lives in the graph, so the ONNX model needs no
pre- or post-processing on the Rust side (besides padding H, W to `size_multiple`).

Two presets (ModelConfig.preset):
  paper      the paper's pix2pix mapping: X = [A mapped to [-1, 1] by a fixed affine
             map, S_l, S_r], U-Net with transposed-conv upsampling and BatchNorm, tanh
             output mapped back to absolute px (plus a validity logit channel).
  linematch  residual refinement: base = hole-filled, lightly smoothed A (local plane
             fit by normalised Gaussian convolution, push-pull fill in holes); the
             U-Net sees residual features and outputs a correction, flow = base +
             residual_scale_px * out. The last conv is zero-initialised, so an
             untrained model *is* the classical filter/fill.
Both use a MobileNetV2 inverted residual block after each down/up convolution, and a
PatchGAN discriminator conditioned on the input (70x70 receptive field with 3 layers).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import torch
import torch.nn as nn
import torch.nn.functional as F

CHANNELS = ["A_u_px", "A_v_px", "A_valid", "S_l_r", "S_l_g", "S_l_b", "S_r_r", "S_r_g", "S_r_b"]
EPS = 1e-6


# -----------------------------------------------------------------------------
# config


@dataclass
class ModelConfig:
    preset: str = "linematch"  # "linematch" | "paper"
    width: int = 16  # U-Net base width (paper: 64)
    depth: int = 4  # stride-2 levels; size_multiple = 2**depth
    expand: int = 2  # inverted-residual expansion ratio (MobileNetV2 uses 6)
    head_width: int = 8  # linematch: channels of the full-resolution head conv
    d_width: int = 16  # discriminator base width (paper: 64)
    d_layers: int = 3  # PatchGAN layers: 3 gives the 70x70 receptive field
    # linematch preset: classical base and features
    residual_scale_px: float = 0.5  # px per unit of network output
    valid_residual_scale: float = 4.0  # logit units per unit of network output
    residual_feature_scale: float = 10.0  # (A - base) * this, as an input feature
    grad_feature_scale: float = 5.0  # finite differences of base * this
    feature_clip: float = 5.0  # features are clamped to +-this
    nc_sigma_px: float = 1.0  # normalised Gaussian convolution sigma
    nc_radius: int = 2  # its kernel radius (5x5)
    base_order: int = 1  # 0: normalised average; 1: local plane fit
    nc_min_weight: float = 0.3  # kernel coverage above which the NC fit is used fully
    fill_levels: int = 8  # push-pull pyramid levels (1/256 at 8)
    # hole fill of order 1 (0: push-pull only, the models trained before it): a pyramid of
    # Gaussian-weighted moments of A (binomial 5-tap, stride 2 per level; moments about each
    # node, so exact in float32), a plane fitted at every node (sigma 1, 2.2, 4.6, 9.2 px at
    # levels 1-4), blended coarse to fine over the push-pull fill where a node's fit has
    # support and is well conditioned (bilinear upsampling of plane samples is exact for a plane)
    fill_order: int = 1
    fill_plane_levels: int = 4  # needs image sizes divisible by 2**levels (size_multiple)
    fill_min_weight: float = 0.05  # kernel coverage at which a fill scale is used fully
    valid_init_threshold: float = 0.25  # initial valid_logit > 0 where coverage > this
    valid_init_gain: float = 12.0
    # paper preset: A_norm = (A - flow_offset_px) / flow_range_px; flow = tanh * range + offset
    flow_offset_px: float = 0.0
    flow_range_px: float = 512.0
    dropout: float = 0.5  # pix2pix dropout in the three innermost decoder levels

    @property
    def size_multiple(self) -> int:
        return 2**self.depth

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "ModelConfig":
        names = {f.name for f in fields(cls)}
        kw = {k: v for k, v in d.items() if k in names}
        kw.setdefault("fill_order", 0)  # configs from before the order-1 fill had push-pull only
        return cls(**kw)


PRESETS = {
    "linematch": dict(preset="linematch"),
    # pix2pix unet_128 layout (7 levels, bottleneck 1x1 on a 128 patch), ngf = ndf = 64
    "paper": dict(preset="paper", width=64, depth=7, d_width=64),
}


def preset_config(preset: str, **overrides) -> ModelConfig:
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r} (choose from {sorted(PRESETS)})")
    d = dict(PRESETS[preset])
    d.update({k: v for k, v in overrides.items() if v is not None})
    return ModelConfig(**d)


# -----------------------------------------------------------------------------
# building blocks


class InvertedResidual(nn.Module):
    """MobileNetV2 block: 1x1 expand, ReLU6, 3x3 depthwise, ReLU6, 1x1 project, + skip."""

    def __init__(self, c: int, expand: int, norm: bool):
        super().__init__()
        h = c * expand

        def bn(n):
            return nn.BatchNorm2d(n) if norm else nn.Identity()

        self.body = nn.Sequential(
            nn.Conv2d(c, h, 1, bias=not norm), bn(h), nn.ReLU6(inplace=True),
            nn.Conv2d(h, h, 3, padding=1, groups=h, bias=not norm), bn(h), nn.ReLU6(inplace=True),
            nn.Conv2d(h, c, 1, bias=not norm), bn(c),
        )

    def forward(self, x):  # [N, c, H, W] -> [N, c, H, W]
        return x + self.body(x)


def plane_from_moments(m, f, fx, fy):
    """Weighted least-squares plane from moments about a centre: m [N, 6, ...] = sums of w,
    wx, wy, wxx, wxy, wyy; f, fx, fy [N, C, ...] = sums of wf, wxf, wyf. -> (the plane's value
    at the centre, the weighted mean f0, det of the weighted position covariance; small det =
    ill conditioned, the plane is then meaningless and callers weight it out)."""
    Wc = m[:, 0:1].clamp_min(EPS)
    mx, my = m[:, 1:2] / Wc, m[:, 2:3] / Wc
    sxx = m[:, 3:4] / Wc - mx * mx
    sxy = m[:, 4:5] / Wc - mx * my
    syy = m[:, 5:6] / Wc - my * my
    f0 = f / Wc
    gx = fx / Wc - mx * f0
    gy = fy / Wc - my * f0
    det = sxx * syy - sxy * sxy
    detc = det.clamp_min(EPS)
    bx = (syy * gx - sxy * gy) / detc
    by = (sxx * gy - sxy * gx) / detc
    return f0 - bx * mx - by * my, f0, det


class ClassicalBase(nn.Module):
    """The classical fill/filter of A, with no learned parameters.

    base = where A's Gaussian weight (coverage) is enough: a local plane fit of A by
    normalised Gaussian convolution (sigma 1 px, 5x5); elsewhere a push-pull fill
    (binomial pyramid of A*valid and valid, then coarse-to-fine upsampling). All is
    computed relative to the image's mean valid flow (exact for constants, and it keeps
    float32 rounding of ~300 px flows out of the filters).
    """

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        r, s = cfg.nc_radius, cfg.nc_sigma_px
        t = torch.arange(-r, r + 1, dtype=torch.float64)
        ys, xs = torch.meshgrid(t, t, indexing="ij")
        g = torch.exp(-(xs**2 + ys**2) / (2 * s * s))
        g = g / g.sum()
        mom = torch.stack([g, g * xs, g * ys, g * xs * xs, g * xs * ys, g * ys * ys])  # [6, k, k]
        full = mom.sum((1, 2))
        self.det_full = float((full[3] - full[1] ** 2) * (full[5] - full[2] ** 2) - (full[4] - full[1] * full[2]) ** 2)
        self.register_buffer("k_mask", mom[:, None].float(), persistent=False)  # [6, 1, k, k]
        self.register_buffer("k_val", mom[:3, None].repeat(2, 1, 1, 1).float(), persistent=False)  # [6, 1, k, k]
        b = torch.tensor([1.0, 2.0, 1.0])
        pyr = (b[:, None] * b[None, :]) / 16.0
        self.register_buffer("k_pyr", pyr[None, None].repeat(2, 1, 1, 1), persistent=False)  # [2, 1, 3, 3]
        self.fill_levels1 = cfg.fill_plane_levels if cfg.fill_order >= 1 else 0
        if self.fill_levels1 > cfg.depth:
            raise ValueError(f"fill_plane_levels {self.fill_levels1} needs size_multiple >= 2**{self.fill_levels1}")
        bt = torch.tensor([1.0, 4.0, 6.0, 4.0, 1.0], dtype=torch.float64) / 16.0  # variance 1 (child units)
        for lvl in range(1, self.fill_levels1 + 1):
            d = (torch.arange(5, dtype=torch.float64) - 2.0) * 2.0 ** (lvl - 1)  # child offsets, finest px
            # moment channels: 0 M0, 1 Mx, 2 My, 3 Mxx, 4 Mxy, 5 Myy, then u: 6 F, 7 Fx, 8 Fy; v: 9, 10, 11
            kx = torch.zeros(12, 12, 5, dtype=torch.float64)
            ky = torch.zeros(12, 12, 5, dtype=torch.float64)
            for k, o in ((kx, 1), (ky, 2)):  # o: the first-moment channel along this pass's axis
                oo = 3 if o == 1 else 5  # its second moment
                other = 2 if o == 1 else 1
                for c in range(12):
                    k[c, c] = bt
                k[o, 0] = bt * d
                k[oo, o] = 2 * bt * d
                k[oo, 0] = bt * d * d
                k[4, other] = bt * d  # Mxy gains d * (the other axis' first moment)
                for f in (6, 9):
                    k[f + o, f] = bt * d
            self.register_buffer(f"fill_kx{lvl}", kx[:, :, None, :].float(), persistent=False)
            self.register_buffer(f"fill_ky{lvl}", ky[:, :, :, None].float(), persistent=False)
        self.fill_var = [(4.0**lvl - 1.0) / 3.0 for lvl in range(self.fill_levels1 + 1)]  # sigma^2 at each level

    def push_pull(self, a0, m):  # a0 [N, 2, H, W] (times m), m [N, 1, H, W] -> [N, 2, H, W]
        nums, dens = [a0], [m]
        for _ in range(self.cfg.fill_levels):  # each level ceil(H/2) x ceil(W/2)
            nums.append(F.conv2d(nums[-1], self.k_pyr, stride=2, padding=1, groups=2))
            dens.append(F.conv2d(dens[-1], self.k_pyr[:1], stride=2, padding=1))
        v = nums[-1] / dens[-1].clamp_min(EPS)
        for lvl in range(self.cfg.fill_levels - 1, -1, -1):
            up = F.interpolate(v, size=nums[lvl].shape[-2:], mode="bilinear", align_corners=False)
            alpha = (dens[lvl] * 4.0).clamp(max=1.0)  # level 0: alpha = m, so the fill keeps A where valid
            v = alpha * (nums[lvl] / dens[lvl].clamp_min(EPS)) + (1.0 - alpha) * up
        return v

    def plane_fill(self, a0, m, fallback):
        """Order-1 hole fill: a0 [N, 2, H, W] (times m), m [N, 1, H, W], fallback [N, 2, H, W]
        (push-pull) -> [N, 2, H, W]. H and W divisible by 2**fill_plane_levels; one zero row and
        column are appended so that node k of level l sits on pixel k * 2**l, last node included."""
        src = F.pad(torch.cat([m, a0], 1), (0, 1, 0, 1))  # [N, 3, H+1, W+1]
        z = torch.zeros_like(src[:, 0:1])
        mo = torch.cat([src[:, 0:1], z, z, z, z, z, src[:, 1:2], z, z, src[:, 2:3], z, z], 1)
        planes, weights = [], []
        for lvl in range(1, self.fill_levels1 + 1):
            mo = F.conv2d(mo, getattr(self, f"fill_kx{lvl}"), stride=(1, 2), padding=(0, 2))
            mo = F.conv2d(mo, getattr(self, f"fill_ky{lvl}"), stride=(2, 1), padding=(2, 0))
            Wt = mo[:, 0:1]
            plane, _, det = plane_from_moments(  # the node's plane at the node
                mo[:, 0:6], torch.cat([mo[:, 6:7], mo[:, 9:10]], 1),
                torch.cat([mo[:, 7:8], mo[:, 10:11]], 1), torch.cat([mo[:, 8:9], mo[:, 11:12]], 1))
            var = self.fill_var[lvl]
            weight = (Wt / self.cfg.fill_min_weight).clamp(0.0, 1.0) * ((det / (var * var) - 0.05) / 0.1).clamp(0.0, 1.0)
            planes.append(torch.where(weight > 0, plane, torch.zeros_like(plane)))
            weights.append(weight)
        # Where no level's plane has support and conditioning (far from data, and also on
        # isolated valid pixels and 1 px lines, whose moments are degenerate at every level) the
        # fallback enters through its samples at the coarsest nodes, so there a valid pixel's
        # own value is replaced by a coarse push-pull value. Measured on 12 validation samples
        # (spacetime rough): a variant that keeps the full-resolution fallback instead gives the
        # same base EPE to 1e-5 px on common pixels (0.02109 vs 0.02110) and 0.0343 vs 0.0344 px
        # on all; the models trained with this fill use this form.
        step = 2**self.fill_levels1
        v = F.pad(fallback, (0, 1, 0, 1), mode="replicate")[..., ::step, ::step]
        for plane, weight in zip(reversed(planes), reversed(weights)):  # coarse to fine
            v = F.interpolate(v, size=plane.shape[-2:], mode="bilinear", align_corners=True)
            v = weight * plane + (1.0 - weight) * v
        v = F.interpolate(v, size=src.shape[-2:], mode="bilinear", align_corners=True)
        return v[..., :-1, :-1]

    def forward(self, a, m):
        """a [N, 2, H, W] px (0 where invalid), m [N, 1, H, W] -> dict of base [N, 2, H, W] px,
        base0 = base - offset, a0 = (a - offset) * m, offset [N, 2, 1, 1], coverage W [N, 1, H, W]."""
        cfg = self.cfg
        am = a * m
        offset = am.sum((2, 3), keepdim=True) / m.sum((2, 3), keepdim=True).clamp_min(1.0)  # [N, 2, 1, 1]
        a0 = (a - offset) * m
        r = cfg.nc_radius
        mo = F.conv2d(m, self.k_mask, padding=r)  # [N, 6, H, W]: sums of w, wx, wy, wxx, wxy, wyy
        fv = F.conv2d(a0, self.k_val, padding=r, groups=2)  # [N, 6, H, W]: u: wf, wxf, wyf; v: same
        W = mo[:, 0:1]
        plane, f0, det = plane_from_moments(  # f0: normalised Gaussian average [N, 2, H, W]
            mo, torch.cat([fv[:, 0:1], fv[:, 3:4]], 1), torch.cat([fv[:, 1:2], fv[:, 4:5]], 1),
            torch.cat([fv[:, 2:3], fv[:, 5:6]], 1))
        fill = self.push_pull(a0, m)
        if self.fill_levels1:
            fill = self.plane_fill(a0, m, fill)
        if cfg.base_order >= 1:  # plane: value of the fitted plane at the centre pixel
            beta = ((det / self.det_full - 0.05) / 0.1).clamp(0.0, 1.0)  # plane where well conditioned
            # where the 5x5 plane is ill conditioned: the order-1 fill (or, without it, the average)
            nc = beta * plane + (1.0 - beta) * (fill if self.fill_levels1 else f0)
        else:
            nc = f0
        alpha = (W / cfg.nc_min_weight).clamp(0.0, 1.0)
        base0 = alpha * nc + (1.0 - alpha) * fill
        return {"base": base0 + offset, "base0": base0, "a0": a0, "offset": offset, "coverage": W}


def _grad_x(t):  # central difference along W with edge replication, same shape
    p = F.pad(t, (1, 1, 0, 0), mode="replicate")
    return 0.5 * (p[..., 2:] - p[..., :-2])


def _grad_y(t):
    p = F.pad(t, (0, 0, 1, 1), mode="replicate")
    return 0.5 * (p[..., 2:, :] - p[..., :-2, :])


# -----------------------------------------------------------------------------
# generators


class LineMatchGenerator(nn.Module):
    """Residual refiner of the classical base (preset `linematch`)."""

    N_FEATS = 14  # residual u v, valid, coverage, base du/dx dv/dx du/dy dv/dy, S_l rgb, S_r rgb

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        self.base = ClassicalBase(cfg)
        w, nf = cfg.width, self.N_FEATS
        ch = [w * min(2**i, 4) for i in range(cfg.depth)]  # e.g. 16 32 64 64
        self.downs = nn.ModuleList()
        prev = nf
        for c in ch:  # level i output: [N, ch[i], H / 2**(i+1), W / 2**(i+1)]
            self.downs.append(nn.Sequential(
                nn.Conv2d(prev, c, 4, stride=2, padding=1), nn.LeakyReLU(0.2, inplace=True),
                InvertedResidual(c, cfg.expand, norm=False)))
            prev = c
        self.ups = nn.ModuleList()
        for i in range(cfg.depth - 2, -1, -1):  # bilinear x2 of level i+1, concat skip i, conv
            self.ups.append(nn.Sequential(
                nn.Conv2d(ch[i + 1] + ch[i], ch[i], 3, padding=1), nn.ReLU(inplace=True),
                InvertedResidual(ch[i], cfg.expand, norm=False)))
        # full resolution: upsampled features + the input features
        self.head = nn.Sequential(nn.Conv2d(ch[0] + nf, cfg.head_width, 3, padding=1), nn.ReLU(inplace=True))
        self.out = nn.Conv2d(cfg.head_width, 3, 1)  # 2 flow residual + 1 validity logit residual
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def features(self, x):
        cfg = self.cfg
        a, m, tex = x[:, 0:2], x[:, 2:3], x[:, 3:9]
        a = a * m
        b = self.base(a, m)
        base0 = b["base0"]  # all arithmetic on flows relative to the image's offset (small numbers)
        clip = cfg.feature_clip
        res = ((b["a0"] - base0) * m * cfg.residual_feature_scale).clamp(-clip, clip)  # [N, 2, H, W]
        grad = (torch.cat([_grad_x(base0), _grad_y(base0)], 1) * cfg.grad_feature_scale).clamp(-clip, clip)
        feats = torch.cat([res, m, b["coverage"], grad, tex * 2.0 - 1.0], 1)  # [N, 14, H, W]
        logit0 = cfg.valid_init_gain * (b["coverage"] - cfg.valid_init_threshold)  # [N, 1, H, W]
        return feats, b, logit0

    def run(self, x):
        """x [N, 9, H, W] -> dict: flow, valid_logit, base, feats (for the discriminator)."""
        feats, b, logit0 = self.features(x)
        h = feats
        skips = []
        for down in self.downs:
            h = down(h)
            skips.append(h)
        h = skips.pop()  # deepest level
        for up in self.ups:
            s = skips.pop()
            h = up(torch.cat([F.interpolate(h, scale_factor=2.0, mode="bilinear", align_corners=False), s], 1))
        h = F.interpolate(h, scale_factor=2.0, mode="bilinear", align_corners=False)  # [N, ch0, H, W]
        o = self.out(self.head(torch.cat([h, feats], 1)))  # [N, 3, H, W]
        flow = (b["base0"] + self.cfg.residual_scale_px * o[:, 0:2]) + b["offset"]  # one rounding at ~|flow|
        valid_logit = logit0 + self.cfg.valid_residual_scale * o[:, 2:3]
        return {"flow": flow, "valid_logit": valid_logit, "base": b["base"], "feats": feats}

    def forward(self, x):
        r = self.run(x)
        return r["flow"], r["valid_logit"]

    def disc_input(self, r, flow, mask):
        """Discriminator input: [features, clamped residual of flow relative to base] [N, 16, H, W]."""
        c = self.cfg
        res = ((flow - r["base"]) * mask * c.residual_feature_scale).clamp(-c.feature_clip, c.feature_clip)
        return torch.cat([r["feats"], res], 1)

    @property
    def disc_channels(self) -> int:
        return self.N_FEATS + 2


class PaperGenerator(nn.Module):
    """pix2pix U-Net with inverted residual blocks (preset `paper`)."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        w, d = cfg.width, cfg.depth
        ch = [w * min(2**i, 8) for i in range(d)]  # e.g. 64 128 256 512 512 512 512
        self.downs = nn.ModuleList()
        prev = 8
        for i, c in enumerate(ch):  # level i output: [N, ch[i], H / 2**(i+1), W / 2**(i+1)]
            norm = 0 < i < d - 1  # pix2pix: no norm on the outermost and innermost
            self.downs.append(nn.Sequential(
                nn.Conv2d(prev, c, 4, stride=2, padding=1, bias=not norm),
                nn.BatchNorm2d(c) if norm else nn.Identity(), nn.LeakyReLU(0.2, inplace=True),
                InvertedResidual(c, cfg.expand, norm=True)))
            prev = c
        self.ups = nn.ModuleList()
        for i in range(d - 1, 0, -1):  # from level i to level i-1
            cin = ch[i] if i == d - 1 else 2 * ch[i]
            drop = cfg.dropout if i >= d - 3 and cfg.dropout > 0 else 0.0
            self.ups.append(nn.Sequential(
                nn.ConvTranspose2d(cin, ch[i - 1], 4, stride=2, padding=1, bias=False), nn.BatchNorm2d(ch[i - 1]),
                nn.Dropout(drop) if drop > 0 else nn.Identity(), nn.ReLU(inplace=True),
                InvertedResidual(ch[i - 1], cfg.expand, norm=True)))
        self.out = nn.ConvTranspose2d(2 * ch[0], 3, 4, stride=2, padding=1)  # 2 flow (tanh) + validity logit

    def features(self, x):
        c = self.cfg
        m = x[:, 2:3]
        a_norm = (x[:, 0:2] - c.flow_offset_px) / c.flow_range_px * m  # invalid -> 0
        return torch.cat([a_norm, x[:, 3:9] * 2.0 - 1.0], 1)  # X [N, 8, H, W]

    def run(self, x):
        c = self.cfg
        X = self.features(x)
        h = X
        skips = []
        for down in self.downs:
            h = down(h)
            skips.append(h)
        h = skips.pop()
        for up in self.ups:
            h = torch.cat([up(h), skips.pop()], 1)
        o = self.out(h)  # [N, 3, H, W]
        flow = torch.tanh(o[:, 0:2]) * c.flow_range_px + c.flow_offset_px
        return {"flow": flow, "valid_logit": o[:, 2:3], "feats": X}

    def forward(self, x):
        r = self.run(x)
        return r["flow"], r["valid_logit"]

    def disc_input(self, r, flow, mask):
        c = self.cfg
        return torch.cat([r["feats"], (flow - c.flow_offset_px) / c.flow_range_px * mask], 1)  # [N, 10, H, W]

    @property
    def disc_channels(self) -> int:
        return 10


def build_generator(cfg: ModelConfig) -> nn.Module:
    if cfg.preset == "linematch":
        return LineMatchGenerator(cfg)
    if cfg.preset == "paper":
        return PaperGenerator(cfg)
    raise ValueError(f"unknown preset {cfg.preset!r}")


# -----------------------------------------------------------------------------
# discriminator


class PatchDiscriminator(nn.Module):
    """pix2pix PatchGAN: n_layers=3 gives a 70x70 receptive field per output logit."""

    def __init__(self, in_ch: int, width: int = 64, n_layers: int = 3):
        super().__init__()
        layers = [nn.Conv2d(in_ch, width, 4, stride=2, padding=1), nn.LeakyReLU(0.2, inplace=True)]
        mult = 1
        for n in range(1, n_layers):
            prev, mult = mult, min(2**n, 8)
            layers += [nn.Conv2d(width * prev, width * mult, 4, stride=2, padding=1, bias=False),
                       nn.BatchNorm2d(width * mult), nn.LeakyReLU(0.2, inplace=True)]
        prev, mult = mult, min(2**n_layers, 8)
        layers += [nn.Conv2d(width * prev, width * mult, 4, stride=1, padding=1, bias=False),
                   nn.BatchNorm2d(width * mult), nn.LeakyReLU(0.2, inplace=True),
                   nn.Conv2d(width * mult, 1, 4, stride=1, padding=1)]
        self.net = nn.Sequential(*layers)

    def forward(self, z):  # [N, C, H, W] -> patch logits [N, 1, ~H/8, ~W/8]
        return self.net(z)


def receptive_field(n_layers: int = 3) -> int:
    rf = 1
    for k, s in reversed([(4, 2)] * n_layers + [(4, 1), (4, 1)]):
        rf = (rf - 1) * s + k
    return rf


# -----------------------------------------------------------------------------
# helpers


def pad_to_multiple(x, k: int):
    """Pad H, W at the bottom/right by edge replication to multiples of k (as the Rust side does)."""
    h, w = x.shape[-2:]
    ph, pw = (-h) % k, (-w) % k
    if ph or pw:
        x = F.pad(x, (0, pw, 0, ph), mode="replicate")
    return x, (h, w)


def count_params(m: nn.Module) -> int:
    return sum(p.numel() for p in m.parameters())


class ExportWrapper(nn.Module):
    """x -> (flow, valid_logit), for ONNX export."""

    def __init__(self, g: nn.Module):
        super().__init__()
        self.g = g

    def forward(self, x):
        r = self.g.run(x)
        return r["flow"], r["valid_logit"]


if __name__ == "__main__":
    for p in PRESETS:
        cfg = preset_config(p)
        g = build_generator(cfg)
        d = PatchDiscriminator(g.disc_channels, cfg.d_width, cfg.d_layers)
        print(f"{p}: G {count_params(g) / 1e6:.3f} M params, D {count_params(d) / 1e6:.3f} M, "
              f"size_multiple {cfg.size_multiple}, D receptive field {receptive_field(cfg.d_layers)}")
