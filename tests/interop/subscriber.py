#!/usr/bin/env python3
"""Cyclone DDS subscriber to the LineMatch topics: an independent DDS peer.

Joins ROS_DOMAIN_ID, subscribes with the ROS 2 DDS names (`rt/<topic>`,
`pkg::msg::dds_::Type_`) and the QoS the nodes offer (nodes/src/node/ros.rs
`qos_for`), prints `ready` on stdout once its readers exist, and records what it
received to a JSON file when stdin closes (after a short drain), on SIGTERM, or
after --timeout seconds.

The `scan_events` reader is created last: only once the frame topics' writers are
matched and --settle seconds have passed (so Cyclone has had a HEARTBEAT from each
of them). stereo_capture waits for its scan_events subscribers before it scans, so
with `wait_for_subscribers` counting this peer no frame is sent before Cyclone is in
sync with the frame writers (a volatile Cyclone reader matched only just before
the first frame can otherwise miss the first ones). `--gate-on` adds topics whose
writers must be matched too: a scan's products are published once, volatile, so a
reader matched only after that (its writer's discovery repaired late under load)
misses them; gating on them makes the scan wait for that match as well.

Measured here (2 cores under load, scale 0.25, 40 line positions): with frames
paced at 120 Hz Cyclone's reliable readers lost 1–16 of the 40 frames per side
(and frame_info samples) in 9 of 10 runs, with or without this gate, while the
RustDDS line_matcher lost none; at 20 Hz every run delivered all of them. The
interop test therefore runs the capture at 20 Hz (cause not yet found).

    python subscriber.py --out received.json [--namespace /scanner] [--timeout 120]
"""

import argparse
import hashlib
import json
import math
import os
import signal
import struct
import sys
import threading
import time

from cyclonedds.core import Policy, Qos, ReadCondition, SampleState, ViewState, InstanceState, WaitSet
from cyclonedds.domain import DomainParticipant
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

import ros2_types as t


def qos(transient_local: bool, depth: int) -> Qos:
    durability = Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile
    return Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        durability,
        Policy.History.KeepLast(depth),
    )


def stamp(h) -> list:
    return [int(h.stamp.sec), int(h.stamp.nanosec)]


class Topics:
    """The topics this peer follows: relative name, type, transient local, depth, kind."""

    LIST = [
        ("left/image_raw", t.Image, False, 256, "frames"),
        ("right/image_raw", t.Image, False, 256, "frames"),
        ("left/texture", t.Image, False, 16, "image"),
        ("right/texture", t.Image, False, 16, "image"),
        ("flow/rough", t.Image, False, 16, "image"),
        ("flow/refined", t.Image, False, 16, "image"),
        ("left/camera_info", t.CameraInfo, True, 1, "camera_info"),
        ("right/camera_info", t.CameraInfo, True, 1, "camera_info"),
        ("projector/camera_info", t.CameraInfo, True, 1, "camera_info"),
        ("/tf_static", t.TFMessage, True, 1, "tf"),
        ("frame_info", t.FrameInfo, False, 512, "frame_info"),
        ("scan_events", t.ScanEvent, False, 64, "scan_events"),
        ("points", t.PointCloud2, False, 16, "points"),
        ("mesh", t.Mesh, False, 16, "mesh"),
        ("inspection/verdict", t.InspectionVerdict, False, 32, "verdict"),
    ]


# Created last (see the module docstring), once the readers of GATED are matched.
GATE_TOPIC = "scan_events"
GATED = ["left/image_raw", "right/image_raw", "frame_info"]


def resolve(ns: str, name: str) -> str:
    if name.startswith("/"):
        return name
    ns = "/" + ns.strip("/") if ns.strip("/") else ""
    return f"{ns}/{name}"


