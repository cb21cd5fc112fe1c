#!/usr/bin/env python3
"""Fly a mission: upload it, arm, start it, wait until it has landed and disarmed.

The mission comes from a QGroundControl ``.plan`` file, a ``QGC WPL 110`` file, or the
built-in square (take off, four corners of a square, land at home). The mission is started
with MAV_CMD_MISSION_START (0, 0) = the whole mission, or by switching to PX4's
AUTO.MISSION mode (``--start mode``, what MAVSDK and QGroundControl do). Every
MISSION_ITEM_REACHED is printed; the last line is a JSON summary.

Exit status: 0 = every NAV_WAYPOINT item reached, landed and disarmed; 1 = an error
(refusal, timeout); 2 = landed but some waypoint was never reported reached.

Examples::

    python tools/fly_mission.py                          # built-in 4 m square at 2.5 m
    python tools/fly_mission.py --plan my.plan --start mode
    python tools/fly_mission.py --connect tcp:127.0.0.1:5760 --square 6 --alt 3
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import slung_mav as sm
from slung_mav import mavlink


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n", 1)[1])
    ap.add_argument("--connect", default=sm.DEFAULT_CONNECT,
                    help="pymavlink connection string (default %(default)s)")
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--plan", metavar="FILE", help="QGC .plan (JSON) or 'QGC WPL 110' file")
    src.add_argument("--square", type=float, default=4.0, metavar="M",
                     help="side of the built-in square mission, m (default %(default)s)")
    ap.add_argument("--alt", type=float, default=2.5, metavar="M",
                    help="altitude of the built-in square above home, m (default %(default)s)")
    ap.add_argument("--start", choices=("mission_start", "mode"), default="mission_start",
                    help="MAV_CMD_MISSION_START (default) or DO_SET_MODE AUTO.MISSION")
    ap.add_argument("--timeout", type=float, default=300.0, metavar="S",
                    help="give up after this many seconds of flight (default %(default)s)")
    ap.add_argument("--connect-timeout", type=float, default=20.0, metavar="S",
                    help="wait this long for the vehicle's heartbeat (default %(default)s)")
    ap.add_argument("-v", "--verbose", action="store_true", help="print STATUSTEXT messages")
    return ap.parse_args(argv)


def home_of(v: sm.Vehicle, timeout: float = 10.0) -> tuple[int, int]:
    """Home latitude/longitude (degE7): HOME_POSITION, else the current position."""
    v.request_message(mavlink.MAVLINK_MSG_ID_HOME_POSITION)
    home = v.recv("HOME_POSITION", timeout)
    if home is not None:
        return home.latitude, home.longitude
    pos = v.wait("GLOBAL_POSITION_INT", timeout, what="GLOBAL_POSITION_INT (no HOME_POSITION)")
    return pos.lat, pos.lon


def fly(args) -> int:
    v = sm.Vehicle.connect(args.connect, timeout=args.connect_timeout, verbose=args.verbose)
    print(f"connected: mode {v.mode}, armed {v.armed}", flush=True)
    if args.plan:
        items = sm.load_plan(args.plan)
        print(f"loaded {len(items)} items from {args.plan}", flush=True)
    else:
        lat, lon = home_of(v)
        items = sm.square_mission(lat, lon, args.square, args.alt)
        print(f"built-in square: {args.square} m at {args.alt} m, {len(items)} items",
              flush=True)

    result = v.mission_upload(items)
    if result != mavlink.MAV_MISSION_ACCEPTED:
        name = mavlink.enums["MAV_MISSION_RESULT"].get(result)
        raise sm.MavError(f"mission upload refused: {name.name if name else result}")
    print("mission uploaded", flush=True)

    v.arm()
    print("armed", flush=True)
    if args.start == "mode":
        v.set_mode("MISSION")
    else:
        ack = v.command_long(mavlink.MAV_CMD_MISSION_START, [0, 0])
        v.require_accepted(ack, "MISSION_START")
    print("mission started", flush=True)

    reached: list[int] = []
    t0 = time.monotonic()
    was_airborne = False
    while True:
        if time.monotonic() - t0 > args.timeout:
            raise sm.MavTimeout(f"mission not finished after {args.timeout:.0f} s "
                                f"(reached {reached}, mode {v.mode}, armed {v.armed})")
        msg = v.recv(["MISSION_ITEM_REACHED", "EXTENDED_SYS_STATE", "HEARTBEAT"], 0.5)
        if msg is not None and msg.get_type() == "MISSION_ITEM_REACHED":
            if msg.seq not in reached:
                reached.append(msg.seq)
            print(f"MISSION_ITEM_REACHED {msg.seq} at t+{time.monotonic() - t0:.1f} s "
                  f"(height {v.height():.2f} m)", flush=True)
        if v.landed_state == mavlink.MAV_LANDED_STATE_IN_AIR:
            was_airborne = True
        if was_airborne and not v.armed and v.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND:
            break

    waypoints = [i for i, it in enumerate(items) if it.command == mavlink.MAV_CMD_NAV_WAYPOINT]
    missed = [i for i in waypoints if i not in reached]
    summary = {"items": len(items), "reached": reached, "missed_waypoints": missed,
               "flight_s": round(time.monotonic() - t0, 1), "landed": True, "disarmed": True}
    print(json.dumps(summary), flush=True)
    v.close()
    return 2 if missed else 0


def main(argv=None) -> int:
    return sm.run_tool("fly_mission", fly, parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
