#!/usr/bin/env python3
"""Cyclone DDS publisher of a LineMatch scan: the reverse interop direction.

Publishes, with the ROS 2 DDS names and the QoS of stereo_capture
(nodes/src/node/ros.rs `qos_for`), the three camera_info and /tf_static from
SPEC (JSON), a ScanEvent START, the frame pairs (raw mono8 files
RAW_DIR/left_NNNN.gray, right_NNNN.gray) each with its FrameInfo (the pair and
its FrameInfo share one stamp), and a ScanEvent COMPLETE; then waits for the
scan's flow on flow/rough and saves its data (32FC2 little endian) to FLOW_OUT
and a summary to FLOW_OUT.json.

    python publisher.py --spec spec.json --raw-dir DIR --flow-out flow.bin

SPEC: {"width", "height", "frames", "columns": [...], "left_info", "right_info",
"projector_info" (sensor_msgs/CameraInfo as JSON), "tf" (tf2_msgs/TFMessage as
JSON)}, as nodes/tests/interop_cyclonedds.rs writes it (serde of the msgs types).
Prints `ready` once its writers exist; exits when the flow came (or --timeout).
"""

import argparse
import json
import os
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

import ros2_types as t


def qos(transient_local: bool, depth: int) -> Qos:
    return Qos(
        Policy.Reliability.Reliable(duration(milliseconds=500)),
        Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile,
        Policy.History.KeepLast(depth),
        # ROS 2 uses plain (XCDR1) CDR.
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )


def now_time() -> t.Time:
    ns = time.time_ns()
    return t.Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(j) -> t.Header:
    return t.Header(stamp=t.Time(sec=j["stamp"]["sec"], nanosec=j["stamp"]["nanosec"]), frame_id=j["frame_id"])


def camera_info(j, stamp: t.Time) -> t.CameraInfo:
    roi = j["roi"]
    return t.CameraInfo(
        header=t.Header(stamp=stamp, frame_id=j["header"]["frame_id"]),
        height=j["height"], width=j["width"], distortion_model=j["distortion_model"],
        d=[float(x) for x in j["d"]], k=[float(x) for x in j["k"]], r=[float(x) for x in j["r"]],
        p=[float(x) for x in j["p"]], binning_x=j["binning_x"], binning_y=j["binning_y"],
        roi=t.RegionOfInterest(x_offset=roi["x_offset"], y_offset=roi["y_offset"], height=roi["height"],
                               width=roi["width"], do_rectify=roi["do_rectify"]),
    )


