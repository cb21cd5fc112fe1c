#!/usr/bin/env python3
"""Switch the outer-loop controller and tune gains live, with PARAM_SET.

`CTRL_OUTER` selects the outer loop: 0 = ADRC (ESO per axis), 1 = PBC (with the CDKF).
Every PARAM_SET is checked against the vehicle's PARAM_VALUE echo: a refused value (out of
range, NaN, wrong type, or a switch the vehicle does not allow in flight) is echoed with the
old value and explained by a STATUSTEXT, which this script prints before exiting with 1.

Examples::

    python tools/tune_live.py --controller pbc
    python tools/tune_live.py --set ADRC_KP_X=2.5 --set ADRC_KD_X=1.2
    python tools/tune_live.py --get CTRL_OUTER --list PBC_
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import slung_mav as sm

CONTROLLERS = {"adrc": 0, "pbc": 1}
CTRL_PARAM = "CTRL_OUTER"


def name_value(text: str) -> tuple[str, float]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"{text!r}: expected NAME=VALUE")
    name, value = text.split("=", 1)
    name = name.strip().upper()
    if not name or len(name) > 16:
        raise argparse.ArgumentTypeError(f"{name!r}: parameter names have 1..16 characters")
    try:
        return name, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{value!r} is not a number") from None


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n", 1)[1])
    ap.add_argument("--connect", default=sm.DEFAULT_CONNECT,
                    help="pymavlink connection string (default %(default)s)")
    ap.add_argument("--controller", choices=sorted(CONTROLLERS),
                    help=f"set {CTRL_PARAM}: adrc = 0, pbc = 1")
    ap.add_argument("--set", dest="sets", action="append", type=name_value, default=[],
                    metavar="NAME=VALUE", help="set a parameter (repeatable)")
    ap.add_argument("--get", dest="gets", action="append", default=[], metavar="NAME",
                    help="read a parameter (repeatable)")
    ap.add_argument("--list", dest="prefix", metavar="PREFIX",
                    help="download all parameters and print those starting with PREFIX")
    ap.add_argument("--connect-timeout", type=float, default=20.0, metavar="S",
                    help="wait this long for the vehicle's heartbeat (default %(default)s)")
    args = ap.parse_args(argv)
    if not (args.controller or args.sets or args.gets or args.prefix is not None):
        ap.error("nothing to do: give --controller, --set, --get or --list")
    return args


def same(a: float, b: float) -> bool:
    """Equal as MAVLink carries them (float32)."""
    if isinstance(a, int) and isinstance(b, int):
        return a == b
    return math.isclose(float(a), float(b), rel_tol=1e-6, abs_tol=1e-7)


def set_checked(v: sm.Vehicle, name: str, value: float) -> None:
    old = v.param_read(name)
    if old.param_type in sm._INT_PARAM_TYPES:
        if value != int(value):
            raise sm.MavError(f"{name} is an integer parameter; {value} is not an integer")
        value = int(value)
    t0 = time.monotonic()
    echo = v.param_set(name, value, old.param_type)
    if not same(echo.value, value):
        v.recv(None, 0.5)  # the STATUSTEXT may trail the echo
        why = "; ".join(v.statustext_since(t0)) or "no STATUSTEXT"
        raise sm.MavError(f"{name} := {value} refused: echo {echo.value} "
                          f"(was {old.value}): {why}")
    print(f"{name}: {old.value} -> {echo.value}", flush=True)


def run(args) -> int:
    v = sm.Vehicle.connect(args.connect, timeout=args.connect_timeout)
    try:
        v.fetch_capabilities()
    except sm.MavTimeout:
        print("warning: no AUTOPILOT_VERSION; assuming bytewise integer parameters",
              file=sys.stderr)
    if args.controller:
        set_checked(v, CTRL_PARAM, CONTROLLERS[args.controller])
    for name, value in args.sets:
        set_checked(v, name, value)
    for name in args.gets:
        p = v.param_read(name.upper())
        print(f"{p.name} = {p.value}  (index {p.index} of {p.count}, type {p.param_type})")
    if args.prefix is not None:
        res = v.param_fetch_all()
        for p in sorted(res.by_index.values(), key=lambda p: p.index):
            if p.name.startswith(args.prefix.upper()):
                print(f"{p.index:4d} {p.name:16s} {p.value}")
    v.close()
    return 0


def main(argv=None) -> int:
    return sm.run_tool("tune_live", run, parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
