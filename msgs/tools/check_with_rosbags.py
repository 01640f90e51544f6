#!/usr/bin/env python3
"""Checks the payloads and schemas written by `examples/dump_payloads.rs` against
rosbags (an independent pure-Python ROS 2 CDR implementation, `pip install rosbags`):

1. each `ros2msg` schema parses, and for the standard types its field definitions
   (and those of every dependency) equal those of rosbags' ROS 2 Jazzy type store;
2. each payload deserialises with the types parsed from our schema, and
   serialising that message again gives our bytes exactly;
3. for the standard types the same holds with the Jazzy type store.

Usage: check_with_rosbags.py DIR   (exit status 1 on any mismatch)
"""
import sys
from pathlib import Path

from rosbags.typesys import Stores, get_typestore, get_types_from_msg


def parse_schema(text: str, name: str) -> dict:
    """Splits a ros2msg schema into {type name: definition} and parses each."""
    sep = "=" * 80
    parts = text.split(sep + "\n")
    types = {}
    types.update(get_types_from_msg(parts[0], name))  # rosbags may rename srv/action parts
    for part in parts[1:]:
        first, _, body = part.partition("\n")
        assert first.startswith("MSG: "), first
        pkg, short = first[5:].split("/")
        types.update(get_types_from_msg(body, f"{pkg}/msg/{short}"))
    return types


def main() -> int:
    folder = Path(sys.argv[1])
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    failures = 0
    files = sorted(folder.glob("*.cdr"))
    for cdr in files:
        name = cdr.stem.replace("__", "/")
        try:
            failures += check_one(cdr, name, jazzy)
        except Exception as e:  # a malformed payload or schema is a failure, not a crash
            print(f"FAIL {name}: {type(e).__name__}: {e}")
            failures += 1
    print(f"{len(files) - failures} of {len(files)} types agree with rosbags")
    return 1 if failures or not files else 0


def check_one(cdr: Path, name: str, jazzy) -> int:
    """Checks one type; prints a line and returns 1 on a mismatch, else 0."""
    payload = cdr.read_bytes()
    schema = cdr.with_suffix(".msg").read_text()
    problems = []
    ours = get_typestore(Stores.EMPTY)
    types = parse_schema(schema, name)
    ours.register(types)
    root = next(iter(types))
    if not types[root][1]:
        # An empty definition: rosidl gives the structure one uint8 placeholder
        # (rosbags' Jazzy store has it for std_msgs/msg/Empty); compare to that.
        empty = bytes(jazzy.serialize_cdr(jazzy.types['std_msgs/msg/Empty'](structure_needs_at_least_one_member=0), 'std_msgs/msg/Empty'))
        status = "ok" if payload == empty else "FAIL"
        print(f"{status:4} {name} ({len(payload)} bytes, empty: rosidl placeholder byte)")
        return int(payload != empty)
    msg = ours.deserialize_cdr(payload, root)
    again = bytes(ours.serialize_cdr(msg, root))
    if again != payload:
        problems.append(f"re-serialised with our schema differs ({len(again)} vs {len(payload)} bytes)")
    if name in jazzy.fielddefs:
        for tname, fdef in types.items():
            if tname not in jazzy.fielddefs:
                problems.append(f"{tname} not in the Jazzy store")
                continue
            if fdef[1] != jazzy.fielddefs[tname][1]:
                problems.append(f"{tname} fields differ from Jazzy:\n  ours  {fdef[1]}\n  jazzy {jazzy.fielddefs[tname][1]}")
            if sorted(fdef[0]) != sorted(jazzy.fielddefs[tname][0]):
                problems.append(f"{tname} constants differ from Jazzy:\n  ours  {fdef[0]}\n  jazzy {jazzy.fielddefs[tname][0]}")
        jmsg = jazzy.deserialize_cdr(payload, name)
        jagain = bytes(jazzy.serialize_cdr(jmsg, name))
        if jagain != payload:
            problems.append("re-serialised with the Jazzy store differs")
        store = "jazzy+ours"
    else:
        store = "ours"
    status = "ok" if not problems else "FAIL"
    print(f"{status:4} {name} ({len(payload)} bytes, {store})")
    for p in problems:
        print("     " + p)
    return int(bool(problems))


if __name__ == "__main__":
    sys.exit(main())
