#!/usr/bin/env python3
"""Interoperability check of ratbot-gait / ratbot-spine against Eclipse Cyclone DDS.

Cyclone DDS is the default RMW of ROS 2 Jazzy, so this is what `ros2 topic echo` /
`ros2 topic pub` on a stock install talk to our rustdds-based nodes with. The ROS 2
message types are defined here by hand as `cyclonedds.idl` structs with the names
rosidl/rmw_cyclonedds give them on the wire (`pkg::msg::dds_::T_`, FINAL
extensibility, XCDR1 `00 01 00 00` encapsulation), independently of our Rust code.

Run by `run.sh` (which starts the nodes inside `launch-scripts/netns-run`); it opens
only DDS participants itself and refuses to run outside the private namespace.

Checks (each failure is printed as `FAIL <check>: <why>`, exit 1 if any failed):
  wire.python_xcdr1   what the Python writer sends starts with 00 01 00 00 (XCDR1 LE)
  echo.gait_state     rt/gait/state arrives and decodes: phase in [0,1), leg names, arrays
  echo.spine_state    rt/spine/state arrives and decodes: flexion finite, gait_phase in [0,1)
  echo.joint_commands rt/joint_commands (sensor_msgs/JointState) from both nodes, finite
  pre.not_commanded_yet  the nodes are not already at the commanded values
  pub.matched         a reliable/volatile/keep-last-10 writer on rt/gait/command matches
                      both nodes' readers (the bad command below goes out on it)
  pub.matched_topic_pub_qos  so does a reliable/transient-local/keep-last-1 writer, the QoS
                      `ros2 topic pub` really uses in Humble..Jazzy (the good command goes on it)
  pub.stride_freq     after GaitCommand(2.5, BALANCE_SPINE, 0.3): gait.stride_frequency == 2.5
  pub.controller      ... and spine.controller == 2, spine.amplitude == 0.3
  bad.kept            after GaitCommand(NaN, ...): gait keeps 2.5 and keeps publishing
  bad.kept_spine      ... and the spine keeps BALANCE_SPINE and keeps publishing
  rosout.error        the refusal shows on rt/rosout as level 40 from logger ratbot_gait
                      (skipped with --no-rosout)
  wire.rtps_encap     (skip with --no-sniff) every user-data RTPS DATA payload seen on
                      lo, from either implementation, has a CDR/XCDR1 encapsulation id
  wire.coalesced      (skip with --no-sniff) our nodes send the topics of one cycle in one
                      datagram per reader (rt/gait/state and rt/joint_commands of the gait),
                      which the echo checks above decoded on the Cyclone side
"""

import argparse
import math
import os
import socket
import struct
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional

try:
    from cyclonedds.core import Qos, Policy
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.topic import Topic
    from cyclonedds.sub import DataReader
    from cyclonedds.pub import DataWriter
    from cyclonedds.util import duration
    from cyclonedds.idl import IdlStruct
    from cyclonedds.idl.annotations import final
    from cyclonedds.idl.types import uint8, uint32, uint64, int32, float64, sequence
except ImportError as e:  # pragma: no cover - environment problem, not a check failure
    print(f"ERROR: cannot import the cyclonedds Python binding ({e}); pip install cyclonedds", file=sys.stderr)
    sys.exit(2)


# ---------------------------------------------------------------------------
# ROS 2 types as rosidl_typesupport / rmw_cyclonedds name and lay them out.
# Field order and types follow msgs/ratbot_msgs/msg/*.msg and msgs/vendor/*.
# ---------------------------------------------------------------------------

