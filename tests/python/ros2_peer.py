"""An independent DDS peer of the isph-r node: Eclipse Cyclone DDS (PyPI `cyclonedds`).

The message types are written here from msgs/*.msg (and the standard ROS 2 definitions they
use) as IdlStructs with the ROS 2 DDS type names, so nothing is shared with the Rust side but
the .msg files. Run it inside a private network namespace only (tests/ros2.rs does).

Modes (first argument):
  goring   publish a Goring (1978) solitary-paddle trajectory on /wavemaker/piston, sampled every
           --interval s, a few samples ahead of the node (--lead s) as its /isph/status comes
           in; record /isph/pressure, /isph/particles, /isph/status until the node reaches --end.
  bad      publish a valid ramp on /wavemaker/piston with invalid commands mixed in (NaN,
           infinite velocity, a stamp going backwards, an absurd jump); record the status.
  listen   only subscribe (for `isph-r replay --ros2`) until --end is reached or --idle s pass
           without a message.
  types    start no DDS; print the layout of the IdlStructs above (ROS type name, then each
           field's name and ROS type), for tests/ros2.rs to compare with msgs/*.msg.

Prints one JSON document on stdout: what was received.
"""
import argparse
import json
import math
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int32, sequence, uint8, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from common import cloud_columns  # noqa: E402


# --- message types, in .msg field order ------------------------------------------------------

@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
class PointField(IdlStruct, typename="sensor_msgs::msg::dds_::PointField_"):
    name: str
    offset: uint32
    datatype: uint8
    count: uint32


@dataclass
class PointCloud2(IdlStruct, typename="sensor_msgs::msg::dds_::PointCloud2_"):
    header: Header
    height: uint32
    width: uint32
    fields: sequence[PointField]
    is_bigendian: bool
    point_step: uint32
    row_step: uint32
    data: sequence[uint8]
    is_dense: bool


@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time


@dataclass
class PistonCommand(IdlStruct, typename="isph_msgs::msg::dds_::PistonCommand_"):
    stamp: Time
    position: float64
    velocity: float64
    acceleration: sequence[float64, 1]


@dataclass
class PressureSensor(IdlStruct, typename="isph_msgs::msg::dds_::PressureSensor_"):
    name: str
    position: Point
    pressure: float64


@dataclass
class PressureSensorArray(IdlStruct, typename="isph_msgs::msg::dds_::PressureSensorArray_"):
    header: Header
    sensors: sequence[PressureSensor]


@dataclass
class WaveGauge(IdlStruct, typename="isph_msgs::msg::dds_::WaveGauge_"):
    name: str
    kind: str
    position: Point
    value: float64


@dataclass
class WaveGaugeArray(IdlStruct, typename="isph_msgs::msg::dds_::WaveGaugeArray_"):
    header: Header
    gauges: sequence[WaveGauge]


@dataclass
class SolverStatus(IdlStruct, typename="isph_msgs::msg::dds_::SolverStatus_"):
    stamp: Time
    step: uint64
    time: float64
    dt: float64
    solver_iterations: uint32
    residual: float64
    particle_count: uint32
    wall_time: float64
    rejected_inputs: uint64


# --- Goring (1978) solitary-wave paddle law ---------------------------------------------------
# x = (H/(k d)) [tanh(chi) + tanh(k lam)], chi = k (c t - x - lam), k = sqrt(3H/(4d^3)),
# c = sqrt(g (d + H)); k*lam = 3.8 (the motion window, as isph-r's wavemaker docs state);
# u = (cH/d) / (cosh^2 chi + H/d). At rest at 0 before t = 0, holding x(T) after
# T = (2 lam + S tanh(k lam))/c, S = 2H/(k d).
KAPPA_LAMBDA = 3.80


class Goring:
    def __init__(self, height, depth, gravity):
        self.h, self.d = height, depth
        self.k = math.sqrt(3.0 * height / (4.0 * depth ** 3))
        self.c = math.sqrt(gravity * (depth + height))
        self.lam = KAPPA_LAMBDA / self.k
        self.amp = height / (self.k * depth)
        self.end_x = 2.0 * self.amp * math.tanh(KAPPA_LAMBDA)
        self.duration = (2.0 * self.lam + self.end_x) / self.c

    def state(self, t):
        if t < 0.0:
            return 0.0, 0.0
        if t > self.duration:
            return self.end_x, 0.0
        tkl = math.tanh(KAPPA_LAMBDA)
        f = lambda x: x - self.amp * (math.tanh(self.k * (self.c * t - x - self.lam)) + tkl)
        lo, hi = self.amp * (tkl - 1.0), 2.0 * self.amp
        for _ in range(200):  # bisection: f is increasing (f' in [1, 1 + H/d])
            mid = 0.5 * (lo + hi)
            if f(mid) > 0.0:
                hi = mid
            else:
                lo = mid
            if hi - lo < 1e-15:
                break
        x = 0.5 * (lo + hi)
        chi = self.k * (self.c * t - x - self.lam)
        r = self.h / self.d
        u = self.c * r / (math.cosh(chi) ** 2 + r)
        return x, u


