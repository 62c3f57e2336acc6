"""Decodes every message of an MCAP recording with the PyPI `rosbags` reader (types
registered from the schemas embedded in the file) and prints JSON.

usage: read_rosbags.py FILE
"""
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from common import dump, plain

out = {"messages": []}
with AnyReader([Path(sys.argv[1])], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
    for conn, timestamp, raw in r.messages():
        msg = r.deserialize(raw, conn.msgtype)
        out["messages"].append({
            "topic": conn.topic,
            "type": conn.msgtype,
            "log_time": timestamp,
            "msg": plain(msg),
        })
dump(out)
