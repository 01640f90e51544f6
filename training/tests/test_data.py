import json

import numpy as np
import pytest
from PIL import Image

from linematch_train import synth
from linematch_train.data import DatasetError, FlowDataset, PatchSampler, load_sample


def test_loader_builds_the_contract_input(tiny_dataset):
    ds = FlowDataset(tiny_dataset, "train")
    assert len(ds) == 3 and all(n.startswith("train/") for n in ds.names)
    s = ds[0]
    x = s.x()
    assert x.shape == (9, 64, 96) and x.dtype == np.float32
    a_valid = x[2] > 0
    assert set(np.unique(x[2])) <= {0.0, 1.0}
    assert np.all(x[0:2][:, ~a_valid] == 0)
    assert np.isfinite(x).all() and x[3:].min() >= 0 and x[3:].max() <= 1
    tex = np.asarray(Image.open(tiny_dataset / ds.names[0] / "S_r.png"))
    assert np.allclose(x[6:9], tex.transpose(2, 0, 1) / 255.0)
    assert np.isfinite(s.b).all() and np.all(s.b[:, ~s.b_valid] == 0)
    assert s.edge is not None
    sp = FlowDataset(tiny_dataset, "train", rough="spacetime")[0]
    assert not np.array_equal(sp.a, s.a)


def test_sampler_batches(tiny_dataset):
    ds = FlowDataset(tiny_dataset, "train")
    x, b, v, e = PatchSampler(ds, 32, gain=0.1).batch(np.random.default_rng(0), 4)
    assert x.shape == (4, 9, 32, 32) and b.shape == (4, 2, 32, 32) and v.shape == (4, 1, 32, 32)
    assert e.shape == (4, 1, 32, 32)
    assert x[:, 3:].max() <= 1.0


def test_val_and_test_splits_are_separate(tiny_dataset):
    assert FlowDataset(tiny_dataset, "val").names == ["val/000003"]
    with pytest.raises(DatasetError, match="no samples in split"):
        FlowDataset(tiny_dataset, "nope")


def test_texture_size_mismatch_is_a_clear_error(tmp_path):
    d = tmp_path / "s"
    synth.write_sample(d, synth.make_sample(32, 48, 1))
    Image.fromarray(np.zeros((32, 40, 3), np.uint8)).save(d / "S_l.png")
    with pytest.raises(DatasetError) as e:
        load_sample(d)
    msg = str(e.value)
    assert str(d / "S_l.png") in msg and "40x32" in msg and "48x32" in msg


def test_missing_edge_band_and_missing_file(tmp_path):
    d = tmp_path / "ds"
    synth.write_dataset(d, 32, 48, (("train", 1),))
    (d / "train/000000/edge_band.png").unlink()
    s = FlowDataset(d, "train")[0]
    assert s.edge is None
    _, _, _, e = PatchSampler(FlowDataset(d, "train"), 32).batch(np.random.default_rng(0), 1)
    assert not e.any()
    (d / "train/000000/A.exr").unlink()
    with pytest.raises(DatasetError, match="A.exr: missing"):
        FlowDataset(d, "train")[0]
    (d / "dataset.json").write_text(json.dumps({"nothing": 1}))
    with pytest.raises(DatasetError, match="samples"):
        FlowDataset(d, "train")