def summarise_image(rec: dict, m) -> None:
    rec.setdefault("shapes", {})
    key = f"{m.width}x{m.height} {m.encoding} step {m.step} len {len(m.data)} be {m.is_bigendian}"
    rec["shapes"][key] = rec["shapes"].get(key, 0) + 1
    rec.setdefault("stamps", []).append(stamp(m.header))
    rec.setdefault("frame_ids", [])
    if m.header.frame_id not in rec["frame_ids"]:
        rec["frame_ids"].append(m.header.frame_id)
    if "first" not in rec:
        rec["first"] = {
            "width": m.width,
            "height": m.height,
            "encoding": m.encoding,
            "is_bigendian": m.is_bigendian,
            "step": m.step,
            "data_len": len(m.data),
            "sha256": hashlib.sha256(bytes(m.data)).hexdigest(),
            "frame_id": m.header.frame_id,
            "stamp": stamp(m.header),
        }
    rec["data_bytes"] = rec.get("data_bytes", 0) + len(m.data)
    if m.encoding in ("mono8",):
        rec["sum_of_means"] = rec.get("sum_of_means", 0.0) + (sum(m.data) / max(1, len(m.data)))


def summarise(kind: str, rec: dict, m) -> None:
    rec["count"] = rec.get("count", 0) + 1
    if kind in ("frames", "image"):
        summarise_image(rec, m)
        if kind == "image" and m.encoding == "32FC2":
            vals = struct.unpack(f"<{len(m.data) // 4}f", bytes(m.data))
            finite = [v for v in vals if math.isfinite(v)]
            rec["last_flow_finite_values"] = len(finite)
    elif kind == "camera_info":
        rec["last"] = {
            "frame_id": m.header.frame_id,
            "width": m.width,
            "height": m.height,
            "distortion_model": m.distortion_model,
            "d": list(m.d),
            "k": list(m.k),
            "r": list(m.r),
            "p": list(m.p),
            "binning": [m.binning_x, m.binning_y],
        }
    elif kind == "tf":
        rec["last"] = [
            {
                "parent": x.header.frame_id,
                "child": x.child_frame_id,
                "stamp": stamp(x.header),
                "translation": [x.transform.translation.x, x.transform.translation.y, x.transform.translation.z],
                "rotation": [x.transform.rotation.x, x.transform.rotation.y, x.transform.rotation.z, x.transform.rotation.w],
            }
            for x in m.transforms
        ]
    elif kind == "frame_info":
        rec.setdefault("items", []).append(
            {"stamp": stamp(m.header), "scan_id": m.scan_id, "kind": m.kind, "index": m.frame_index, "column": m.projector_column}
        )
    elif kind == "scan_events":
        rec.setdefault("items", []).append(
            {"stamp": stamp(m.header), "scan_id": m.scan_id, "event": m.event, "frame_count": m.frame_count,
             "line_positions": m.line_positions, "message": m.message}
        )
    elif kind == "points":
        data = bytes(m.data)
        fields = [{"name": f.name, "offset": f.offset, "datatype": f.datatype, "count": f.count} for f in m.fields]
        valid = 0
        off_z = next((f.offset for f in m.fields if f.name == "z"), None)
        if off_z is not None and m.point_step > 0:
            for i in range(m.width * m.height):
                base = i * m.point_step + off_z
                if base + 4 <= len(data) and math.isfinite(struct.unpack_from("<f", data, base)[0]):
                    valid += 1
        rec["last"] = {
            "frame_id": m.header.frame_id,
            "stamp": stamp(m.header),
            "width": m.width,
            "height": m.height,
            "fields": fields,
            "is_bigendian": m.is_bigendian,
            "point_step": m.point_step,
            "row_step": m.row_step,
            "data_len": len(data),
            "is_dense": m.is_dense,
            "valid_points": valid,
        }
    elif kind == "mesh":
        rec["last"] = {"triangles": len(m.triangles), "vertices": len(m.vertices)}
    elif kind == "verdict":
        rec.setdefault("items", []).append(
            {"stamp": stamp(m.header), "scan_id": m.scan_id, "pass": bool(m.pass_), "verdict": m.verdict,
             "summary": m.summary, "metrics": {x.name: x.value for x in m.metrics},
             "defect_centres": [[c.x, c.y, c.z] for c in m.defect_centres],
             "defect_peaks_mm": list(m.defect_peaks_mm), "defect_areas_mm2": list(m.defect_areas_mm2),
             "reference_from_scan": list(m.reference_from_scan), "report_path": m.report_path}
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="JSON file to write")
    ap.add_argument("--namespace", default="/scanner")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds before giving up")
    ap.add_argument("--drain", type=float, default=1.0, help="seconds to keep reading after stdin closes")
    ap.add_argument("--until", default="",
                    help="comma-separated topics (relative, e.g. points,mesh): after stdin closes keep reading "
                         "past --drain until each has a sample, for at most --drain-max seconds")
    ap.add_argument("--drain-max", type=float, default=15.0,
                    help="upper bound in seconds on the drain that --until extends")
    ap.add_argument("--gate-on", default="",
                    help="comma-separated topics (relative) whose writers must be matched, besides the frames', "
                         "before the scan_events reader is created")
    ap.add_argument("--settle", type=float, default=2.5,
                    help="seconds between matching the frame writers and creating the scan_events reader")
    args = ap.parse_args()

    domain = int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    dp = DomainParticipant(domain)
    ws = WaitSet(dp)
    readers = []

    def add_reader(name, typ, tl, depth, kind):
        full = resolve(args.namespace, name)
        topic = Topic(dp, "rt" + full, typ)
        reader = DataReader(dp, topic, qos=qos(tl, depth))
        ws.attach(ReadCondition(reader, SampleState.Any | ViewState.Any | InstanceState.Any))
        readers.append((full, kind, reader))
        return reader

    gate_entry = next(e for e in Topics.LIST if e[0] == GATE_TOPIC)
    for entry in Topics.LIST:
        if entry is not gate_entry:
            add_reader(*entry)
    gated = {resolve(args.namespace, n) for n in GATED + [x for x in args.gate_on.split(",") if x]}
    frame_readers = [r for full, _, r in readers if full in gated]

    stop = threading.Event()
    stdin_closed = threading.Event()

    def watch_stdin():
        try:
            while sys.stdin.read(4096):
                pass
        except Exception:
            pass
        stdin_closed.set()

    threading.Thread(target=watch_stdin, daemon=True).start()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())

    received = {resolve(args.namespace, e[0]): {"count": 0} for e in Topics.LIST}
    matched_since = None
    gate = {"opened_after_s": None}
    errors = []
    started = time.monotonic()
    print(f"ready domain {domain}", flush=True)
    deadline = started + args.timeout
    drain_until = None
    drain_limit = None
    awaited = [resolve(args.namespace, n.strip()) for n in args.until.split(",") if n.strip()]
    unknown = [k for k in awaited if k not in received]
    if unknown:
        print(f"--until names topics this peer does not follow: {unknown}", file=sys.stderr, flush=True)
        return 2
    reason = "timeout"
    while True:
        now = time.monotonic()
        if stop.is_set():
            reason = "sigterm"
            break
        if now > deadline:
            break
        if stdin_closed.is_set() and drain_until is None:
            drain_until = now + args.drain
            drain_limit = now + max(args.drain, args.drain_max)
        if drain_until is not None and now > drain_until:
            # A large last message (the mesh) can still be in repair or being
            # decoded when the publishers exit: wait for what --until names.
            missing = [k for k in awaited if received[k]["count"] == 0]
            if not missing:
                reason = "stdin closed"
                break
            if now > drain_limit:
                reason = "stdin closed; drain limit reached without " + ", ".join(missing)
                break
        if gate["opened_after_s"] is None:
            if all(len(r.get_matched_publications()) > 0 for r in frame_readers):
                matched_since = matched_since or now
                if now - matched_since >= args.settle:
                    add_reader(*gate_entry)
                    gate["opened_after_s"] = round(now - started, 3)
            else:
                matched_since = None
        ws.wait(duration(milliseconds=50))
        for full, kind, r in readers:
            for s in r.take(N=64):
                if not getattr(s, "sample_info", None) or s.sample_info.valid_data:
                    try:
                        summarise(kind, received[full], s)
                    except Exception as e:  # keep going; report it
                        errors.append(f"{full}: {e!r}")
    for full, kind, r in readers:
        received[full]["matched_publications"] = len(r.get_matched_publications())
    result = {
        "domain": domain,
        "namespace": args.namespace,
        "stopped_by": reason,
        "seconds": round(time.monotonic() - started, 3),
        "gate": gate,
        "errors": errors[:20],
        "topics": received,
    }
    tmp = args.out + ".tmp"
    with open(tmp, "w") as f:
        json.dump(result, f, indent=1)
    os.replace(tmp, args.out)
    print(f"wrote {args.out}: " + ", ".join(f"{k} {v['count']}" for k, v in received.items()), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
