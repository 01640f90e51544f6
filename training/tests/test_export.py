import json

import numpy as np
import onnx
import torch

from linematch_train import export as E
from linematch_train import fixture
from linematch_train import model as M

CONTRACT_KEYS = {"contract_version", "input", "outputs", "channels", "texture_scale", "size_multiple", "flow_units",
                 "rough_method", "preset", "residual_scale_px", "train_dataset_seed", "train_samples",
                 "train_split", "iterations", "git"}


def test_export_parity_and_contract_metadata(tiny_run, tmp_path):
    ck = torch.load(tiny_run / "ckpt.pt", weights_only=False)
    G = M.build_generator(M.ModelConfig.from_dict(ck["model_config"]))
    G.load_state_dict(ck["G"])
    with torch.no_grad():  # make the residual branch matter for the parity check
        torch.nn.init.normal_(G.out.weight, std=0.2)
    torch.save({**ck, "G": G.state_dict()}, tmp_path / "perturbed.pt")
    out = tmp_path / "m.onnx"
    assert E.main(["--ckpt", str(tmp_path / "perturbed.pt"), "--out", str(out), "--seed", "5", "--threads", "1"]) == 0

    m = onnx.load(str(out))
    assert m.opset_import[0].version == E.OPSET
    assert [i.name for i in m.graph.input] == ["x"]
    assert [o.name for o in m.graph.output] == ["flow", "valid_logit"]
    dims = [d.dim_param for d in m.graph.input[0].type.tensor_type.shape.dim]
    assert dims[0] and dims[2] and dims[3]  # N, H, W dynamic
    meta = {p.key: p.value for p in m.metadata_props}
    c = json.loads(meta["linematch.contract"])
    assert CONTRACT_KEYS <= set(c)
    assert c["contract_version"] == 1 and c["input"] == "x" and c["outputs"] == ["flow", "valid_logit"]
    assert c["channels"] == M.CHANNELS and abs(c["texture_scale"] - 1 / 255) < 1e-12
    assert c["size_multiple"] == 16 and c["flow_units"] == "px" and c["rough_method"] == "paper"
    assert c["preset"] == "linematch" and c["residual_scale_px"] == G.cfg.residual_scale_px
    assert c["train_samples"] == 3 and c["train_split"] == "train" and c["iterations"] == 4
    assert c["train_dataset_seed"] == 0

    r = E.parity(G, out, 48, 80, seed=9, threads=1)  # a second size, N = 1
    assert r["flow_max_abs_diff_px"] <= 1e-4 and r["valid_logit_max_abs_diff"] <= 1e-4
    x = np.concatenate([np.random.default_rng(0).random((2, 9, 32, 64), dtype=np.float32)])
    x[:, 2] = x[:, 2] > 0.3
    x[:, 0:2] = (x[:, 0:2] - 300) * x[:, 2:3]
    fo, vo = E.ort_session(out, 1).run(None, {"x": x})  # N = 2
    with torch.no_grad():
        f, v = G(torch.from_numpy(x))
    assert fo.shape == (2, 2, 32, 64) and np.abs(fo - f.numpy()).max() <= 1e-4


def test_fixture_files(tmp_path):
    assert fixture.main(["--out", str(tmp_path), "--threads", "1"]) == 0
    info = json.loads((tmp_path / "fixture.json").read_text())
    assert info["shape_x"] == [1, 9, 48, 64] and info["shape_flow"] == [1, 2, 48, 64]
    assert info["shape_valid_logit"] == [1, 1, 48, 64]
    x = np.fromfile(tmp_path / "x.bin", "<f4").reshape(info["shape_x"])
    flow = np.fromfile(tmp_path / "flow.bin", "<f4").reshape(info["shape_flow"])
    logit = np.fromfile(tmp_path / "valid_logit.bin", "<f4").reshape(info["shape_valid_logit"])
    fo, vo = E.ort_session(tmp_path / "tiny.onnx", 1).run(None, {"x": x})
    assert np.abs(fo - flow).max() <= 1e-4 and np.abs(vo - logit).max() <= 1e-4
    assert info["max_abs_flow_minus_base_px"] > 0.01
    assert 0.3 < x[0, 2].mean() < 0.95  # holes in A


def test_paper_preset_exports(tmp_path):
    torch.manual_seed(0)
    cfg = M.preset_config("paper", width=4)
    cfg.flow_offset_px, cfg.flow_range_px = -150.0, 250.0
    G = M.build_generator(cfg).eval()
    out = tmp_path / "paper.onnx"
    E.export_onnx(G, out, E.contract(cfg, None, 0))
    c = json.loads({p.key: p.value for p in onnx.load(str(out)).metadata_props}["linematch.contract"])
    assert c["preset"] == "paper" and c["size_multiple"] == 128 and CONTRACT_KEYS <= set(c)
    r = E.parity(G, out, 128, 256, threads=1)
    assert r["flow_max_abs_diff_px"] <= 1e-4 and r["valid_logit_max_abs_diff"] <= 1e-4


def test_threshold_sweep_is_monotone(tiny_dataset, tiny_run):
    from linematch_train.data import FlowDataset
    from linematch_train.threshold import main, sweep

    ds = FlowDataset(tiny_dataset, "val", rough="spacetime")
    r = sweep(tiny_run / "best.pt", ds, [-1e9, 0.0, 1.0, 1e9])
    # A higher threshold marks a subset of the pixels valid: coverage and false
    # positives can only fall; the extremes are "everything" and "nothing".
    cov = [x["coverage"] for x in r]
    fp = [x["false_positive"] for x in r]
    assert all(a >= b for a, b in zip(cov, cov[1:])) and all(a >= b for a, b in zip(fp, fp[1:]))
    assert cov[0] == 1.0 and cov[-1] == 0.0 and fp[-1] == 0.0 and r[-1]["iou"] == 0.0
    assert all(0.0 <= x["iou"] <= 1.0 for x in r)
    assert main(["--dataset", str(tiny_dataset), "--ckpt", str(tiny_run / "best.pt"), "--thresholds", "0,x"]) == 2
    assert main(["--dataset", str(tiny_dataset), "--ckpt", str(tiny_run / "none.pt")]) == 2
