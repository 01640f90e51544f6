"""OpenCV's hand-eye calibration (cv2.calibrateHandEye) on the views the Rust test wrote.

    python handeye_opencv.py VIEWS.json

VIEWS.json: {"views": [{"base_from_flange": {"r": [[3x3]], "t": [3]}, "camera_from_board": {...}}, ...]}
Prints one JSON object: {"park": {"r": [[3x3]], "t": [3]}, "tsai": {...}, "daniilidis": {...}}, each
flange_from_camera (OpenCV's R/t_cam2gripper).
"""

import json
import sys

import cv2
import numpy as np


def main() -> int:
    views = json.load(open(sys.argv[1]))["views"]
    r_g2b = [np.array(v["base_from_flange"]["r"], dtype=np.float64) for v in views]
    t_g2b = [np.array(v["base_from_flange"]["t"], dtype=np.float64).reshape(3, 1) for v in views]
    r_t2c = [np.array(v["camera_from_board"]["r"], dtype=np.float64) for v in views]
    t_t2c = [np.array(v["camera_from_board"]["t"], dtype=np.float64).reshape(3, 1) for v in views]
    out = {}
    for name, method in (("park", cv2.CALIB_HAND_EYE_PARK), ("tsai", cv2.CALIB_HAND_EYE_TSAI),
                         ("daniilidis", cv2.CALIB_HAND_EYE_DANIILIDIS)):
        r, t = cv2.calibrateHandEye(r_g2b, t_g2b, r_t2c, t_t2c, method=method)
        out[name] = {"r": r.tolist(), "t": t.reshape(3).tolist()}
    out["opencv"] = cv2.__version__
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
