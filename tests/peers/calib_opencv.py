"""OpenCV's calibration on the corners our solver used (calib/tests/opencv_peer.rs).

Usage: calib_opencv.py CORNERS.json
Reads the board's corner positions and each view's detected corners (pixels, with
their board corner ids) as `linematch calibrate solve` wrote them, runs cv2.calibrateCameraExtended for each
camera (every view that camera used) and cv2.stereoCalibrate (views both used,
intrinsics starting from the mono results, nothing fixed), and prints JSON:
{"mono": {"left"|"right": {"rms_px", "K", "dist", "std"}}, "stereo": {"rms_px",
"K1", "D1", "K2", "D2", "rvec", "T"}}.
"""

import json
import sys

import cv2
import numpy as np


def ids(view: dict, side: str) -> list:
    """Board corner indices of a view's corners (all, in order, when not given)."""
    got = view.get(f"{side}_ids")
    return list(range(len(view[f"{side}_px"]))) if got is None else got


def main() -> None:
    data = json.load(open(sys.argv[1]))
    size = (data["image_width_px"], data["image_height_px"])
    obj = np.asarray(data["corners_board_m"], dtype=np.float32)
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 500, 1e-15)
    out = {"mono": {}}
    for side in ("left", "right"):
        views = [v for v in data["views"] if v[f"{side}_px"] is not None]
        img = [np.asarray(v[f"{side}_px"], dtype=np.float32).reshape(-1, 1, 2) for v in views]
        objs = [obj[ids(v, side)] for v in views]
        rms, k, d, _, _, std_i, _, _ = cv2.calibrateCameraExtended(
            objs, img, size, None, None, criteria=crit
        )
        out["mono"][side] = {
            "rms_px": rms,
            "K": k.tolist(),
            "dist": d.ravel().tolist(),
            "std": std_i.ravel()[:9].tolist(),
            "views": len(img),
        }
    both = [v for v in data["views"] if v["left_px"] is not None and v["right_px"] is not None]
    # stereoCalibrate pairs points by position: the corners both cameras identified.
    il, ir, objs = [], [], []
    for v in both:
        common = sorted(set(ids(v, "left")) & set(ids(v, "right")))
        if len(common) < 6:
            continue  # too few shared corners for a view of its own
        pick = {s: [ids(v, s).index(c) for c in common] for s in ("left", "right")}
        il.append(np.asarray(v["left_px"], dtype=np.float32)[pick["left"]].reshape(-1, 1, 2))
        ir.append(np.asarray(v["right_px"], dtype=np.float32)[pick["right"]].reshape(-1, 1, 2))
        objs.append(obj[common])
    m = out["mono"]
    k1 = np.asarray(m["left"]["K"])
    d1 = np.asarray(m["left"]["dist"])
    k2 = np.asarray(m["right"]["K"])
    d2 = np.asarray(m["right"]["dist"])
    rms, k1, d1, k2, d2, r, t, _, _ = cv2.stereoCalibrate(
        objs, il, ir, k1, d1, k2, d2, size,
        flags=cv2.CALIB_USE_INTRINSIC_GUESS, criteria=crit,
    )
    rvec, _ = cv2.Rodrigues(r)
    out["stereo"] = {
        "rms_px": rms,
        "K1": k1.tolist(),
        "D1": d1.ravel().tolist(),
        "K2": k2.tolist(),
        "D2": d2.ravel().tolist(),
        "rvec": rvec.ravel().tolist(),
        "T": t.ravel().tolist(),
        "views": len(il),
    }
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
