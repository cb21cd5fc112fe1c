"""Shared pymavlink helpers for the slung-sitl tools and end-to-end tests.

Written against standard MAVLink / PX4 behaviour (what a script would do against PX4 SITL),
so the same code runs against PX4 and against this project's `autopilot`:

- the vehicle is system 1, component 1, heartbeat `MAV_AUTOPILOT_PX4`, modes in PX4's
  `custom_mode` layout (pymavlink's `mode_mapping()` / `px4_map` names: TAKEOFF, LOITER,
  MISSION, RTL, LAND, OFFBOARD, ...);
- every wait loop also sends our GCS HEARTBEAT at 1 Hz (wall clock), as a ground station
  must: without it the autopilot's GCS-link-loss failsafe would trigger;
- integer parameters are encoded bytewise in PARAM_SET/PARAM_VALUE's float field when
  AUTOPILOT_VERSION advertises MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE (PX4), as
  a C cast when it advertises PARAM_ENCODE_C_CAST (ArduPilot);
- the mission protocol per mavlink.io (MISSION_COUNT / MISSION_REQUEST_INT /
  MISSION_ITEM_INT / MISSION_ACK), with retries on lost messages.

Every wait is bounded; a timeout raises :class:`MavTimeout` saying what was awaited.
Only the standard library and pymavlink are used.
"""

from __future__ import annotations

import json
import math
import os
import struct
import time
from dataclasses import dataclass, field
from typing import Callable, Iterable, Optional

os.environ.setdefault("MAVLINK20", "1")  # MAVLink 2 (must be set before mavutil loads).

from pymavlink import mavutil  # noqa: E402

mavlink = mavutil.mavlink

#: Where the autopilot sends its ground-station traffic (PX4 convention).
DEFAULT_CONNECT = "udpin:127.0.0.1:14550"
#: Vehicle identity (DESIGN.md "Identity").
VEHICLE_SYSTEM = 1
VEHICLE_COMPONENT = 1
#: Our identity: a ground station (MAV_COMP_ID_MISSIONPLANNER = 190).
GCS_SYSTEM = 255
GCS_COMPONENT = 190

#: pymavlink's PX4 mode names (``mavutil.px4_map``), the ones ``set_mode`` accepts.
PX4_MODES = mavutil.px4_map


class MavError(RuntimeError):
    """A MAVLink exchange did not go as the protocol says."""


class MavTimeout(MavError):
    """Nothing (or not the right thing) arrived within the time allowed."""


def _bytewise_float_from_int(value: int) -> float:
    return struct.unpack("<f", struct.pack("<i", int(value)))[0]


def _bytewise_int_from_float(value: float) -> int:
    return struct.unpack("<i", struct.pack("<f", float(value)))[0]


_INT_PARAM_TYPES = {
    mavlink.MAV_PARAM_TYPE_UINT8,
    mavlink.MAV_PARAM_TYPE_INT8,
    mavlink.MAV_PARAM_TYPE_UINT16,
    mavlink.MAV_PARAM_TYPE_INT16,
    mavlink.MAV_PARAM_TYPE_UINT32,
    mavlink.MAV_PARAM_TYPE_INT32,
}


@dataclass
class ParamValue:
    """One PARAM_VALUE, decoded (``value`` is an int for integer types)."""

    name: str
    value: float
    param_type: int
    index: int
    count: int


@dataclass
class FetchResult:
    """The outcome of a full parameter download (PARAM_REQUEST_LIST)."""

    count: int
    by_index: dict = field(default_factory=dict)  # index -> ParamValue (first seen)
    duplicates: list = field(default_factory=list)  # indices received more than once
    counts_seen: set = field(default_factory=set)  # every param_count value seen

    def values(self) -> dict:
        """Name -> value."""
        return {p.name: p.value for p in self.by_index.values()}


