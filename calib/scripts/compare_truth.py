"""Compares a solve's report with the rig that rendered the images.

Usage: python compare_truth.py EST.report.json DIR/truth/true_rig.yaml
(the peers venv has numpy and ruamel.yaml:
`$(bash scripts/python-env.sh tests/peers/requirements.txt)/bin/python`).
Prints every shared parameter with its standard deviation, the true value and
z = (estimate − truth) / σ, then the worst |z|, the baseline and the RMS figures.
"""

import json
import math
import sys

import numpy as np
from ruamel.yaml import YAML


def camera(d):
    k = d["camera_matrix"]["data"]
    return [k[0], k[4], k[2], k[5]] + d["distortion_coefficients"]["data"][:5]


def pose(d):
    r = np.array(d["rig_from_camera"]["rotation"]["data"]).reshape(3, 3)
    return r, np.array(d["rig_from_camera"]["translation_m"])


def main() -> None:
    rep = json.load(open(sys.argv[1]))
    true = YAML(typ="safe").load(open(sys.argv[2]))
    truth = camera(true["left"]) + camera(true["right"])
    rl, tl = pose(true["left"])
    rr, tr = pose(true["right"])
    r = rr.T @ rl  # right_from_left
    t = rr.T @ (tl - tr)
    ang = math.acos(max(-1.0, min(1.0, (np.trace(r) - 1) / 2)))
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    rvec = axis / (2 * math.sin(ang)) * ang if ang > 1e-12 else np.zeros(3)
    truth += list(rvec) + list(t)
    worst = 0.0
    for p, tv in zip(rep["parameters"], truth):
        z = (p["value"] - tv) / p["std"]
        worst = max(worst, abs(z))
        print(f'{p["name"]:26} {p["value"]:14.6f} ± {p["std"]:10.6f}  true {tv:14.6f}  z {z:+.2f}')
    b = rep["baseline_mm"]
    print(f"worst |z| {worst:.2f}; baseline {b['value']:.3f} ± {b['std']:.3f} mm, true {np.linalg.norm(t) * 1e3:.3f} mm")
    print(f"RMS {rep['rms']}; sigma {rep['sigma_px']:.4f} px; epipolar {rep['epipolar']}")


if __name__ == "__main__":
    main()