# --- plumbing ---------------------------------------------------------------------------------

def stamp(t):
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def secs(tm):
    return tm.sec + tm.nanosec * 1e-9


TYPES = {"status": SolverStatus, "pressure": PressureSensorArray, "gauges": WaveGaugeArray,
         "clock": Clock, "particles": PointCloud2}

RELIABLE = Qos(Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=200)),
               Policy.Durability.Volatile, Policy.History.KeepLast(1000))
SENSOR = Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile, Policy.History.KeepLast(5))


class Peer:
    def __init__(self, ns, want_cloud):
        self.dp = DomainParticipant(0)
        p = lambda name: ("rt" + ns.rstrip("/") + "/" + name)
        self.readers = {
            "status": DataReader(self.dp, Topic(self.dp, p("isph/status"), SolverStatus), qos=RELIABLE),
            "pressure": DataReader(self.dp, Topic(self.dp, p("isph/pressure"), PressureSensorArray), qos=RELIABLE),
            "gauges": DataReader(self.dp, Topic(self.dp, p("isph/wave_gauges"), WaveGaugeArray), qos=RELIABLE),
            "clock": DataReader(self.dp, Topic(self.dp, "rt/clock", Clock), qos=RELIABLE),
        }
        if want_cloud:
            self.readers["particles"] = DataReader(
                self.dp, Topic(self.dp, p("isph/particles"), PointCloud2), qos=SENSOR)
        self.writer = DataWriter(self.dp, Topic(self.dp, p("wavemaker/piston"), PistonCommand), qos=RELIABLE)
        self.got = {k: [] for k in self.readers}
        self.last_time = -1.0
        self.last_status = None
        self.last_message = time.monotonic()
        self.first_message = None
        self.count = 0
        self.cloud_checked = None

    def wait_matched(self, writer, timeout):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            ok = all(len(r.get_matched_publications()) > 0 for r in self.readers.values())
            if ok and (not writer or len(self.writer.get_matched_subscriptions()) > 0):
                return time.monotonic() - t0
            time.sleep(0.02)
        raise SystemExit("no isph-r node matched within %.0f s" % timeout)

    def poll(self):
        n = 0
        for k, r in self.readers.items():
            for m in r.take(N=200):
                if not isinstance(m, TYPES[k]):
                    continue  # an invalid sample (e.g. a writer's end of life)
                n += 1
                now = time.monotonic()
                if self.first_message is None:
                    self.first_message = now
                if k == "status":
                    self.got[k].append({"step": m.step, "time": m.time, "rejected_inputs": m.rejected_inputs,
                                        "particle_count": m.particle_count})
                    self.last_time = max(self.last_time, m.time)
                    self.last_status = m
                elif k == "pressure":
                    self.got[k].append({"stamp": secs(m.header.stamp), "frame_id": m.header.frame_id,
                                        "sensors": {s.name: s.pressure for s in m.sensors}})
                elif k == "gauges":
                    self.got[k].append({"stamp": secs(m.header.stamp),
                                        "gauges": {g.name: g.value for g in m.gauges}})
                elif k == "clock":
                    self.got[k].append(secs(m.clock))
                elif k == "particles":
                    cols = cloud_columns(m)
                    self.got[k].append({"stamp": secs(m.header.stamp), "width": m.width,
                                        "fields": [f.name for f in m.fields]})
                    if self.cloud_checked is None:
                        self.cloud_checked = {
                            "points": len(cols["x"]),
                            "y_all_zero": all(v == 0.0 for v in cols["y"]),
                            "finite": all(math.isfinite(v) for v in cols["x"] + cols["z"] + cols["pressure"]),
                            "z_range": [min(cols["z"]), max(cols["z"])],
                        }
        self.count += n
        if n:
            self.last_message = time.monotonic()
        return n

    def result(self, extra):
        span = (self.last_message - self.first_message) if self.first_message else 0.0
        out = {k: v for k, v in self.got.items()}
        out.update({
            "messages": self.count,
            "seconds": span,
            "messages_per_second": self.count / span if span > 0 else 0.0,
            "clouds_per_second": len(self.got.get("particles", [])) / span if span > 0 else 0.0,
            "cloud": self.cloud_checked,
        })
        out.update(extra)
        json.dump(out, sys.stdout)
        sys.stdout.write("\n")


def command(t, x, u):
    return PistonCommand(stamp=stamp(t), position=x, velocity=u, acceleration=[])