class Vehicle:
    """A pymavlink connection to one autopilot, with bounded waits and a GCS heartbeat."""

    def __init__(self, conn, *, verbose: bool = False):
        self.conn = conn
        self.verbose = verbose
        self.statustexts: list[tuple[float, int, str]] = []  # (wall time, severity, text)
        self.heartbeat = None
        self.ext_state = None
        self.local_position = None
        self.global_position = None
        self.capabilities: Optional[int] = None
        self._last_gcs_hb = 0.0
        self.boot_wall = time.monotonic()

    # ---------------------------------------------------------------- connection
    @classmethod
    def connect(cls, url: str = DEFAULT_CONNECT, *, timeout: float = 20.0,
                verbose: bool = False) -> "Vehicle":
        """Open ``url`` and wait for the autopilot's HEARTBEAT (system 1, component 1)."""
        conn = mavutil.mavlink_connection(
            url, source_system=GCS_SYSTEM, source_component=GCS_COMPONENT, autoreconnect=True
        )
        v = cls(conn, verbose=verbose)
        try:
            v.wait_heartbeat(timeout)
        except Exception:
            conn.close()
            raise
        conn.target_system = VEHICLE_SYSTEM
        conn.target_component = VEHICLE_COMPONENT
        return v

    def close(self) -> None:
        try:
            self.conn.close()
        except OSError:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def udp_senders(self) -> set:
        """Addresses that sent datagrams to our ``udpin`` socket (empty for other links).
        pymavlink's udpin sends to every one of them; more than one means another vehicle
        (e.g. a second SITL) also sends to this port."""
        return set(getattr(self.conn, "clients", ()) or ())

    def send_gcs_heartbeat(self) -> None:
        self.conn.mav.heartbeat_send(
            mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE
        )
        self._last_gcs_hb = time.monotonic()

    # ---------------------------------------------------------------- receiving
    def recv(self, types=None, timeout: float = 1.0, cond: Optional[Callable] = None):
        """The next message of ``types`` (a name or a list; None = any) from the vehicle
        satisfying ``cond``, or None after ``timeout`` s. Tracks heartbeat, landed state,
        position and STATUSTEXT on the way, and keeps our GCS heartbeat going."""
        if isinstance(types, str):
            types = [types]
        deadline = time.monotonic() + timeout
        while True:
            now = time.monotonic()
            if now - self._last_gcs_hb >= 1.0:
                self.send_gcs_heartbeat()
            remaining = deadline - now
            if remaining <= 0:
                return None
            msg = self.conn.recv_match(blocking=True, timeout=min(remaining, 0.2))
            if msg is None:
                continue
            mtype = msg.get_type()
            if mtype == "BAD_DATA":
                continue
            if msg.get_srcSystem() != VEHICLE_SYSTEM:
                continue
            self._track(msg, mtype)
            if (msg.get_srcComponent() != VEHICLE_COMPONENT
                    and (types is None or mtype not in types)):
                # Other components of the vehicle (e.g. the simulator) only when asked for.
                continue
            if types is not None and mtype not in types:
                continue
            if cond is not None and not cond(msg):
                continue
            return msg

    def _track(self, msg, mtype: str) -> None:
        if mtype == "HEARTBEAT" and msg.get_srcComponent() == VEHICLE_COMPONENT:
            self.heartbeat = msg
        elif mtype == "EXTENDED_SYS_STATE":
            self.ext_state = msg
        elif mtype == "LOCAL_POSITION_NED":
            self.local_position = msg
        elif mtype == "GLOBAL_POSITION_INT":
            self.global_position = msg
        elif mtype == "STATUSTEXT":
            text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
            text = text.rstrip("\x00")
            self.statustexts.append((time.monotonic(), msg.severity, text))
            if self.verbose:
                print(f"STATUSTEXT [{msg.severity}] {text}", flush=True)

    def drain(self, seconds: float = 0.6) -> None:
        """Read and drop whatever arrives for ``seconds`` (state is still tracked): e.g. a
        repeated MISSION_ACK after a transfer whose last request the vehicle re-sent, so
        that the next exchange reads only its own replies."""
        self.recv("__NONE__", seconds)

    def wait(self, types, timeout: float, cond: Optional[Callable] = None, what: str = ""):
        """Like :meth:`recv` but raises :class:`MavTimeout` on timeout."""
        msg = self.recv(types, timeout, cond)
        if msg is None:
            raise MavTimeout(f"no {what or types} within {timeout:.1f} s")
        return msg

    def wait_heartbeat(self, timeout: float = 10.0):
        return self.wait(
            "HEARTBEAT", timeout,
            cond=lambda m: m.get_srcComponent() == VEHICLE_COMPONENT,
            what="HEARTBEAT from system 1 component 1",
        )

    def wait_until(self, predicate: Callable[[], bool], timeout: float, what: str,
                   types=None) -> None:
        """Pump messages until ``predicate()`` is true (checked after each message)."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise MavTimeout(f"{what} not reached within {timeout:.1f} s")
            self.recv(types, timeout=0.2)

    # ---------------------------------------------------------------- state
    @property
    def armed(self) -> bool:
        hb = self.heartbeat
        return bool(hb and hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)

    @property
    def mode(self) -> str:
        hb = self.heartbeat
        if hb is None:
            return "UNKNOWN"
        return mavutil.interpret_px4_mode(hb.base_mode, hb.custom_mode)

    @property
    def landed_state(self) -> int:
        s = self.ext_state
        return s.landed_state if s is not None else mavlink.MAV_LANDED_STATE_UNDEFINED

    def height(self) -> float:
        """Height above the local origin, m (−LOCAL_POSITION_NED.z), NaN if unknown."""
        lp = self.local_position
        return -lp.z if lp is not None else float("nan")

    def wait_mode(self, name: str, timeout: float = 10.0) -> None:
        self.wait_until(lambda: self.mode == name, timeout, f"mode {name} (now {self.mode})",
                        types="HEARTBEAT")

    def wait_armed(self, armed: bool, timeout: float = 10.0) -> None:
        self.wait_until(lambda: self.armed == armed, timeout,
                        "armed" if armed else "disarmed", types="HEARTBEAT")

    def statustext_since(self, t0: float) -> list[str]:
        return [t for (ts, _sev, t) in self.statustexts if ts >= t0]

    # ---------------------------------------------------------------- commands
    def command_long(self, command: int, params: Iterable[float] = (), *,
                     timeout: float = 2.0, retries: int = 3, target_component: int = None):
        """Send COMMAND_LONG and return its COMMAND_ACK (retrying with an incremented
        `confirmation`, per the command protocol). Raises MavTimeout if never acked."""
        p = [float(v) for v in params]
        p += [0.0] * (7 - len(p))
        comp = VEHICLE_COMPONENT if target_component is None else target_component
        for confirmation in range(retries + 1):
            self.conn.mav.command_long_send(VEHICLE_SYSTEM, comp, command, confirmation, *p[:7])
            ack = self.recv("COMMAND_ACK", timeout, cond=lambda m: m.command == command)
            if ack is None:
                continue
            if ack.result == mavlink.MAV_RESULT_IN_PROGRESS:
                # Wait for the final result.
                ack = self.wait("COMMAND_ACK", 10.0, cond=lambda m: m.command == command
                                and m.result != mavlink.MAV_RESULT_IN_PROGRESS,
                                what=f"final COMMAND_ACK for {command}")
            return ack
        raise MavTimeout(f"no COMMAND_ACK for command {command} after {retries + 1} tries")

    def command_int(self, command: int, frame: int, params=(0, 0, 0, 0), x: int = 0, y: int = 0,
                    z: float = 0.0, *, timeout: float = 2.0, retries: int = 3):
        """Send COMMAND_INT and return its COMMAND_ACK."""
        p = [float(v) for v in params]
        p += [0.0] * (4 - len(p))
        for _ in range(retries + 1):
            self.conn.mav.command_int_send(VEHICLE_SYSTEM, VEHICLE_COMPONENT, frame, command, 0,
                                           0, *p[:4], int(x), int(y), float(z))
            ack = self.recv("COMMAND_ACK", timeout, cond=lambda m: m.command == command)
            if ack is not None:
                return ack
        raise MavTimeout(f"no COMMAND_ACK for COMMAND_INT {command} after {retries + 1} tries")

    def require_accepted(self, ack, what: str) -> None:
        if ack.result != mavlink.MAV_RESULT_ACCEPTED:
            name = mavlink.enums["MAV_RESULT"].get(ack.result)
            raise MavError(f"{what} refused: {name.name if name else ack.result}; "
                           f"statustexts: {self.statustext_since(time.monotonic() - 3)}")

    def request_message(self, msg_id: int, timeout: float = 2.0):
        return self.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, [msg_id], timeout=timeout)

    def fetch_capabilities(self, timeout: float = 5.0) -> int:
        """AUTOPILOT_VERSION.capabilities (MAV_CMD_REQUEST_MESSAGE, then the older
        MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.conn.mav.command_long_send(VEHICLE_SYSTEM, VEHICLE_COMPONENT,
                                            mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                            mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                                            0, 0, 0, 0, 0, 0)
            msg = self.recv("AUTOPILOT_VERSION", 1.0)
            if msg is None:
                self.conn.mav.command_long_send(
                    VEHICLE_SYSTEM, VEHICLE_COMPONENT,
                    mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 0, 1, 0, 0, 0, 0, 0, 0)
                msg = self.recv("AUTOPILOT_VERSION", 1.0)
            if msg is not None:
                self.capabilities = msg.capabilities
                return msg.capabilities
        raise MavTimeout("no AUTOPILOT_VERSION")

    def set_mode(self, name: str, *, timeout: float = 10.0) -> None:
        """Switch to a PX4 mode by pymavlink name (MAV_CMD_DO_SET_MODE, as
        ``mavfile.set_mode_px4`` sends it), check the ACK and the heartbeat."""
        if self.conn.mode_mapping() is None or name not in self.conn.mode_mapping():
            raise MavError(f"pymavlink has no mode {name!r} for this vehicle "
                           f"(heartbeat autopilot must be MAV_AUTOPILOT_PX4)")
        base, main, sub = PX4_MODES[name]
        ack = self.command_long(mavlink.MAV_CMD_DO_SET_MODE, [base, main, sub])
        self.require_accepted(ack, f"mode {name}")
        self.wait_mode(name, timeout)

    def arm(self, *, force: bool = False, timeout: float = 30.0) -> None:
        """Arm (retrying while pre-arm checks still fail, up to ``timeout``)."""
        deadline = time.monotonic() + timeout
        while True:
            ack = self.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
                                    [1, 21196 if force else 0])
            if ack.result == mavlink.MAV_RESULT_ACCEPTED:
                self.wait_armed(True, 5.0)
                return
            if time.monotonic() > deadline:
                self.require_accepted(ack, "arming")
            self.recv(None, 1.0)

    def disarm(self, *, force: bool = False) -> None:
        ack = self.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
                                [0, 21196 if force else 0])
        self.require_accepted(ack, "disarming")
        self.wait_armed(False, 5.0)

    def wait_landed_disarmed(self, timeout: float) -> None:
        """Wait for EXTENDED_SYS_STATE ON_GROUND and disarmed (auto-disarm)."""
        self.wait_until(
            lambda: self.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND and not self.armed,
            timeout,
            f"landed and disarmed (landed_state {self.landed_state}, armed {self.armed})",
        )

    # ---------------------------------------------------------------- parameters
    def _bytewise(self) -> bool:
        caps = self.capabilities
        if caps is None:
            return True  # PX4 default
        if caps & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST:
            return False
        return True

    def decode_param(self, msg) -> ParamValue:
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
        name = name.rstrip("\x00")
        value = msg.param_value
        if msg.param_type in _INT_PARAM_TYPES:
            value = _bytewise_int_from_float(value) if self._bytewise() else int(round(value))
        return ParamValue(name, value, msg.param_type, msg.param_index, msg.param_count)

    def encode_param(self, value: float, param_type: int) -> float:
        if param_type in _INT_PARAM_TYPES:
            if isinstance(value, float) and (not math.isfinite(value) or value != int(value)):
                # Not representable as an integer: send it as a float on purpose
                # (used to prove that the vehicle refuses it).
                return value
            return _bytewise_float_from_int(int(value)) if self._bytewise() else float(value)
        return float(value)

    def param_fetch_all(self, timeout: float = 60.0, idle_retry: float = 1.0) -> FetchResult:
        """PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for any missing (as QGC
        does), until every index 0..count-1 arrived once."""
        self.conn.mav.param_request_list_send(VEHICLE_SYSTEM, VEHICLE_COMPONENT)
        res: Optional[FetchResult] = None
        deadline = time.monotonic() + timeout
        last_rx = time.monotonic()
        while True:
            if time.monotonic() > deadline:
                got = len(res.by_index) if res else 0
                raise MavTimeout(f"parameter download incomplete: {got} of "
                                 f"{res.count if res else '?'} after {timeout:.0f} s")
            msg = self.recv("PARAM_VALUE", 0.3)
            if msg is not None:
                last_rx = time.monotonic()
                p = self.decode_param(msg)
                if res is None:
                    res = FetchResult(count=p.count)
                res.counts_seen.add(p.count)
                if p.index in res.by_index:
                    res.duplicates.append(p.index)
                else:
                    res.by_index[p.index] = p
                if len(res.by_index) >= res.count:
                    return res
            elif time.monotonic() - last_rx > idle_retry:
                if res is None:
                    self.conn.mav.param_request_list_send(VEHICLE_SYSTEM, VEHICLE_COMPONENT)
                else:
                    missing = [i for i in range(res.count) if i not in res.by_index]
                    for i in missing[:10]:
                        self.conn.mav.param_request_read_send(VEHICLE_SYSTEM,
                                                              VEHICLE_COMPONENT, b"", i)
                last_rx = time.monotonic()

    def param_read(self, name: str, timeout: float = 3.0) -> ParamValue:
        """PARAM_REQUEST_READ by name (index −1)."""
        for _ in range(3):
            self.conn.mav.param_request_read_send(VEHICLE_SYSTEM, VEHICLE_COMPONENT,
                                                  name.encode(), -1)
            msg = self.recv("PARAM_VALUE", timeout / 3,
                            cond=lambda m: self.decode_param(m).name == name)
            if msg is not None:
                return self.decode_param(msg)
        raise MavTimeout(f"no PARAM_VALUE for {name}")

    def param_set(self, name: str, value: float, param_type: Optional[int] = None,
                  timeout: float = 3.0) -> ParamValue:
        """PARAM_SET and return the PARAM_VALUE echo (whatever value it carries: a refused
        set echoes the old value). ``param_type`` defaults to the parameter's own type."""
        if param_type is None:
            param_type = self.param_read(name).param_type
        wire = self.encode_param(value, param_type)
        for _ in range(3):
            self.conn.mav.param_set_send(VEHICLE_SYSTEM, VEHICLE_COMPONENT, name.encode(),
                                         wire, param_type)
            msg = self.recv("PARAM_VALUE", timeout / 3,
                            cond=lambda m: self.decode_param(m).name == name)
            if msg is not None:
                return self.decode_param(msg)
        raise MavTimeout(f"no PARAM_VALUE echo for PARAM_SET {name}")

    # ---------------------------------------------------------------- missions
    def mission_upload(self, items: list, mission_type: int = 0, timeout: float = 30.0,
                       item_timeout: float = 1.5) -> int:
        """Upload ``items`` (MissionItem) and return the MISSION_ACK type (0 = accepted)."""
        count = len(items)
        self.conn.mav.mission_count_send(VEHICLE_SYSTEM, VEHICLE_COMPONENT, count, mission_type)
        deadline = time.monotonic() + timeout
        last = time.monotonic()
        sent_last = False
        while time.monotonic() < deadline:
            msg = self.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], 0.3,
                            cond=lambda m: getattr(m, "mission_type", 0) == mission_type)
            if msg is None:
                if time.monotonic() - last > item_timeout:
                    # Our MISSION_COUNT may have been lost.
                    self.conn.mav.mission_count_send(VEHICLE_SYSTEM, VEHICLE_COMPONENT,
                                                     count, mission_type)
                    last = time.monotonic()
                continue
            last = time.monotonic()
            if msg.get_type() == "MISSION_ACK":
                if msg.type == mavlink.MAV_MISSION_ACCEPTED and count > 0 and not sent_last:
                    continue  # a repeated ACK of an earlier transfer, not ours
                return msg.type
            if not 0 <= msg.seq < count:
                raise MavError(f"vehicle requested item {msg.seq} of {count}")
            items[msg.seq].send(self.conn, msg.seq, mission_type)
            sent_last = sent_last or msg.seq == count - 1
        raise MavTimeout(f"mission upload of {count} items did not finish in {timeout:.0f} s")

    def mission_download(self, mission_type: int = 0, timeout: float = 30.0) -> list:
        """Download the stored mission: a list of MissionItem."""
        deadline = time.monotonic() + timeout
        count_msg = None
        while count_msg is None:
            if time.monotonic() > deadline:
                raise MavTimeout("no MISSION_COUNT for MISSION_REQUEST_LIST")
            self.conn.mav.mission_request_list_send(VEHICLE_SYSTEM, VEHICLE_COMPONENT,
                                                    mission_type)
            # (an ACCEPTED MISSION_ACK here is a repeat from an earlier upload: ignored)
            count_msg = self.recv(["MISSION_COUNT", "MISSION_ACK"], 1.5,
                                  cond=lambda m: m.get_type() == "MISSION_COUNT"
                                  or m.type != mavlink.MAV_MISSION_ACCEPTED)
            if count_msg is not None and count_msg.get_type() == "MISSION_ACK":
                raise MavError(f"download refused: MISSION_ACK {count_msg.type}")
        items = []
        for seq in range(count_msg.count):
            item = None
            for _ in range(5):
                if time.monotonic() > deadline:
                    raise MavTimeout(f"mission download stalled at item {seq}")
                self.conn.mav.mission_request_int_send(VEHICLE_SYSTEM, VEHICLE_COMPONENT, seq,
                                                       mission_type)
                item = self.recv(["MISSION_ITEM_INT"], 1.0, cond=lambda m: m.seq == seq)
                if item is not None:
                    break
            if item is None:
                raise MavTimeout(f"no MISSION_ITEM_INT {seq}")
            items.append(MissionItem.from_msg(item))
        self.conn.mav.mission_ack_send(VEHICLE_SYSTEM, VEHICLE_COMPONENT,
                                       mavlink.MAV_MISSION_ACCEPTED, mission_type)
        return items

    def mission_clear(self, mission_type: int = 0, timeout: float = 5.0) -> int:
        for _ in range(3):
            self.conn.mav.mission_clear_all_send(VEHICLE_SYSTEM, VEHICLE_COMPONENT, mission_type)
            ack = self.recv("MISSION_ACK", timeout / 3)
            if ack is not None:
                return ack.type
        raise MavTimeout("no MISSION_ACK for MISSION_CLEAR_ALL")


