#!/usr/bin/env python3
"""What a ROS 2 peer on rmw_cyclonedds reads of other participants' endpoints in
discovery: Cyclone DDS's builtin DCPSPublication and DCPSSubscription topics,
with each endpoint's USER_DATA QoS (where ROS 2 Jazzy's RMWs put
`typehash=RIHS01_<64 hex>;`, which `ros2 topic info -v` shows).

    python endpoint_user_data.py --writers rt/a,rt/b --readers rt/c --timeout 30

Reads until it has seen, from a participant other than its own, a writer of each
topic in --writers and a reader of each in --readers on ROS_DOMAIN_ID (or
--timeout seconds have passed), then prints one JSON object and exits:

    {"endpoints": [{"kind": "writer" | "reader", "topic": ..., "type": ...,
                    "user_data": <USER_DATA as latin-1 text, or null if none>}, ...],
     "missing": ["writer rt/a", ...]}

`endpoints` lists every endpoint seen on the topics asked for
(nodes/tests/interop_cyclonedds.rs checks them).
"""

import argparse
import json
import os
import sys
import time

from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription
from cyclonedds.core import Policy
from cyclonedds.domain import DomainParticipant


def user_data(sample):
    """The endpoint's USER_DATA octets as text, or None when it has none."""
    try:
        ud = sample.qos[Policy.Userdata]
    except (KeyError, AttributeError):
        return None
    if ud is None:
        return None
    return bytes(ud.data).decode("latin-1")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--writers", default="", help="comma-separated DDS topic names")
    ap.add_argument("--readers", default="", help="comma-separated DDS topic names")
    ap.add_argument("--timeout", type=float, default=30.0)
    a = ap.parse_args()
    want = {("writer", t) for t in a.writers.split(",") if t} | {
        ("reader", t) for t in a.readers.split(",") if t
    }
    topics = {t for _, t in want}

    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
    readers = {
        "writer": BuiltinDataReader(dp, BuiltinTopicDcpsPublication),
        "reader": BuiltinDataReader(dp, BuiltinTopicDcpsSubscription),
    }
    own = dp.guid
    seen = {}
    end = time.monotonic() + a.timeout
    while time.monotonic() < end:
        for kind, r in readers.items():
            for s in r.take(N=256):
                if s.participant_key == own or s.topic_name not in topics:
                    continue
                seen[(kind, str(s.key))] = {
                    "kind": kind,
                    "topic": s.topic_name,
                    "type": s.type_name,
                    "user_data": user_data(s),
                }
        got = {(e["kind"], e["topic"]) for e in seen.values()}
        if want <= got:
            break
        time.sleep(0.1)
    got = {(e["kind"], e["topic"]) for e in seen.values()}
    print(json.dumps({
        "endpoints": sorted(seen.values(), key=lambda e: (e["kind"], e["topic"])),
        "missing": sorted(f"{k} {t}" for k, t in want - got),
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
