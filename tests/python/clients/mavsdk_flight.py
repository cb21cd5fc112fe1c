#!/usr/bin/env python3
"""The pymavlink flight, through MAVSDK (the `mavsdk` 4.x wheel: the MAVSDK C++ library
bundled as libcmavsdk.so, called through ctypes; no mavsdk_server, no network access).

Run by tests/python/test_flight_mavsdk.py in its own process (so a hang in the C library
is bounded by the test's subprocess timeout). Prints one `STEP <name> ok` line per step and
exits 0 when the whole flight passed; any failure prints `FAIL <reason>` and exits 1.

Steps: connect on UDP 14540 (as MAVSDK does against PX4 SITL), health (local/global/home
position ok, armable), parameters (a float gain and the int controller choice),
mission_raw upload/download round trip and clear, arm, takeoff (NAV_TAKEOFF), go to a
point 5 m north (DO_REPOSITION), land (NAV_LAND), auto-disarm.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.mission_raw import MissionItem, MissionRaw
from mavsdk.plugins.param import Param
from mavsdk.plugins.telemetry import FlightMode, LandedState, Telemetry

M_PER_DEG = 6371000.0 * math.pi / 180.0


class Fail(Exception):
    pass


def wait_for(pred, timeout: float, what: str, period: float = 0.2):
    deadline = time.monotonic() + timeout
    while True:
        value = pred()
        if value:
            return value
        if time.monotonic() > deadline:
            raise Fail(f"{what} not reached within {timeout:.0f} s")
        time.sleep(period)


def step(name: str) -> None:
    print(f"STEP {name} ok", flush=True)


def fly(url: str, north_m: float, alt_m: float) -> None:
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    sdk = Mavsdk(cfg)
    res = sdk.add_any_connection(url)
    if int(res) != 0:  # ConnectionResult.SUCCESS
        raise Fail(f"add_any_connection({url}): {res!r}")
    system = sdk.first_autopilot(20.0)
    if system is None:
        raise Fail("no autopilot discovered within 20 s")
    step("connect")
    tel, act, par, mis = Telemetry(system), Action(system), Param(system), MissionRaw(system)

    def health_ok():
        h = tel.health()
        return (h.is_local_position_ok and h.is_global_position_ok and h.is_home_position_ok
                and h.is_armable)
    try:
        wait_for(health_ok, 30.0, "health ok (local/global/home position, armable)")
    except Fail as e:
        raise Fail(f"{e}: {vars(tel.health())}") from None
    step("health")

    kp = par.get_param_float("ADRC_KP_X")
    if not math.isclose(kp, 2.0, rel_tol=1e-6):
        raise Fail(f"ADRC_KP_X = {kp}, expected 2.0")
    if par.get_param_int("CTRL_OUTER") != 0:
        raise Fail("CTRL_OUTER is not 0 (ADRC)")
    par.set_param_float("ADRC_KP_X", 2.5)
    if not math.isclose(par.get_param_float("ADRC_KP_X"), 2.5, rel_tol=1e-6):
        raise Fail("ADRC_KP_X did not take 2.5")
    par.set_param_float("ADRC_KP_X", 2.0)
    step("params")

    home = tel.home()
    lat0, lon0 = home.latitude_deg, home.longitude_deg
    items = []
    for seq, (cmd, n, z) in enumerate(((22, 0.0, alt_m), (16, north_m, alt_m), (21, north_m, 0))):
        items.append(MissionItem(seq=seq, frame=6, command=cmd, current=1 if seq == 0 else 0,
                                 autocontinue=1, param1=0.0, param2=0.0, param3=0.0,
                                 param4=float("nan"), x=int(round((lat0 + n / M_PER_DEG) * 1e7)),
                                 y=int(round(lon0 * 1e7)), z=z, mission_type=0))
    mis.upload_mission(items)
    got = mis.download_mission()
    if [(i.command, i.x, i.y) for i in got] != [(i.command, i.x, i.y) for i in items]:
        raise Fail(f"downloaded mission differs: {[(i.seq, i.command, i.x) for i in got]}")
    mis.clear_mission()
    step("mission_raw")

    act.set_takeoff_altitude(alt_m)
    act.arm()
    wait_for(tel.armed, 10.0, "armed")
    step("arm")
    act.takeoff()
    wait_for(lambda: tel.in_air() and tel.position().relative_altitude_m > 0.85 * alt_m, 60.0,
             f"in the air above {0.85 * alt_m:.2f} m")
    step("takeoff")

    target_lat = lat0 + north_m / M_PER_DEG
    abs_alt = home.absolute_altitude_m + alt_m
    act.goto_location(target_lat, lon0, abs_alt, float("nan"))

    def at_target():
        p = tel.position()
        dn = (p.latitude_deg - target_lat) * M_PER_DEG
        de = (p.longitude_deg - lon0) * M_PER_DEG * math.cos(math.radians(lat0))
        return math.hypot(dn, de) < 0.6 and abs(p.relative_altitude_m - alt_m) < 0.5
    wait_for(at_target, 60.0, f"{north_m} m north")
    step("goto")

    act.land()
    wait_for(lambda: tel.flight_mode() == FlightMode.LAND, 10.0, "flight mode LAND")
    wait_for(lambda: tel.landed_state() == LandedState.ON_GROUND and not tel.armed(), 90.0,
             "landed and disarmed")
    step("land_disarm")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--connect", default="udpin://127.0.0.1:14540",
                    help="MAVSDK connection URL (default %(default)s)")
    ap.add_argument("--north", type=float, default=5.0, help="go-to distance north, m")
    ap.add_argument("--alt", type=float, default=2.5, help="takeoff altitude, m")
    args = ap.parse_args()
    try:
        fly(args.connect, args.north, args.alt)
    except Exception as e:  # noqa: BLE001 - report every MAVSDK error the same way
        print(f"FAIL {type(e).__name__}: {e}", flush=True)
        return 1
    print("PASS", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