# -------------------------------------------------------------------- mission items
@dataclass
class MissionItem:
    """One MISSION_ITEM_INT (x, y in degE7 for global frames)."""

    command: int
    frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    current: int = 0
    autocontinue: int = 1

    def send(self, conn, seq: int, mission_type: int = 0) -> None:
        conn.mav.mission_item_int_send(
            VEHICLE_SYSTEM, VEHICLE_COMPONENT, seq, self.frame, self.command, self.current,
            self.autocontinue, self.param1, self.param2, self.param3, self.param4,
            int(self.x), int(self.y), float(self.z), mission_type)

    @classmethod
    def from_msg(cls, m) -> "MissionItem":
        return cls(command=m.command, frame=m.frame, param1=m.param1, param2=m.param2,
                   param3=m.param3, param4=m.param4, x=m.x, y=m.y, z=m.z, current=m.current,
                   autocontinue=m.autocontinue)

    def same_as(self, other: "MissionItem", tol: float = 1e-4) -> bool:
        """Equal on the wire (NaN equals NaN; `current` is the vehicle's business)."""
        def feq(a, b):
            return (math.isnan(a) and math.isnan(b)) or abs(a - b) <= tol * max(1.0, abs(a))
        return (self.command == other.command and self.frame == other.frame
                and self.x == other.x and self.y == other.y
                and self.autocontinue == other.autocontinue
                and all(feq(getattr(self, f), getattr(other, f))
                        for f in ("param1", "param2", "param3", "param4", "z")))


