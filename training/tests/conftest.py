import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
# one thread: tiny tensors, and on a loaded 2-core machine two spinning OpenMP threads
# make steps 10-100x slower
torch.set_num_threads(1)

from linematch_train import synth  # noqa: E402


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    """3 train, 1 val, 1 test samples of 64x96 in the dataset layout."""
    return synth.write_dataset(tmp_path_factory.mktemp("ds"), 64, 96, (("train", 3), ("val", 1), ("test", 1)))


RUN_ARGS = ["--batch", "2", "--patch", "32", "--width", "4", "--d-width", "4", "--log-every", "1",
            "--val-every", "1000", "--seed", "3", "--threads", "1"]


def run_training(ds, out, *extra):
    from linematch_train import train

    return train.main(["--dataset", str(ds), "--out", str(out), *RUN_ARGS, *extra])


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory, tiny_dataset):
    """A 4-iteration training run (run folder), shared by the resume and export tests."""
    out = tmp_path_factory.mktemp("run")
    assert run_training(tiny_dataset, out, "--iterations", "4", "--ckpt-every", "100") == 0
    return out