def tf_message(j, stamp: t.Time) -> t.TFMessage:
    out = []
    for x in j["transforms"]:
        tr, rot = x["transform"]["translation"], x["transform"]["rotation"]
        out.append(t.TransformStamped(
            header=t.Header(stamp=stamp, frame_id=x["header"]["frame_id"]),
            child_frame_id=x["child_frame_id"],
            transform=t.Transform(translation=t.Vector3(x=tr["x"], y=tr["y"], z=tr["z"]),
                                  rotation=t.Quaternion(x=rot["x"], y=rot["y"], z=rot["z"], w=rot["w"])),
        ))
    return t.TFMessage(transforms=out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", required=True)
    ap.add_argument("--raw-dir", required=True)
    ap.add_argument("--flow-out", required=True)
    ap.add_argument("--namespace", default="/scanner")
    ap.add_argument("--rate-hz", type=float, default=20.0)
    ap.add_argument("--scan-id", default="cyclone_0000")
    ap.add_argument("--settle", type=float, default=2.5, help="seconds after every writer matched before publishing")
    ap.add_argument("--timeout", type=float, default=120.0)
    args = ap.parse_args()
    spec = json.load(open(args.spec))
    ns = "/" + args.namespace.strip("/")

    domain = int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    dp = DomainParticipant(domain)

    def writer(name, typ, tl, depth):
        full = name if name.startswith("/") else f"{ns}/{name}"
        return DataWriter(dp, Topic(dp, "rt" + full, typ), qos=qos(tl, depth))

    w = {
        "left_info": writer("left/camera_info", t.CameraInfo, True, 1),
        "right_info": writer("right/camera_info", t.CameraInfo, True, 1),
        "projector_info": writer("projector/camera_info", t.CameraInfo, True, 1),
        "tf": writer("/tf_static", t.TFMessage, True, 1),
        "events": writer("scan_events", t.ScanEvent, False, 32),
        "left": writer("left/image_raw", t.Image, False, 64),
        "right": writer("right/image_raw", t.Image, False, 64),
        "info": writer("frame_info", t.FrameInfo, False, 256),
    }
    flow_reader = DataReader(
        dp, Topic(dp, f"rt{ns}/flow/rough", t.Image),
        qos=Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile, Policy.History.KeepLast(4)),
    )
    started = time.monotonic()
    deadline = started + args.timeout
    print(f"ready domain {domain}", flush=True)

    stamp = now_time()
    w["tf"].write(tf_message(spec["tf"], stamp))
    for k in ("left_info", "right_info", "projector_info"):
        w[k].write(camera_info(spec[k], stamp))

    # Wait until the consumer's readers are matched to every writer, then settle.
    matched_at = None
    while time.monotonic() < deadline:
        if all(len(x.get_matched_subscriptions()) > 0 for x in w.values()):
            matched_at = matched_at or time.monotonic()
            if time.monotonic() - matched_at >= args.settle:
                break
        else:
            matched_at = None
        time.sleep(0.05)
    else:
        print("publisher: the consumer's readers never matched", file=sys.stderr)
        return 1

    width, height, n = spec["width"], spec["height"], spec["frames"]
    scan_stamp = now_time()
    w["events"].write(t.ScanEvent(header=t.Header(stamp=scan_stamp, frame_id="scanner_rig"), scan_id=args.scan_id,
                                  event=t.SCAN_START, frame_count=0, line_positions=n, message=""))
    period = 1.0 / args.rate_hz
    nxt = time.monotonic()
    for k in range(n):
        now = time.monotonic()
        if now < nxt:
            time.sleep(nxt - now)
        nxt += period
        st = now_time()
        for side in ("left", "right"):
            data = open(os.path.join(args.raw_dir, f"{side}_{k:04d}.gray"), "rb").read()
            assert len(data) == width * height, f"{side}_{k:04d}.gray: {len(data)} bytes"
            w[side].write(t.Image(header=t.Header(stamp=st, frame_id=f"scanner_{side}_optical"), height=height,
                                  width=width, encoding="mono8", is_bigendian=0, step=width, data=data))
        w["info"].write(t.FrameInfo(header=t.Header(stamp=st, frame_id="scanner_left_optical"), scan_id=args.scan_id,
                                    kind=t.FRAME_LINE, frame_index=k, projector_column=float(spec["columns"][k])))
    w["events"].write(t.ScanEvent(header=t.Header(stamp=now_time(), frame_id="scanner_rig"), scan_id=args.scan_id,
                                  event=t.SCAN_COMPLETE, frame_count=n, line_positions=n, message=""))
    print(f"published {n} frame pairs at {args.rate_hz} Hz", flush=True)

    while time.monotonic() < deadline:
        got = flow_reader.take(N=4)
        for m in got:
            same = [m.header.stamp.sec, m.header.stamp.nanosec] == [scan_stamp.sec, scan_stamp.nanosec]
            with open(args.flow_out, "wb") as f:
                f.write(bytes(m.data))
            summary = {"width": m.width, "height": m.height, "encoding": m.encoding, "step": m.step,
                       "is_bigendian": m.is_bigendian, "data_len": len(m.data), "frame_id": m.header.frame_id,
                       "stamped_with_scan": same, "seconds": round(time.monotonic() - started, 3)}
            with open(args.flow_out + ".json", "w") as f:
                json.dump(summary, f, indent=1)
            print(f"flow received: {summary}", flush=True)
            return 0
        time.sleep(0.05)
    print("publisher: no flow on flow/rough before the timeout", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