# Metres per degree on a sphere of radius 6371 km (flat earth about a point, for offsets
# of a few hundred metres).
_M_PER_DEG = 6371000.0 * math.pi / 180.0


def offset_degE7(lat_e7: int, lon_e7: int, north_m: float, east_m: float) -> tuple[int, int]:
    lat = lat_e7 * 1e-7
    dlat = north_m / _M_PER_DEG
    dlon = east_m / (_M_PER_DEG * math.cos(math.radians(lat)))
    return int(round(lat_e7 + dlat * 1e7)), int(round(lon_e7 + dlon * 1e7))


def square_mission(home_lat_e7: int, home_lon_e7: int, side_m: float = 4.0,
                   alt_m: float = 2.5) -> list:
    """Take off, fly a square of ``side_m`` (N, NE, E corners), return over home, land."""
    items = [MissionItem(mavlink.MAV_CMD_NAV_TAKEOFF, x=home_lat_e7, y=home_lon_e7, z=alt_m)]
    for n, e in ((side_m, 0.0), (side_m, side_m), (0.0, side_m), (0.0, 0.0)):
        lat, lon = offset_degE7(home_lat_e7, home_lon_e7, n, e)
        items.append(MissionItem(mavlink.MAV_CMD_NAV_WAYPOINT, x=lat, y=lon, z=alt_m))
    items.append(MissionItem(mavlink.MAV_CMD_NAV_LAND, x=home_lat_e7, y=home_lon_e7, z=0.0))
    items[0].current = 1
    return items


