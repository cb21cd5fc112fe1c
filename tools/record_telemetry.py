#!/usr/bin/env python3
"""Record chosen telemetry to CSV for N seconds.

Default messages: ATTITUDE, LOCAL_POSITION_NED and the slung-load channel
(NAMED_VALUE_FLOAT: SW_TH, SW_PH, SW_TH_E, SW_PH_E, SW_THD_E, SW_PHD_E, TD_N, TD_E, TD_D;
DEBUG_VECT: SWING_E, TD_NED). The CSV is "long" (one row per value), easy to filter and
plot::

    t_wall_s,time_boot_ms,msg,name,value
    0.012,15320,ATTITUDE,roll,0.0012
    0.020,15320,NAMED_VALUE_FLOAT,SW_TH,-0.031
    0.020,15320,DEBUG_VECT,SWING_E.x,-0.029

`t_wall_s` is the wall time since the recording started; `time_boot_ms` the vehicle's
(simulation) clock from the message itself (empty when the message has none).
`--rate MSG=HZ` asks the vehicle for a stream rate first (MAV_CMD_SET_MESSAGE_INTERVAL).

Examples::

    python tools/record_telemetry.py --duration 30 --out flight.csv
    python tools/record_telemetry.py --messages NAMED_VALUE_FLOAT --rate NAMED_VALUE_FLOAT=50
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time

import slung_mav as sm
from slung_mav import mavlink

DEFAULT_MESSAGES = ["ATTITUDE", "LOCAL_POSITION_NED", "NAMED_VALUE_FLOAT", "DEBUG_VECT"]


def rate_arg(text: str) -> tuple[str, float]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"{text!r}: expected MSG=HZ")
    name, hz = text.split("=", 1)
    name = name.strip().upper()
    if f"MAVLINK_MSG_ID_{name}" not in dir(mavlink):
        raise argparse.ArgumentTypeError(f"unknown message {name!r}")
    try:
        hz = float(hz)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{hz!r} is not a rate in Hz") from None
    if not hz > 0 or not math.isfinite(hz):
        raise argparse.ArgumentTypeError("the rate must be > 0 Hz")
    return name, hz


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n", 1)[1])
    ap.add_argument("--connect", default=sm.DEFAULT_CONNECT,
                    help="pymavlink connection string (default %(default)s)")
    ap.add_argument("--duration", type=float, default=10.0, metavar="S",
                    help="record this long, wall-clock seconds (default %(default)s)")
    ap.add_argument("--out", default="telemetry.csv", metavar="FILE",
                    help="CSV file to write (default %(default)s; '-' = stdout)")
    ap.add_argument("--messages", default=",".join(DEFAULT_MESSAGES), metavar="LIST",
                    help="comma-separated message names (default %(default)s)")
    ap.add_argument("--rate", action="append", type=rate_arg, default=[], metavar="MSG=HZ",
                    help="request this stream rate first (repeatable)")
    ap.add_argument("--connect-timeout", type=float, default=20.0, metavar="S",
                    help="wait this long for the vehicle's heartbeat (default %(default)s)")
    args = ap.parse_args(argv)
    args.messages = [m.strip().upper() for m in args.messages.split(",") if m.strip()]
    for m in args.messages:
        if f"MAVLINK_MSG_ID_{m}" not in dir(mavlink):
            ap.error(f"unknown message {m!r}")
    if not args.duration > 0:
        ap.error("--duration must be > 0")
    return args


def rows_of(msg):
    """(name, value) pairs of a message's numeric fields."""
    mtype = msg.get_type()
    if mtype == "NAMED_VALUE_FLOAT" or mtype == "NAMED_VALUE_INT":
        name = msg.name if isinstance(msg.name, str) else msg.name.decode(errors="replace")
        yield name.rstrip("\x00"), msg.value
        return
    if mtype == "DEBUG_VECT":
        name = msg.name if isinstance(msg.name, str) else msg.name.decode(errors="replace")
        name = name.rstrip("\x00")
        for axis in ("x", "y", "z"):
            yield f"{name}.{axis}", getattr(msg, axis)
        return
    for fname in msg.get_fieldnames():
        if fname in ("time_boot_ms", "time_usec", "target_system", "target_component"):
            continue
        value = getattr(msg, fname)
        if isinstance(value, (list, tuple)):
            for i, x in enumerate(value):
                if isinstance(x, (int, float)):
                    yield f"{fname}[{i}]", x
        elif isinstance(value, (int, float)):
            yield fname, value


def record(args) -> int:
    v = sm.Vehicle.connect(args.connect, timeout=args.connect_timeout)
    for name, hz in args.rate:
        msg_id = getattr(mavlink, f"MAVLINK_MSG_ID_{name}")
        ack = v.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, [msg_id, 1e6 / hz])
        v.require_accepted(ack, f"SET_MESSAGE_INTERVAL {name} {hz} Hz")
    out = sys.stdout if args.out == "-" else open(args.out, "w", newline="", encoding="utf-8")
    counts = {m: 0 for m in args.messages}
    try:
        w = csv.writer(out)
        w.writerow(["t_wall_s", "time_boot_ms", "msg", "name", "value"])
        t0 = time.monotonic()
        while (now := time.monotonic()) - t0 < args.duration:
            msg = v.recv(args.messages, timeout=min(0.5, args.duration - (now - t0)))
            if msg is None:
                continue
            counts[msg.get_type()] += 1
            t_wall = f"{time.monotonic() - t0:.3f}"
            boot = getattr(msg, "time_boot_ms", None)
            if boot is None and hasattr(msg, "time_usec"):
                boot = msg.time_usec // 1000
            for name, value in rows_of(msg):
                w.writerow([t_wall, "" if boot is None else boot, msg.get_type(), name, value])
    finally:
        if out is not sys.stdout:
            out.close()
    v.close()
    print("recorded: " + ", ".join(f"{m} {n}" for m, n in counts.items()), file=sys.stderr)
    missing = [m for m, n in counts.items() if n == 0]
    if missing:
        print(f"record_telemetry: warning: nothing received for {', '.join(missing)}",
              file=sys.stderr)
        return 2
    return 0


def main(argv=None) -> int:
    return sm.run_tool("record_telemetry", record, parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
