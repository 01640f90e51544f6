#!/usr/bin/env python3
"""RIHS01 type hashes (REP 2011) from rosbags, the independent peer of
msgs/src/type_hash.rs (msgs/tests/type_hash.rs runs it).

Reads from stdin records of the form

    %%%% TYPE_NAME
    <the type's ros2msg schema, as our bags carry it>

and prints one line per record, tab-separated:

    TYPE_NAME  <hash rosbags computes from our schema>  <hash of rosbags' own ROS 2 Jazzy store, or ->

The first hash registers our schema (the type and every `MSG:` dependency) in an
empty rosbags type store and calls `Typestore.hash_rihs01`; the second is the
same call on rosbags' bundled Jazzy store, which has its own copies of the
standard types' definitions. A schema that does not parse is an error (exit 1).

    type_hashes.py bag FILE.mcap

reads the bag with Foxglove's `mcap` reader instead and prints, per channel,

    TOPIC  TYPE  <the channel's `topic_type_hash` metadata, or ->  <rosbags on the channel's schema>  <rosbags' Jazzy store, or ->
"""
import sys

from rosbags.typesys import Stores, get_typestore, get_types_from_msg

SEP = "=" * 80


BUILTIN = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
           "int32", "uint32", "int64", "uint64", "string", "wstring"}


def qualify(text: str, pkg: str) -> str:
    """`text` with its bare nested type names (`Transition`) as `pkg/Transition`:
    rosbags 0.11 resolves a bare name in a srv or action part under the wrong
    package (`lifecycle_msgs/srv/msg/Transition`); rosidl reads it as a message
    of the same package, which is what this spells out."""
    out = []
    for line in text.splitlines(keepends=True):
        word = line.split(maxsplit=1)
        base = word[0].split("[")[0].split("<=")[0] if word else ""
        if word and not line.lstrip().startswith("#") and base not in BUILTIN and "/" not in base:
            line = line.replace(word[0], f"{pkg}/{word[0]}", 1)
        out.append(line)
    return "".join(out)


def parse_schema(text: str, name: str) -> dict:
    """{type name: rosbags field definitions} of a ros2msg schema."""
    parts = text.split(SEP + "\n")
    pkg, kind = name.split("/")[:2]
    root = get_types_from_msg(qualify(parts[0], pkg) if kind != "msg" else parts[0], name)
    if len(root) != 1:
        raise ValueError(f"{name}: rosbags read {len(root)} types from the schema's first part")
    # Keyed by the name we gave: rosbags 0.11 files an empty definition of a
    # srv part under another name (std_srvs/srv/msg/Trigger_Request).
    types = {name: next(iter(root.values()))}
    # A dependency's `MSG: pkg/Name` is a message (`pkg/msg/Name`), unless a part
    # names it with its interface, as an action's derived messages name the
    # action's goal, result and feedback (`pkg/action/Name_Goal goal`).
    spelled = {w.split("[")[0] for part in parts for line in part.splitlines()
               for w in line.split()[:1] if w.count("/") == 2}
    for part in parts[1:]:
        first, _, body = part.partition("\n")
        if not first.startswith("MSG: "):
            raise ValueError(f"{name}: schema part starts with {first!r}, not 'MSG: '")
        pkg, short = first[5:].split("/")
        full = next((f for f in sorted(spelled)
                     if f.split("/")[0] == pkg and f.split("/")[2] == short), f"{pkg}/msg/{short}")
        types.update(get_types_from_msg(body, full))
    return types


def records(stream):
    name, lines = None, []
    for line in stream:
        if line.startswith("%%%% "):
            if name is not None:
                yield name, "".join(lines)
            name, lines = line[5:].strip(), []
        else:
            lines.append(line)
    if name is not None:
        yield name, "".join(lines)


def hashes(name: str, schema: str, jazzy) -> tuple:
    """(rosbags on the schema, rosbags' Jazzy store or "-") for type `name`."""
    ours = get_typestore(Stores.EMPTY)
    types = parse_schema(schema, name)
    if name not in types:
        raise ValueError(f"{name}: rosbags named the schema's type {list(types)[:1]}")
    ours.register(types)
    return ours.hash_rihs01(name), (jazzy.hash_rihs01(name) if name in jazzy.fielddefs else "-")


def bag(path: str, jazzy) -> int:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    if summary is None or not summary.channels:
        print(f"{path}: no channels in the summary", file=sys.stderr)
        return 1
    for ch in summary.channels.values():
        schema = summary.schemas[ch.schema_id]
        from_schema, from_jazzy = hashes(schema.name, schema.data.decode(), jazzy)
        meta = ch.metadata.get("topic_type_hash", "-") or "-"
        print(f"{ch.topic}\t{schema.name}\t{meta}\t{from_schema}\t{from_jazzy}")
    return 0


def main() -> int:
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    if sys.argv[1:2] == ["bag"]:
        return bag(sys.argv[2], jazzy)
    count = 0
    for name, schema in records(sys.stdin):
        from_ours, from_jazzy = hashes(name, schema, jazzy)
        print(f"{name}\t{from_ours}\t{from_jazzy}")
        count += 1
    if count == 0:
        print("no records on stdin", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