class PlanError(ValueError):
    """A mission file could not be read."""


def load_plan(path: str) -> list:
    """Read a QGroundControl ``.plan`` (JSON) or a ``QGC WPL 110`` waypoint file."""
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise PlanError(f"{path}: {e}") from e
    if text.lstrip().startswith("QGC WPL"):
        return _load_wpl(path, text)
    try:
        plan = json.loads(text)
    except json.JSONDecodeError as e:
        raise PlanError(f"{path}: neither 'QGC WPL 110' nor JSON: {e}") from e
    return _load_qgc_plan(path, plan)


def _load_wpl(path: str, text: str) -> list:
    """``QGC WPL 110``, read as pymavlink's ``mavwp`` and the ``mission`` crate read it:
    any whitespace separates the 12 fields, blank and ``#`` lines are skipped, the first
    data row is the home position (not a mission item: item 0 is the row after it), and a
    DO_JUMP's param1 counts rows with home as row 0 (so it is one more than the item index).
    """
    lines = [(n, ln.strip()) for n, ln in enumerate(text.lstrip("\ufeff").splitlines(), 1)]
    if not lines or lines[0][1] != "QGC WPL 110":
        raise PlanError(f"{path}: unsupported header {lines[0][1] if lines else ''!r} "
                        "(want 'QGC WPL 110')")
    rows = [(n, ln) for n, ln in lines[1:] if ln and not ln.startswith("#")]
    if len(rows) < 2:
        raise PlanError(f"{path}: no mission items (the first row is the home position)")
    items = []
    for n, ln in rows[1:]:
        f = ln.split()
        if len(f) != 12:
            raise PlanError(f"{path}:{n}: expected 12 fields, got {len(f)}")
        try:
            int(f[0])  # the index column must be an integer; its value is not used
            cur, frame, cmd = int(f[1]), int(f[2]), int(f[3])
            p = [float(v) for v in f[4:11]]
            auto = int(f[11])
        except ValueError as e:
            raise PlanError(f"{path}:{n}: {e}") from e
        global_frame = frame in (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                 mavlink.MAV_FRAME_GLOBAL_INT,
                                 mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
        if global_frame and not all(math.isfinite(v) for v in p[4:7]):
            raise PlanError(f"{path}:{n}: non-finite position")
        frame = _INT_FRAME.get(frame, frame)
        x = int(round(p[4] * 1e7)) if global_frame else int(p[4])
        y = int(round(p[5] * 1e7)) if global_frame else int(p[5])
        if cmd == mavlink.MAV_CMD_DO_JUMP:
            p[0] -= 1  # row number (home = row 0) -> item index
        items.append(MissionItem(cmd, frame, p[0], p[1], p[2], p[3], x, y, p[6], cur, auto))
    return items


# MISSION_ITEM float frames -> their MISSION_ITEM_INT equivalents.
_INT_FRAME = {
    mavlink.MAV_FRAME_GLOBAL: mavlink.MAV_FRAME_GLOBAL_INT,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT: mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT: mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
}


def _load_qgc_plan(path: str, plan: dict) -> list:
    try:
        if plan.get("fileType") != "Plan":
            raise PlanError(f"{path}: fileType is {plan.get('fileType')!r}, not 'Plan'")
        raw = plan["mission"]["items"]
    except (KeyError, TypeError, AttributeError) as e:
        raise PlanError(f"{path}: not a QGroundControl plan: missing {e}") from e
    items = []
    jump_ids = {}  # QGC doJumpId -> item index

    def add_simple(it, where):
        try:
            cmd = int(it["command"])
            frame = int(it.get("frame", mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT))
            params = [float("nan") if v is None else float(v) for v in it["params"]]
        except (KeyError, TypeError, ValueError) as e:
            raise PlanError(f"{path}: {where}: bad SimpleItem: {e}") from e
        if len(params) != 7:
            raise PlanError(f"{path}: {where}: params must have 7 values")
        frame = _INT_FRAME.get(frame, frame)
        if "doJumpId" in it:
            jump_ids[it["doJumpId"]] = len(items)
        lat, lon = params[4], params[5]
        x = 0 if math.isnan(lat) else int(round(lat * 1e7))
        y = 0 if math.isnan(lon) else int(round(lon * 1e7))
        items.append(MissionItem(cmd, frame, params[0], params[1], params[2], params[3], x, y,
                                 params[6], 0, 1 if it.get("autoContinue", True) else 0))

    for n, it in enumerate(raw):
        kind = it.get("type") if isinstance(it, dict) else None
        if kind == "SimpleItem":
            add_simple(it, f"item {n}")
        elif kind == "ComplexItem":
            # Survey/corridor items carry their generated simple items.
            sub = it.get("TransectStyleComplexItem", {}).get("Items", [])
            if not sub:
                raise PlanError(f"{path}: item {n}: complex item without generated items")
            for k, s in enumerate(sub):
                add_simple(s, f"item {n}.{k}")
        else:
            raise PlanError(f"{path}: item {n}: unknown type {kind!r}")
    if not items:
        raise PlanError(f"{path}: the plan has no mission items")
    for n, item in enumerate(items):
        if item.command == mavlink.MAV_CMD_DO_JUMP:
            target = jump_ids.get(int(item.param1))
            if target is None:
                raise PlanError(f"{path}: item {n}: DO_JUMP to unknown doJumpId {item.param1}")
            item.param1 = float(target)  # QGC's doJumpId -> our item index
    items[0].current = 1
    return items


def run_tool(name: str, body: Callable[[object], int], args) -> int:
    """Runs a tool's body with the tools' common exit codes: 0 (or the body's own code),
    1 for a MAVLink/plan/OS error (printed as `name: error: ...`), 130 on Ctrl-C."""
    import sys
    try:
        return body(args)
    except (MavError, PlanError, OSError) as e:
        print(f"{name}: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
