"""The committed pointwise fixture (scan/tests/fixtures/refine/pointwise.onnx) is what
linematch_train.pointwise_fixture builds, and ONNX Runtime computes its closed form."""

from pathlib import Path

import numpy as np
import onnxruntime as ort

from linematch_train import pointwise_fixture

FIXTURE = Path(__file__).resolve().parents[2] / "scan/tests/fixtures/refine/pointwise.onnx"


def test_committed_fixture_is_the_generated_one():
    assert pointwise_fixture.build().SerializeToString() == FIXTURE.read_bytes()


def test_closed_form():
    s = ort.InferenceSession(str(FIXTURE), providers=["CPUExecutionProvider"])
    x = np.random.default_rng(0).random((1, 9, 32, 48), dtype=np.float32)
    flow, logit = s.run(["flow", "valid_logit"], {"x": x})
    np.testing.assert_array_equal(flow[0, 0], x[0, 0] + np.float32(0.25) * x[0, 3])
    np.testing.assert_array_equal(flow[0, 1], x[0, 1] + np.float32(-0.5) * x[0, 7])
    np.testing.assert_array_equal(logit[0, 0], np.float32(2) * x[0, 2] - np.float32(1))
