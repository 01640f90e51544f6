import numpy as np
import pytest
import torch

from linematch_train import model as M
from linematch_train import synth


def x_of(h, w, seed=0, n=1):
    return torch.from_numpy(np.concatenate([synth.make_x(synth.make_sample(h, w, seed + i)) for i in range(n)]))


def test_linematch_shapes():
    cfg = M.preset_config("linematch")
    assert cfg.size_multiple == 16
    g = M.build_generator(cfg).eval()
    x = x_of(32, 48, n=2)
    with torch.no_grad():
        flow, logit = g(x)
        r = g.run(x)
    assert flow.shape == (2, 2, 32, 48) and logit.shape == (2, 1, 32, 48)
    d = M.PatchDiscriminator(g.disc_channels, cfg.d_width, cfg.d_layers)
    z = g.disc_input(r, flow, torch.ones_like(logit))
    assert z.shape == (2, g.disc_channels, 32, 48)
    assert d(torch.cat([z] * 3, 2)).shape[:2] == (2, 1)


def test_paper_shapes_and_receptive_field():
    cfg = M.preset_config("paper", width=8)
    assert cfg.size_multiple == 128 and cfg.d_width == 64
    g = M.build_generator(cfg).eval()
    x = x_of(128, 256)
    with torch.no_grad():
        flow, logit = g(x)
    assert flow.shape == (1, 2, 128, 256) and logit.shape == (1, 1, 128, 256)
    lo, hi = cfg.flow_offset_px - cfg.flow_range_px, cfg.flow_offset_px + cfg.flow_range_px
    assert float(flow.min()) >= lo and float(flow.max()) <= hi  # tanh mapped back to px
    assert M.receptive_field(3) == 70
    d = M.PatchDiscriminator(g.disc_channels, 8, 3)
    assert d(torch.zeros(1, 10, 128, 128)).shape == (1, 1, 14, 14)


def test_untrained_linematch_is_the_classical_base():
    g = M.build_generator(M.preset_config("linematch")).eval()
    s = synth.make_sample(64, 80, seed=3)
    x = torch.from_numpy(synth.make_x(s))
    with torch.no_grad():
        r = g.run(x)
        base = g.base(x[:, 0:2] * x[:, 2:3], x[:, 2:3])
    assert torch.equal(r["flow"], r["base"])
    assert torch.equal(r["flow"], base["base"])
    assert torch.isfinite(r["flow"]).all()
    # initial validity = A's fill mask (coverage threshold)
    init = r["valid_logit"][0, 0] > 0
    assert torch.equal(init, base["coverage"][0, 0] > g.cfg.valid_init_threshold)
    assert (init[x[0, 2] > 0]).float().mean() > 0.97
    # the base filters A: lower EPE than A on the pixels both cover
    b = torch.from_numpy(np.nan_to_num(s["B"]))
    m = torch.from_numpy(np.isfinite(s["B"]).all(0)) & (x[0, 2] > 0)

    def epe(f):
        return ((f[0] - b) ** 2).sum(0).sqrt()[m].mean()

    assert epe(r["flow"]) < 0.7 * epe(x[:, 0:2])


def test_base_plane_fit_reproduces_planes_next_to_holes():
    h, w = 48, 64
    yy, xx = torch.meshgrid(torch.arange(h, dtype=torch.float32), torch.arange(w, dtype=torch.float32), indexing="ij")
    plane = torch.stack([-310.0 + 0.2 * xx - 0.1 * yy, 1.0 + 0.03 * xx])[None]
    m = torch.ones(1, 1, h, w)
    m[..., 10:30, 20:35] = 0  # a hole
    m[..., :, 50:] = 0  # an edge
    base = M.ClassicalBase(M.ModelConfig())
    out = base(plane * m, m)
    full = out["coverage"] >= M.ModelConfig().nc_min_weight
    err = (out["base"] - plane).abs()
    assert float(err[full.expand_as(err)].max()) < 2e-3
    assert torch.isfinite(out["base"]).all()


def test_order1_fill_reproduces_a_plane_in_holes_that_push_pull_flattens():
    # A planar flow field (the flow of a plane seen by a rectified pair is affine in the pixel),
    # ~300 px like the rig's, with a 10 px wide strip and a 10 x 20 px block missing. Every node of
    # every pyramid level has valid data around it, so the order-1 fill is exact up to float32
    # rounding of the moments (relative 1e-7 of 300 px flows times the kernel sums: 1e-3 px is
    # a generous bound); push-pull's zeroth-order fill is off by up to slope x distance (~3 px).
    h, w = 64, 96
    ys, xs = torch.meshgrid(torch.arange(h, dtype=torch.float32), torch.arange(w, dtype=torch.float32), indexing="ij")
    a = torch.stack([300 + 0.7 * xs - 0.2 * ys, 3 + 0.05 * xs + 0.3 * ys])[None]
    m = torch.ones(1, 1, h, w)
    m[..., :, 40:50] = 0
    m[..., 10:20, 10:30] = 0
    hole = m[0, 0] == 0
    err = {}
    for order in (0, 1):
        base = M.ClassicalBase(M.ModelConfig(fill_order=order))(a * m, m)["base"]
        err[order] = (base - a).abs().amax(1)[0]
    assert float(err[1][hole].max()) < 1e-3
    assert float(err[0][hole].max()) > 1.0  # the old fill is far off: the test can tell them apart
    assert float(err[1][~hole].max()) < 1e-3  # the 5x5 plane fit keeps a plane where A is valid


def test_configs_from_before_the_order1_fill_load_as_push_pull():
    old = M.ModelConfig().to_dict()
    del old["fill_order"], old["fill_plane_levels"]
    assert M.ModelConfig.from_dict(old).fill_order == 0
    assert M.ModelConfig.from_dict(M.ModelConfig().to_dict()).fill_order == 1
    with pytest.raises(ValueError, match="size_multiple"):  # fill levels beyond the size multiple
        M.ClassicalBase(M.ModelConfig(depth=3, fill_plane_levels=4))
