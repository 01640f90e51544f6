import json

import numpy as np
import torch
import torch.nn.functional as F

from linematch_train import model as M
from linematch_train import train as T
from linematch_train import synth
from linematch_train.data import ConcatDataset, FlowDataset, PatchSampler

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


def test_init_fine_tunes_from_a_checkpoint_on_added_datasets(tiny_dataset, tiny_run, tmp_path):
    # A second dataset of another image size (as full-size samples beside scale-0.5 ones).
    big = synth.write_dataset(tmp_path / "big", 96, 128, (("train", 2), ("val", 1)))
    out = tmp_path / "ft"
    args = ("--iterations", "2", "--init", str(tiny_run / "ckpt.pt"), "--add-train", str(big),
            "--add-train-share", "0.5", "--ckpt-every", "1")
    assert run_training(tiny_dataset, out, *args) == 0
    ck = torch.load(out / "ckpt.pt", weights_only=False)
    src = torch.load(tiny_run / "ckpt.pt", weights_only=False)
    assert ck["iteration"] == 2  # a new run: counted from 0, not from the source's 4
    assert ck["model_config"] == src["model_config"]
    assert any(not torch.equal(t, ck["G"][k]) for k, t in src["G"].items())  # it trained
    assert ck["train"]["samples"] == 3 + 2 and ck["train"]["init"] == str(tiny_run / "ckpt.pt")
    assert ck["train"]["added_datasets"] == [{"dataset": str(big), "dataset_seed": 0, "samples": 2}]
    # --init with --resume, or a share without --add-train, is refused with exit status 2
    assert run_training(tiny_dataset, out, "--iterations", "3", "--resume", "--init", str(tiny_run / "ckpt.pt")) == 2
    assert run_training(tiny_dataset, tmp_path / "x", "--iterations", "1", "--add-train-share", "0.5") == 2
    assert run_training(tiny_dataset, tmp_path / "y", "--iterations", "1", "--init", str(tmp_path / "none.pt")) == 2


def test_patch_shares_follow_the_requested_fractions(tiny_dataset, tmp_path):
    big = synth.write_dataset(tmp_path / "big", 96, 128, (("train", 2), ("val", 1)))
    ds = ConcatDataset([FlowDataset(tiny_dataset, "train"), FlowDataset(big, "train")]).load_all()
    s = PatchSampler(ds, 32, shares=[0.2, 0.8])
    rng = np.random.default_rng(0)
    n = 4000
    added = sum(ds.parts[s._pick(rng)] == 1 for _ in range(n))
    # binomial(4000, 0.8): standard deviation 25; 5 sigma either side
    assert abs(added - 0.8 * n) < 5 * (n * 0.8 * 0.2) ** 0.5
    try:
        PatchSampler(ds, 32, shares=[0.5, 0.6])
    except ValueError as e:
        assert "sum to 1" in str(e)
    else:
        raise AssertionError("shares summing to 1.1 were accepted")
