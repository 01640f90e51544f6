import json

import numpy as np
import torch
import torch.nn.functional as F

from linematch_train import model as M
from linematch_train import train as T
from linematch_train.data import FlowDataset, PatchSampler

from conftest import run_training


def fixed_batch(ds_root, n=4, patch=32):
    ds = FlowDataset(ds_root, "train").load_all()
    return [torch.from_numpy(a) for a in PatchSampler(ds, patch).batch(np.random.default_rng(1), n)][:3]


def test_a_few_steps_lower_the_loss(tiny_dataset):
    x, b, v = fixed_batch(tiny_dataset, n=2)
    for gan in (0.0, 1.0):
        torch.manual_seed(0)
        cfg = M.preset_config("linematch", width=8)
        G = M.build_generator(cfg)
        D = M.PatchDiscriminator(G.disc_channels, cfg.d_width, cfg.d_layers)
        opt_g = torch.optim.Adam(G.parameters(), lr=2e-4, betas=(0.5, 0.999))
        opt_d = torch.optim.Adam(D.parameters(), lr=2e-4, betas=(0.5, 0.999))

        def supervised():
            with torch.no_grad():
                r = G.run(x)
                l1 = T.l1_px(r["flow"], b, v)
                return float(100 * l1 + F.binary_cross_entropy_with_logits(r["valid_logit"], v))

        before = supervised()
        for _ in range(8):
            losses = T.train_step(G, D, opt_g, opt_d, x, b, v, gan_weight=gan)
        after = supervised()
        assert np.isfinite(list(losses.values())).all()
        assert (losses["loss_d"] > 0) == (gan > 0)
        assert after < 0.995 * before, (gan, before, after)


def test_resume_continues_iterations_and_matches_a_straight_run(tiny_dataset, tiny_run, tmp_path):
    straight, resumed = tiny_run, tmp_path / "resumed"
    assert run_training(tiny_dataset, resumed, "--iterations", "2", "--ckpt-every", "1") == 0
    assert torch.load(resumed / "ckpt.pt", weights_only=False)["iteration"] == 2
    assert run_training(tiny_dataset, resumed, "--iterations", "4", "--resume") == 0
    ck = torch.load(resumed / "ckpt.pt", weights_only=False)
    assert ck["iteration"] == 4
    its = [r["iter"] for r in map(json.loads, (resumed / "log.jsonl").read_text().splitlines()) if r["kind"] == "train"]
    assert its == [1, 2, 3, 4]
    ref = torch.load(straight / "ckpt.pt", weights_only=False)
    for k, t in ref["G"].items():
        assert torch.allclose(t, ck["G"][k], atol=1e-6), k
    for f in ("best.pt", "curves.png", "log.jsonl"):
        assert (resumed / f).is_file()
    val = [r for r in map(json.loads, (straight / "log.jsonl").read_text().splitlines()) if r["kind"] == "val"]
    assert val[0]["iter"] == 0 and val[0]["val"]["model_common"] == val[0]["val"]["base_common"]
    assert {"rough_common", "base_common", "model_common", "base_all", "model_all"} <= set(val[-1]["val"])


def test_time_budget_stops_cleanly(tiny_dataset, tmp_path):
    assert run_training(tiny_dataset, tmp_path / "r", "--iterations", "1000000", "--minutes", "0") == 0
    assert torch.load(tmp_path / "r" / "ckpt.pt", weights_only=False)["iteration"] == 0


def test_lr_schedule_is_constant_then_linear_to_zero():
    # pix2pix's schedule: constant for the first half, then a straight line to 0 at the end.
    assert T.lr_factor(0, 100, 1.0) == 1.0 and T.lr_factor(99, 100, 1.0) == 1.0  # default: constant
    assert T.lr_factor(50, 100, 0.5) == 1.0
    assert abs(T.lr_factor(75, 100, 0.5) - 0.5) < 1e-12
    assert T.lr_factor(100, 100, 0.5) == 0.0 and T.lr_factor(120, 100, 0.5) == 0.0
    factors = [T.lr_factor(i, 100, 0.3) for i in range(101)]
    assert all(a >= b for a, b in zip(factors, factors[1:]))  # never rises
