"""A consumer of isph-r's shared-memory path written against the PyPI `iceoryx2` bindings
(the same version as the crate) and numpy only: nothing from isph-r is imported, the payload
is read from the layout documented in src/shm/layout.rs and the README.

    shm_consumer.py --prefix isph/ --out frames.bin [--buffer N] [--idle S]

It opens or creates the services with the solver's settings (so it may start first), prints
`ready` once subscribed, then one line `cloud <step> <n>` per cloud, and appends every cloud to
`--out` as a record: step u64, time f64, n u64, x[n], z[n], pressure[n] (f64, little-endian);
sensor samples go to `<out>.sensors.json`. It stops at the solver's end event, or after
`--idle` seconds without an event (exit 3).
"""

import argparse
import ctypes
import json
import sys
import time

import iceoryx2 as iox2
import numpy as np

EVENT_FRAME, EVENT_END = 1, 2
CLOUD_MAGIC, SENSORS_MAGIC = b"ISPHCLD\0", b"ISPHSEN\0"

# the fixed cloud header (64 bytes) and a column descriptor (40 bytes), little-endian
CLOUD_HEADER = np.dtype(
    [
        ("magic", "S8"),
        ("version", "<u4"),
        ("column_count", "<u4"),
        ("step", "<u8"),
        ("time", "<f8"),
        ("particle_count", "<u8"),
        ("payload_bytes", "<u8"),
        ("publish_wall_ns", "<u8"),
        ("spacing", "<f8"),
    ]
)
DESCRIPTOR = np.dtype(
    [("name", "S16"), ("unit", "S8"), ("dtype", "<u4"), ("element_size", "<u4"), ("offset", "<u8")]
)
SENSORS_HEADER = np.dtype(
    [
        ("magic", "S8"),
        ("version", "<u4"),
        ("sensor_count", "<u4"),
        ("step", "<u8"),
        ("time", "<f8"),
        ("publish_wall_ns", "<u8"),
        ("names_offset", "<u4"),
        ("names_bytes", "<u4"),
    ]
)
assert CLOUD_HEADER.itemsize == 64 and DESCRIPTOR.itemsize == 40 and SENSORS_HEADER.itemsize == 48


def open_service(node, name, buffer):
    """The solver's settings exactly (src/shm/mod.rs `open_pubsub`), so whichever side comes
    first creates a service the other can open."""
    return (
        node.service_builder(iox2.ServiceName.new(name))
        .publish_subscribe(iox2.Slice[ctypes.c_uint8])
        .payload_alignment(iox2.Alignment.new(8))
        .enable_safe_overflow(True)
        .subscriber_max_buffer_size(buffer)
        .history_size(1)
        .subscriber_max_borrowed_samples(2)
        .max_subscribers(8)
        .max_publishers(1)
        .open_or_create()
    )


def payload(sample):
    """The sample's bytes as a read-only numpy array over shared memory (no copy)."""
    n = sample.header.number_of_elements  # bytes, for a [u8] slice
    return np.frombuffer(sample.payload().as_memory_view(), dtype=np.uint8, count=n)


def read_cloud(buf):
    h = np.frombuffer(buf, CLOUD_HEADER, count=1)[0]
    if h["magic"] != CLOUD_MAGIC.rstrip(b"\0") or h["version"] != 1:
        raise ValueError(f"not an isph-r cloud v1: {h['magic']!r} v{h['version']}")
    if h["payload_bytes"] != len(buf):
        raise ValueError(f"header says {h['payload_bytes']} bytes, sample has {len(buf)}")
    n = int(h["particle_count"])
    desc = np.frombuffer(buf, DESCRIPTOR, count=int(h["column_count"]), offset=64)
    cols = {}
    for d in desc:
        dt = {8: np.float64, 2: np.uint8}[int(d["dtype"])]
        cols[d["name"].decode()] = np.frombuffer(buf, dt, count=n, offset=int(d["offset"]))
    return h, cols


def read_sensors(buf):
    h = np.frombuffer(buf, SENSORS_HEADER, count=1)[0]
    if h["magic"] != SENSORS_MAGIC.rstrip(b"\0") or h["version"] != 1:
        raise ValueError("not an isph-r sensor sample v1")
    m = int(h["sensor_count"])
    values = np.frombuffer(buf, np.float64, count=m, offset=48)
    block = bytes(buf[int(h["names_offset"]) : int(h["names_offset"]) + int(h["names_bytes"])])
    strings = block.split(b"\0")[:-1]
    names = [s.decode() for s in strings[0::2]]
    return h, names, values


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--prefix", default="isph/")
    ap.add_argument("--out", required=True)
    ap.add_argument("--buffer", type=int, default=8)
    ap.add_argument("--idle", type=float, default=60.0)
    a = ap.parse_args()

    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)  # not the "no config file" warning
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    clouds = open_service(node, a.prefix + "particles", a.buffer).subscriber_builder().create()
    sensors = open_service(node, a.prefix + "sensors", a.buffer).subscriber_builder().create()
    events = node.service_builder(iox2.ServiceName.new(a.prefix + "events")).event().open_or_create()
    listener = events.listener_builder().create()
    print("ready", flush=True)

    out = open(a.out, "wb")
    sensor_rows = []
    last_event = time.monotonic()
    ended = False
    while not ended:
        ids = [e.id.as_value for e in listener.timed_wait(iox2.Duration.from_millis(200))]
        if ids:
            last_event = time.monotonic()
        ended = EVENT_END in ids
        while (s := clouds.receive()) is not None:
            h, cols = read_cloud(payload(s))
            n = int(h["particle_count"])
            out.write(np.array([h["step"]], "<u8").tobytes())
            out.write(np.array([h["time"]], "<f8").tobytes())
            out.write(np.array([n], "<u8").tobytes())
            for c in ("x", "z", "pressure"):
                out.write(cols[c].astype("<f8").tobytes())
            out.flush()
            del cols, s  # give the sample back
            print(f"cloud {int(h['step'])} {n}", flush=True)
        while (s := sensors.receive()) is not None:
            h, names, values = read_sensors(payload(s))
            sensor_rows.append(
                {
                    "step": int(h["step"]),
                    "time": float(h["time"]),
                    "values": {k: (None if np.isnan(v) else float(v)) for k, v in zip(names, values)},
                }
            )
            del s
        if not ended and time.monotonic() - last_event > a.idle:
            print(f"no event for {a.idle} s", file=sys.stderr)
            sys.exit(3)
    out.close()
    with open(a.out + ".sensors.json", "w") as f:
        json.dump(sensor_rows, f)
    print("end", flush=True)


if __name__ == "__main__":
    main()