def run_goring(a):
    peer = Peer(a.namespace, want_cloud=True)
    matched = peer.wait_matched(True, a.timeout)
    law = Goring(a.height, a.depth, a.gravity)
    k, sent = 0, 0
    t_start = time.monotonic()
    # commands up to a little past the end, so the last step is covered
    k_last = int(math.ceil((a.end + a.interval) / a.interval))
    while peer.last_time < a.end - 1e-9:
        while k <= k_last and k * a.interval <= max(peer.last_time, 0.0) + a.lead:
            t = k * a.interval
            x, u = law.state(t)
            peer.writer.write(command(t, x, u))
            k, sent = k + 1, sent + 1
        if peer.poll() == 0:
            time.sleep(0.0005)
        if time.monotonic() - peer.last_message > a.timeout:
            break
    t_end = time.monotonic()
    deadline = time.monotonic() + a.idle
    while time.monotonic() < deadline:  # what is still in flight
        if peer.poll() == 0:
            time.sleep(0.01)
    peer.result({"commands_sent": sent, "matched_after": matched,
                 "loop_seconds": t_end - t_start})


def run_bad(a):
    peer = Peer(a.namespace, want_cloud=False)
    peer.wait_matched(True, a.timeout)
    # a slow ramp x = 0.01 t (m), one command every 0.02 s up to --end, with bad ones mixed in
    bad = {
        5: ("nan_position", lambda t: command(t + 0.01, float("nan"), 0.0)),
        10: ("infinite_velocity", lambda t: command(t + 0.01, 0.01 * t, float("inf"))),
        15: ("stamp_backwards", lambda t: command(t - 0.05, 0.01 * t, 0.01)),
        20: ("absurd_jump", lambda t: command(t + 0.01, 50.0, 0.0)),
        25: ("too_fast", lambda t: command(t + 0.001, 0.3, 0.01)),
    }
    sent_bad, k = [], 0
    while peer.last_time < a.end - 1e-9:
        t = k * 0.02
        if t <= a.end + 0.1:
            if k in bad:
                name, make = bad[k]
                peer.writer.write(make(t))
                sent_bad.append(name)
            peer.writer.write(command(t, 0.01 * t, 0.01))
            k += 1
        peer.poll()
        time.sleep(0.01)
        if time.monotonic() - peer.last_message > a.timeout:
            break
    deadline = time.monotonic() + a.idle
    while time.monotonic() < deadline:
        if peer.poll() == 0:
            time.sleep(0.01)
    peer.result({"bad_sent": sent_bad, "commands_sent": k})


def run_listen(a):
    peer = Peer(a.namespace, want_cloud=True)
    peer.wait_matched(False, a.timeout)
    print("matched", file=sys.stderr, flush=True)
    while peer.last_time < a.end - 1e-9 and time.monotonic() - peer.last_message < a.idle:
        if peer.poll() == 0:
            time.sleep(0.001)
    deadline = time.monotonic() + 0.3
    while time.monotonic() < deadline:
        peer.poll()
        time.sleep(0.01)
    peer.result({})


def ros_type_of(hint):
    """The .msg spelling of an IdlStruct field's type: float64, uint8[], std_msgs/Header."""
    import typing
    from cyclonedds.idl.types import sequence as seq
    if hint is bool:
        return "bool"
    if hint is str:
        return "string"
    if isinstance(hint, type) and issubclass(hint, IdlStruct):
        return ros_name(hint)
    meta = getattr(hint, "__metadata__", None)
    if meta:
        m = meta[0]
        if isinstance(m, str):
            return m
        if isinstance(m, seq):
            inner = ros_type_of(m.subtype)
            return inner + ("[<=%d]" % m.max_length if m.max_length else "[]")
    raise ValueError("unmapped type %r" % (hint,))


def ros_name(cls):
    pkg, _, _, ty = cls.__idl_typename__.split("::")
    return pkg + "/" + ty.rstrip("_")


def run_types(_a):
    import typing
    out = []
    for cls in [Time, Header, Point, PointField, PointCloud2, Clock, PistonCommand, PressureSensor,
                PressureSensorArray, WaveGauge, WaveGaugeArray, SolverStatus]:
        hints = typing.get_type_hints(cls, include_extras=True)
        out.append({"type": ros_name(cls), "dds_type": cls.__idl_typename__,
                    "fields": [[name, ros_type_of(h)] for name, h in hints.items()]})
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=["goring", "bad", "listen", "types"])
    ap.add_argument("--namespace", default="/")
    ap.add_argument("--end", type=float, default=0.0, help="the case's end time, s")
    ap.add_argument("--height", type=float, default=0.05)
    ap.add_argument("--depth", type=float, default=0.25)
    ap.add_argument("--gravity", type=float, default=9.81)
    ap.add_argument("--interval", type=float, default=0.005, help="command interval, s")
    ap.add_argument("--lead", type=float, default=0.05, help="commands ahead of the node, s")
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--idle", type=float, default=1.0)
    a = ap.parse_args()
    {"goring": run_goring, "bad": run_bad, "listen": run_listen, "types": run_types}[a.mode](a)


if __name__ == "__main__":
    main()
