"""Independent readers of our MCAP bags, for nodes/tests/bags_peers.rs.

  python read_bags.py read BAG...        decode every message of every bag with rosbags
                                         (AnyReader, its own ROS 2 Jazzy type store) and
                                         with Foxglove's mcap-ros2-support; print JSON
                                         {bag: {"rosbags": {topic: n}, "mcap_ros2": {topic: n}}}
  python read_bags.py rewrite SRC DST    write DST (a rosbag2 MCAP directory) with rosbags'
                                         own writer and serialiser: every message of SRC
                                         deserialised and serialised again by rosbags, the
                                         standard types from its Jazzy store, our
                                         linematch_msgs registered from SRC's schemas;
                                         print the .mcap file's path

Besides counting, it checks what the message types promise: an Image's data has
step x height bytes, a PointCloud2's row_step x height, a Mesh's indices are in range.
"""
import json
import sys
from collections import Counter
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore


def check(msgtype, m):
    if msgtype == "sensor_msgs/msg/Image":
        assert len(m.data) == m.step * m.height, (len(m.data), m.step, m.height)
    elif msgtype == "sensor_msgs/msg/PointCloud2":
        assert len(m.data) == m.row_step * m.height
    elif msgtype == "shape_msgs/msg/Mesh":
        n = len(m.vertices)
        assert all(i < n for t in m.triangles for i in t.vertex_indices)


def typestore_for(paths):
    """Jazzy's types plus the ones the bags define that the store lacks (ours)."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader(paths, default_typestore=ts) as r:
        extra = {}
        for c in r.connections:
            if c.msgtype not in ts.types and c.msgtype not in extra:
                main = c.msgdef.data.split("=" * 80)[0]
                extra.update(get_types_from_msg(main, c.msgtype))
    ts.register(extra)
    return ts


def read(paths):
    out = {}
    for p in paths:
        p = Path(p)
        ts = typestore_for([p])
        by_rosbags = Counter()
        with AnyReader([p], default_typestore=ts) as r:
            for c, _t, raw in r.messages():
                m = r.deserialize(raw, c.msgtype)
                check(c.msgtype, m)
                by_rosbags[c.topic] += 1
        by_mcap = Counter()
        from mcap_ros2.reader import read_ros2_messages

        for msg in read_ros2_messages(str(p)):
            by_mcap[msg.channel.topic] += 1
            check(msg.schema.name, msg.ros_msg)
        out[str(p)] = {"rosbags": dict(by_rosbags), "mcap_ros2": dict(by_mcap)}
    print(json.dumps(out))


def rewrite(src, dst):
    src, dst = Path(src), Path(dst)
    ts = typestore_for([src])
    with AnyReader([src], default_typestore=ts) as r:
        w = Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP)
        w.open()
        conns = {}
        for c in r.connections:
            qos = c.ext.offered_qos_profiles if hasattr(c.ext, "offered_qos_profiles") else []
            conns[c.id] = w.add_connection(c.topic, c.msgtype, typestore=ts, offered_qos_profiles=qos)
        for c, t, raw in r.messages():
            m = ts.deserialize_cdr(raw, c.msgtype)
            w.write(conns[c.id], t, ts.serialize_cdr(m, c.msgtype))
        w.close()
    mcaps = sorted(dst.glob("*.mcap"))
    assert len(mcaps) == 1, mcaps
    print(mcaps[0])


if __name__ == "__main__":
    cmd, *args = sys.argv[1:]
    if cmd == "read":
        read(args)
    elif cmd == "rewrite":
        rewrite(*args)
    else:
        sys.exit(f"unknown command {cmd}")
