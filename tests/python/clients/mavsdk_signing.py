#!/usr/bin/env python3
"""MAVSDK against a vehicle that signs (issue 12): what the pinned `mavsdk` 4.1.0 can do.

The wheel (MAVSDK's C++ core as libcmavsdk.so through ctypes) exposes no signing API (no
setup_signing / key in its Python classes or the library's exported symbols), so MAVSDK
cannot sign. What it can do, and what this proves: it connects and discovers the vehicle
(the MAVLink C parser accepts signed frames when it has no key), and its commands are
refused (unsigned): arming fails and the vehicle stays disarmed.

Prints `STEP <name> ok` lines and `PASS`, or `FAIL <reason>`; exit 0 / 1.
"""

from __future__ import annotations

import argparse
import sys
import time

from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.telemetry import Telemetry


class Fail(Exception):
    pass


def step(name: str, note: str = "") -> None:
    print(f"STEP {name} ok{(' ' + note) if note else ''}", flush=True)


def run(url: str) -> None:
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    sdk = Mavsdk(cfg)
    res = sdk.add_any_connection(url)
    if int(res) != 0:
        raise Fail(f"add_any_connection({url}): {res!r}")
    system = sdk.first_autopilot(20.0)
    if system is None:
        raise Fail("no autopilot discovered within 20 s (signed frames not accepted?)")
    step("connect")
    tel, act = Telemetry(system), Action(system)
    try:
        act.arm()
        refused = None
    except Exception as e:  # noqa: BLE001 - MAVSDK raises its ActionError here
        refused = f"{type(e).__name__}: {e}"
    if refused is None:
        raise Fail("MAVSDK's unsigned arm was accepted")
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline:
        if tel.armed():
            raise Fail("the vehicle armed")
        time.sleep(0.2)
    step("arm_refused", refused)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--connect", default="udpin://127.0.0.1:14540")
    args = ap.parse_args()
    try:
        run(args.connect)
    except Exception as e:  # noqa: BLE001
        print(f"FAIL {type(e).__name__}: {e}", flush=True)
        return 1
    print("PASS", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