@final
@dataclass
class Time_(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@final
@dataclass
class Header_(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time_ = field(default_factory=Time_)
    frame_id: str = ""


@final
@dataclass
class GaitCommand_(IdlStruct, typename="ratbot_msgs::msg::dds_::GaitCommand_"):
    stride_frequency: float64 = 0.0
    controller: uint8 = 0
    spine_amplitude: float64 = 0.0


@final
@dataclass
class GaitState_(IdlStruct, typename="ratbot_msgs::msg::dds_::GaitState_"):
    header: Header_ = field(default_factory=Header_)
    stride_frequency: float64 = 0.0
    stride_length: float64 = 0.0
    phase: float64 = 0.0
    stride_count: uint64 = 0
    support_diagonal: uint8 = 0
    leg_names: sequence[str] = field(default_factory=list)
    stride_offset: sequence[float64] = field(default_factory=list)
    foot_height: sequence[float64] = field(default_factory=list)
    stance: sequence[bool] = field(default_factory=list)
    mid_stance_fore_offset: float64 = 0.0
    mid_stance_hind_offset: float64 = 0.0


@final
@dataclass
class SpineState_(IdlStruct, typename="ratbot_msgs::msg::dds_::SpineState_"):
    header: Header_ = field(default_factory=Header_)
    controller: uint8 = 0
    flexion: float64 = 0.0
    balance_flexion: float64 = 0.0
    balance_flexion_target: float64 = 0.0
    amplitude: float64 = 0.0
    time_scale: float64 = 0.0
    warped_phase: float64 = 0.0
    com_distance: float64 = 0.0
    support_diagonal: uint8 = 0
    saturated: bool = False
    gait_phase: float64 = 0.0
    stride_count: uint64 = 0


@final
@dataclass
class JointState_(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header_ = field(default_factory=Header_)
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


@final
@dataclass
class Log_(IdlStruct, typename="rcl_interfaces::msg::dds_::Log_"):
    stamp: Time_ = field(default_factory=Time_)
    level: uint8 = 0
    name: str = ""
    msg: str = ""
    file: str = ""
    function: str = ""
    line: uint32 = 0


BALANCE_SPINE = 2
LOG_ERROR = 40
LEG_NAMES = ["lf", "rf", "lh", "rh"]

# What rmw_cyclonedds puts on every ROS 2 reader/writer: XCDR1 only.
XCDR1_ONLY = Policy.DataRepresentation(use_cdrv0_representation=True, use_xcdrv2_representation=False)

# `ros2 topic echo` / `ros2 topic pub` defaults (rclpy QoSProfile(depth=10)):
# reliable, volatile, keep last 10.
ROS_DEFAULT_QOS = Qos(
    Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
    Policy.Durability.Volatile,
    Policy.History.KeepLast(10),
    XCDR1_ONLY,
)

# What `ros2 topic pub` really uses since ros2cli PR #653 (Humble, Jazzy): reliable,
# transient local, keep last 1 (pub.py get_pub_qos_profile()). A transient-local writer
# matches volatile readers, so our nodes' reliable/volatile/keep-last-10 readers must
# match it.
ROS2_TOPIC_PUB_QOS = Qos(
    Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
    Policy.Durability.TransientLocal,
    Policy.History.KeepLast(1),
    XCDR1_ONLY,
)

# rcl's /rosout publisher QoS (Jazzy rcl_qos_profile_rosout_default): reliable,
# transient local, keep last 1000, lifespan 10 s. A reader asking for transient
# local also gets the records logged before it joined; it matches a volatile or
# transient-local reliable writer.
ROSOUT_READER_QOS = Qos(
    Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
    Policy.Durability.TransientLocal,
    Policy.History.KeepLast(1000),
    XCDR1_ONLY,
)


# ---------------------------------------------------------------------------
# Collecting samples
# ---------------------------------------------------------------------------

class Collector:
    """Drains readers in a background thread and keeps recent samples per topic."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.readers: Dict[str, DataReader] = {}
        self.samples: Dict[str, List] = {}
        self.times: Dict[str, List[float]] = {}
        self.decode_errors: Dict[str, str] = {}
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def add(self, name: str, reader: DataReader) -> None:
        self.readers[name] = reader
        self.samples[name] = []
        self.times[name] = []

    def start(self) -> None:
        self.thread.start()

    def _run(self) -> None:
        while not self.stop.is_set():
            for name, r in self.readers.items():
                try:
                    got = r.take(N=100)
                except Exception as e:  # noqa: BLE001 - report, keep going
                    with self.lock:
                        self.decode_errors[name] = repr(e)
                    continue
                if got:
                    now = time.monotonic()
                    with self.lock:
                        for s in got:
                            # take() yields InvalidSample for dispose/unregister notices
                            if isinstance(s, IdlStruct):
                                self.samples[name].append(s)
                                self.times[name].append(now)
                        # bound memory
                        if len(self.samples[name]) > 5000:
                            del self.samples[name][:-2000]
                            del self.times[name][:-2000]
            time.sleep(0.01)

    def since(self, name: str, t0: float) -> List:
        with self.lock:
            return [s for s, t in zip(self.samples[name], self.times[name]) if t >= t0]

    def all(self, name: str) -> List:
        with self.lock:
            return list(self.samples[name])


def wait_until(pred: Callable[[], bool], timeout: float, step: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return pred()


# ---------------------------------------------------------------------------
# Optional RTPS sniffer (AF_PACKET on lo; needs root, i.e. inside netns-run as root)
# ---------------------------------------------------------------------------

# RustDDS's RTPS vendor id, as it writes it in every message header.
RUSTDDS_VENDOR = "0112"


class Sniffer:
    """Records the encapsulation id of every user-data RTPS DATA payload on lo."""

    ETH_P_ALL = 0x0003
    PACKET_OUTGOING = 4

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(self.ETH_P_ALL))
        self.sock.bind(("lo", 0))
        self.sock.settimeout(0.2)
        self.stop = threading.Event()
        self.lock = threading.Lock()
        # (vendor id hex, writer entity kind hex, encapsulation hex) -> count
        self.seen: Dict[tuple, int] = {}
        # vendor id hex -> datagrams carrying user DATA of two or more writers
        self.multi_writer: Dict[str, int] = {}
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop.is_set():
            try:
                pkt, addr = self.sock.recvfrom(65535)
            except socket.timeout:
                continue
            except OSError:
                return
            if addr[2] == self.PACKET_OUTGOING:
                continue  # each loopback packet shows twice; count the incoming copy
            self._parse_frame(pkt)

    def _parse_frame(self, pkt: bytes) -> None:
        if len(pkt) < 14 + 20 + 8:
            return
        eth_type = struct.unpack_from("!H", pkt, 12)[0]
        if eth_type != 0x0800:
            return
        ip = pkt[14:]
        ihl = (ip[0] & 0x0F) * 4
        if ip[9] != 17:  # UDP
            return
        udp = ip[ihl:]
        payload = udp[8:]
        if len(payload) < 20 or payload[:4] != b"RTPS":
            return
        vendor = payload[6:8].hex()
        writers = set()
        off = 20
        while off + 4 <= len(payload):
            sid, flags = payload[off], payload[off + 1]
            le = flags & 0x01
            (length,) = struct.unpack_from("<H" if le else ">H", payload, off + 2)
            body = payload[off + 4: off + 4 + length] if length else payload[off + 4:]
            if sid == 0x15 and len(body) >= 20:  # DATA
                octets_to_iqos = struct.unpack_from("<H" if le else ">H", body, 2)[0]
                writer_id = body[8:12]
                kind = writer_id[3]
                user_defined = (kind & 0xC0) == 0x00
                if user_defined:
                    writers.add(payload[8:20] + writer_id)
                p = 4 + octets_to_iqos
                if flags & 0x02:  # inline QoS: skip the parameter list
                    while p + 4 <= len(body):
                        pid, plen = struct.unpack_from("<HH" if le else ">HH", body, p)
                        p += 4 + plen
                        if pid == 0x0001:  # PID_SENTINEL
                            break
                if user_defined and (flags & 0x04) and p + 4 <= len(body):
                    key = (vendor, f"{kind:02x}", body[p:p + 4].hex())
                    with self.lock:
                        self.seen[key] = self.seen.get(key, 0) + 1
            if length == 0:
                break
            off += 4 + length
        if len(writers) >= 2:
            with self.lock:
                self.multi_writer[vendor] = self.multi_writer.get(vendor, 0) + 1

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=1)
        self.sock.close()


# ---------------------------------------------------------------------------
# Checks
# ---------------------------------------------------------------------------

class Report:
    def __init__(self) -> None:
        self.failed: List[str] = []
        self.passed: List[str] = []
        self.skipped: List[str] = []

    def ok(self, name: str, detail: str = "") -> None:
        self.passed.append(name)
        print(f"PASS {name}{': ' + detail if detail else ''}", flush=True)

    def fail(self, name: str, why: str) -> None:
        self.failed.append(name)
        print(f"FAIL {name}: {why}", flush=True)

    def skip(self, name: str, why: str) -> None:
        self.skipped.append(name)
        print(f"SKIP {name}: {why}", flush=True)

    def check(self, name: str, cond: bool, why: str, detail: str = "") -> bool:
        if cond:
            self.ok(name, detail)
        else:
            self.fail(name, why)
        return cond


def bad_gait_state(s: GaitState_) -> Optional[str]:
    if not (math.isfinite(s.phase) and 0.0 <= s.phase < 1.0):
        return f"phase {s.phase!r} not in [0,1)"
    if list(s.leg_names) != LEG_NAMES:
        return f"leg_names {list(s.leg_names)!r} != {LEG_NAMES!r}"
    for name in ("stride_offset", "foot_height", "stance"):
        arr = getattr(s, name)
        if len(arr) != 4:
            return f"{name} has {len(arr)} entries, want 4"
    for name in ("stride_frequency", "stride_length", "mid_stance_fore_offset", "mid_stance_hind_offset"):
        v = getattr(s, name)
        if not math.isfinite(v):
            return f"{name} = {v!r} not finite"
    if not all(math.isfinite(x) for x in list(s.stride_offset) + list(s.foot_height)):
        return "non-finite stride_offset/foot_height"
    if s.support_diagonal not in (0, 1):
        return f"support_diagonal {s.support_diagonal} not 0/1"
    if not (0 <= s.header.stamp.nanosec < 1_000_000_000):
        return f"header.stamp.nanosec {s.header.stamp.nanosec} out of range"
    return None


def bad_spine_state(s: SpineState_) -> Optional[str]:
    for name in ("flexion", "balance_flexion", "balance_flexion_target", "amplitude",
                 "time_scale", "warped_phase", "com_distance", "gait_phase"):
        v = getattr(s, name)
        if not math.isfinite(v):
            return f"{name} = {v!r} not finite"
    if not (0.0 <= s.gait_phase < 1.0):
        return f"gait_phase {s.gait_phase!r} not in [0,1)"
    if s.controller not in (0, 1, 2):
        return f"controller {s.controller} not 0/1/2"
    if s.support_diagonal not in (0, 1):
        return f"support_diagonal {s.support_diagonal} not 0/1"
    return None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "140")))
    ap.add_argument("--timeout", type=float, default=8.0, help="seconds allowed per wait (default 8)")
    ap.add_argument("--no-rosout", action="store_true", help="skip the /rosout check")
    ap.add_argument("--no-sniff", dest="sniff", action="store_false",
                    help="skip the RTPS encapsulation check on lo (it needs CAP_NET_RAW in the namespace; "
                         "without it the check is skipped anyway)")
    a = ap.parse_args()

    if os.environ.get("NETNS_RUN_INSIDE") != "1":
        print("ERROR: refusing to open DDS participants outside launch-scripts/netns-run "
              "(NETNS_RUN_INSIDE=1 not set); use tests/interop/run.sh", file=sys.stderr)
        return 2

    t_start = time.monotonic()
    rep = Report()

    # 0. our own serialization: FINAL struct, XCDR1 header, same bytes as rosidl CDR.
    ser = GaitCommand_(stride_frequency=2.5, controller=BALANCE_SPINE, spine_amplitude=0.3).serialize(use_version_2=False)
    want = bytes.fromhex("00010000") + struct.pack("<d", 2.5) + bytes([2]) + b"\0" * 7 + struct.pack("<d", 0.3)
    rep.check("wire.python_xcdr1", ser == want,
              f"Python GaitCommand bytes {ser.hex()} != expected {want.hex()}",
              ser[:4].hex(" "))

    sniffer = None
    if a.sniff:
        try:
            sniffer = Sniffer()
        except OSError as e:
            rep.skip("wire.rtps_encap", f"cannot open AF_PACKET socket on lo: {e}")

    dp = DomainParticipant(a.domain)
    t_gait = Topic(dp, "rt/gait/state", GaitState_)
    t_spine = Topic(dp, "rt/spine/state", SpineState_)
    t_cmd = Topic(dp, "rt/gait/command", GaitCommand_)
    col = Collector()
    col.add("gait", DataReader(dp, t_gait, qos=ROS_DEFAULT_QOS))
    col.add("spine", DataReader(dp, t_spine, qos=ROS_DEFAULT_QOS))
    col.add("joints", DataReader(dp, Topic(dp, "rt/joint_commands", JointState_), qos=ROS_DEFAULT_QOS))
    if not a.no_rosout:
        t_log = Topic(dp, "rt/rosout", Log_)
        col.add("rosout", DataReader(dp, t_log, qos=ROSOUT_READER_QOS))
    writer = DataWriter(dp, t_cmd, qos=ROS_DEFAULT_QOS)            # brief: volatile, depth 10
    pub_writer = DataWriter(dp, t_cmd, qos=ROS2_TOPIC_PUB_QOS)     # real `ros2 topic pub` default
    col.start()

    # 1. echo: states arrive and decode with sane values.
    ok = wait_until(lambda: len(col.all("gait")) >= 5, a.timeout)
    gs = col.all("gait")
    if not ok:
        why = f"{len(gs)} samples in {a.timeout}s (want >= 5)"
        if col.decode_errors.get("gait"):
            why += f"; reader error {col.decode_errors['gait']}"
        rep.fail("echo.gait_state", why)
    else:
        bad = [b for b in (bad_gait_state(s) for s in gs) if b]
        rep.check("echo.gait_state", not bad, f"{len(bad)}/{len(gs)} bad samples, first: {bad[:1]}",
                  f"{len(gs)} samples, stride_frequency {gs[-1].stride_frequency}, phase {gs[-1].phase:.3f}, "
                  f"leg_names {list(gs[-1].leg_names)}")

    ok = wait_until(lambda: len(col.all("spine")) >= 5, a.timeout)
    ss = col.all("spine")
    if not ok:
        why = f"{len(ss)} samples in {a.timeout}s (want >= 5)"
        if col.decode_errors.get("spine"):
            why += f"; reader error {col.decode_errors['spine']}"
        rep.fail("echo.spine_state", why)
    else:
        bad = [b for b in (bad_spine_state(s) for s in ss) if b]
        rep.check("echo.spine_state", not bad, f"{len(bad)}/{len(ss)} bad samples, first: {bad[:1]}",
                  f"{len(ss)} samples, controller {ss[-1].controller}, flexion {ss[-1].flexion:.4f}")

    ok = wait_until(lambda: any("spine" in s.name for s in col.all("joints"))
                    and any("spine" not in s.name for s in col.all("joints")), a.timeout)
    js = col.all("joints")
    if not ok:
        rep.fail("echo.joint_commands", f"{len(js)} JointState samples in {a.timeout}s, want some from "
                 f"both ratbot-gait (legs) and ratbot-spine ('spine')")
    else:
        bad = [s for s in js if not s.name or len(s.position) != len(s.name)
               or not all(math.isfinite(x) for x in s.position)]
        names = sorted({n for s in js for n in s.name})
        rep.check("echo.joint_commands", not bad,
                  f"{len(bad)}/{len(js)} JointState samples with empty/mismatched/non-finite position",
                  f"{len(js)} samples, joints {names}")

    # Preconditions: the command below must change something, or its checks prove nothing.
    if gs and ss:
        rep.check("pre.not_commanded_yet",
                  gs[-1].stride_frequency != 2.5 and (ss[-1].controller, ss[-1].amplitude) != (BALANCE_SPINE, 0.3),
                  f"nodes already at the commanded values before the command (gait {gs[-1].stride_frequency} Hz, "
                  f"spine controller {ss[-1].controller} amplitude {ss[-1].amplitude}); start them as run.sh does",
                  f"gait {gs[-1].stride_frequency} Hz, spine controller {ss[-1].controller} amplitude {ss[-1].amplitude}")

    # 2. pub: both nodes' /gait/command readers must match our writer before we write
    # (like `ros2 topic pub`, which waits for matching subscriptions).
    matched = wait_until(lambda: writer.get_publication_matched_status().current_count >= 2, a.timeout)
    n = writer.get_publication_matched_status().current_count
    rep.check("pub.matched", matched,
              f"reliable/volatile/depth-10 rt/gait/command writer matched {n} reader(s), want 2 (gait, spine)",
              f"{n} readers")
    matched_tl = wait_until(lambda: pub_writer.get_publication_matched_status().current_count >= 2, a.timeout)
    n_tl = pub_writer.get_publication_matched_status().current_count
    rep.check("pub.matched_topic_pub_qos", matched_tl,
              f"reliable/transient-local/depth-1 (`ros2 topic pub` default) writer matched {n_tl} reader(s), "
              f"want 2 (gait, spine)", f"{n_tl} readers")
    if n >= 1:
        t0 = time.monotonic()
        # The good command goes out with `ros2 topic pub`'s own QoS if that writer matched.
        (pub_writer if n_tl >= 2 else writer).write(
            GaitCommand_(stride_frequency=2.5, controller=BALANCE_SPINE, spine_amplitude=0.3))
        got = wait_until(lambda: any(s.stride_frequency == 2.5 for s in col.since("gait", t0)), a.timeout)
        last = col.since("gait", t0)
        rep.check("pub.stride_freq", got,
                  f"gait stride_frequency never became 2.5 within {a.timeout}s "
                  f"(last {last[-1].stride_frequency if last else 'no samples'})",
                  f"after {time.monotonic() - t0:.2f}s")
        got = wait_until(lambda: any(s.controller == BALANCE_SPINE and abs(s.amplitude - 0.3) < 1e-9
                                     for s in col.since("spine", t0)), a.timeout)
        last = col.since("spine", t0)
        rep.check("pub.controller", got,
                  f"spine controller/amplitude never became 2/0.3 within {a.timeout}s "
                  f"(last {(last[-1].controller, last[-1].amplitude) if last else 'no samples'})",
                  f"after {time.monotonic() - t0:.2f}s")

        # 3. a bad command: refused, gait keeps 2.5 and keeps publishing.
        time.sleep(0.3)
        t1 = time.monotonic()
        writer.write(GaitCommand_(stride_frequency=float("nan"), controller=BALANCE_SPINE, spine_amplitude=0.3))
        time.sleep(2.0)
        after = col.since("gait", t1 + 0.5)
        rep.check("bad.kept",
                  len(after) >= 3 and all(s.stride_frequency == 2.5 for s in after),
                  f"{len(after)} gait states in the 1.5 s after the NaN command (want >= 3, all 2.5): "
                  f"{sorted(set(s.stride_frequency for s in after))}",
                  f"{len(after)} states in 1.5 s, all stride_frequency 2.5")
        sp_after = col.since("spine", t1 + 0.5)
        rep.check("bad.kept_spine",
                  len(sp_after) >= 3 and all(s.controller == BALANCE_SPINE for s in sp_after),
                  f"{len(sp_after)} spine states in the 1.5 s after the NaN command (want >= 3, all controller 2): "
                  f"{sorted(set(s.controller for s in sp_after))}",
                  f"{len(sp_after)} states, controller 2")
    else:
        for c in ("pub.stride_freq", "pub.controller", "bad.kept", "bad.kept_spine"):
            rep.fail(c, "no matched /gait/command reader; nothing sent")

    # 4. rosout: the refusal as an ERROR log from ratbot_gait.
    if not a.no_rosout:
        def refusals() -> List[Log_]:
            return [m for m in col.all("rosout") if m.level == LOG_ERROR and "refused" in m.msg]
        wait_until(lambda: any(m.name == "ratbot_gait" for m in refusals()), 3.0)
        errs = refusals()
        gait_errs = [m for m in errs if m.name == "ratbot_gait"]
        if gait_errs:
            rep.ok("rosout.error", f"{len(errs)} ERROR log(s), e.g. [{gait_errs[0].name}] {gait_errs[0].msg!r}")
        else:
            logs = col.all("rosout")
            rep.fail("rosout.error", f"no level-40 'refused' log from ratbot_gait on rt/rosout "
                     f"({len(logs)} log(s) received: {[(m.name, m.level, m.msg[:60]) for m in logs[-5:]]})")

    if sniffer is not None:
        time.sleep(0.2)
        sniffer.close()
        seen = dict(sniffer.seen)
        good = {"0001", "0000"}  # CDR_LE, CDR_BE (XCDR1 for FINAL types)
        bad = {k: v for k, v in seen.items() if k[2][:4] not in good}
        vendors = sorted({k[0] for k in seen})
        summary = ", ".join(f"vendor {v} kind {k} encap {e[:4]} opts {e[4:]}: {c}" for (v, k, e), c in sorted(seen.items()))
        if not seen:
            rep.fail("wire.rtps_encap", "no user-data RTPS DATA seen on lo")
        else:
            rep.check("wire.rtps_encap", not bad and len(vendors) >= 2,
                      f"non-XCDR1 encapsulation or one vendor only: {summary}", summary)
        multi = dict(sniffer.multi_writer)
        ours = multi.get(RUSTDDS_VENDOR, 0)
        rep.check("wire.coalesced", ours > 0,
                  f"no datagram from vendor {RUSTDDS_VENDOR} carried DATA of two writers "
                  f"(by vendor: {multi})", f"{ours} datagrams from vendor {RUSTDDS_VENDOR} "
                  f"carried DATA of two or more writers (by vendor: {multi})")

    col.stop.set()
    col.thread.join(timeout=1)
    elapsed = time.monotonic() - t_start
    print(f"cyclone_interop: checks took {elapsed:.1f}s", flush=True)
    # The plain closing line CI reads: 'N passed, N failed[, N skipped]'.
    print(f"cyclone_interop: {len(rep.passed)} passed, {len(rep.failed)} failed"
          + (f", {len(rep.skipped)} skipped" if rep.skipped else ""), flush=True)
    return 1 if rep.failed else 0


if __name__ == "__main__":
    sys.exit(main())
