"""Shared by the reader scripts: turn decoded ROS messages into plain JSON values.

A sensor_msgs/PointCloud2 is unpacked with numpy from its own `fields` description (offset,
datatype, point_step, endianness), so the check does not depend on isph-r's reader.
"""
import json
import math
import sys

import numpy as np

# sensor_msgs/PointField datatypes
_DTYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def _fields_of(obj):
    if hasattr(obj, "__dataclass_fields__"):
        # rosbags lists constants (upper-case by ROS convention) as fields too: not data
        return [f for f in obj.__dataclass_fields__ if not f.startswith("__") and not f.isupper()]
    if hasattr(obj, "__slots__"):
        return list(obj.__slots__)
    return [k for k in vars(obj) if not k.startswith("_")]


def plain(obj):
    if isinstance(obj, (bool, int, str)) or obj is None:
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else repr(obj)
    if isinstance(obj, np.ndarray):
        return [plain(v) for v in obj.tolist()]
    if isinstance(obj, np.generic):
        return plain(obj.item())
    if isinstance(obj, (bytes, bytearray, memoryview)):
        return list(bytes(obj))
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    out = {f: plain(getattr(obj, f)) for f in _fields_of(obj)}
    if {"fields", "point_step", "data", "width"} <= out.keys():
        out["data"] = cloud_columns(obj)
    return out


def cloud_columns(msg):
    """The cloud's points as {field name: [values]}, decoded from its own layout."""
    order = ">" if msg.is_bigendian else "<"
    dt = np.dtype({
        "names": [f.name for f in msg.fields],
        "formats": [order + _DTYPES[int(f.datatype)] for f in msg.fields],
        "offsets": [int(f.offset) for f in msg.fields],
        "itemsize": int(msg.point_step),
    })
    raw = bytes(np.asarray(msg.data, dtype=np.uint8)) if not isinstance(msg.data, (bytes, bytearray)) else bytes(msg.data)
    n = int(msg.width) * int(msg.height)
    pts = np.frombuffer(raw, dtype=dt, count=n)
    return {name: pts[name].tolist() for name in dt.names}


def dump(doc):
    json.dump(doc, sys.stdout)
    sys.stdout.write("\n")
