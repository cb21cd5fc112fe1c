#!/usr/bin/env python3
"""Real-time bench: how many replies to the simulator are late while ground stations load
the autopilot (issue 12: "a burst of PARAM_SETs or a GCS flood makes 11-38 % of the replies
to the simulator late").

Each phase is one fresh flight of the real binaries at ``--speed 1`` (real time), Case 1
(``mission/scenarios/case1.toml``: the autopilot flies the scenario's profile itself), with
a parameter file in a scratch directory (so PARAM_SETs are saved to disk):

- ``baseline``: no ground-station traffic besides the telemetry the vehicle sends;
- ``flood``: one ground station sends ``--flood-rate`` valid datagrams per second to the
  autopilot's UDP port (a third each HEARTBEAT, PARAM_REQUEST_READ and COMMAND_LONG
  REQUEST_MESSAGE(ATTITUDE), so most of them are answered);
- ``burst``: every ``--burst-period`` s, ``--burst`` PARAM_SETs of ADRC_KP_X (alternating
  2.0 / 2.05: every one is accepted, applied live and saved).

A reply is *late* when the simulator had to send the next frame without it (sim_bridge's
``missed`` counter: in real time without lockstep (``--no-lockstep``, real-time HIL; the
default paced lockstep would wait instead) frame k+1 is due 4 ms after frame k whatever the
autopilot does). The figure is ``missed / frames_sent`` from the simulator's exit line,
with ``late_applied`` (late replies still applied) and the autopilot's frame-interval
percentiles beside it. Both binaries and the load generator share this machine's CPUs:
``uptime`` is printed before and after.

Usage: tools/bench_gcs_load.py [--bin-dir DIR] [--duration S] [--phases baseline,flood,burst]
                               [--flood-rate N] [--burst N] [--burst-period S] [--json FILE]
(DIR default $SLUNG_BIN_DIR, else target/release.) Exit 1 if a run fails.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools"))

from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402


class _Buf:
    def __init__(self):
        self.data = b""

    def write(self, b):
        self.data += b


def _encoder():
    mav = mavlink2.MAVLink(_Buf(), srcSystem=255, srcComponent=190)
    mav.robust_parsing = True
    return mav


def flood_frames() -> list[bytes]:
    mav = _encoder()
    out = []
    for seq in range(256):
        mav.seq = seq
        k = seq % 3
        if k == 0:
            m = mav.heartbeat_encode(6, 8, 0, 0, 4)
        elif k == 1:
            m = mav.param_request_read_encode(1, 1, b"ADRC_KP_X", -1)
        else:
            m = mav.command_long_encode(1, 1, 512, 0, 30, 0, 0, 0, 0, 0, 0)
        out.append(m.pack(mav))
    return out


def param_set_frames() -> list[bytes]:
    mav = _encoder()
    out = []
    for seq in range(256):
        mav.seq = seq
        value = 2.0 if seq % 2 else 2.05
        out.append(mavlink2.MAVLink_param_set_message(1, 1, b"ADRC_KP_X", value, 9).pack(mav))
    return out


def free_port(kind=socket.SOCK_DGRAM) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def counters(text: str) -> dict:
    lines = [l for l in text.splitlines() if "counters:" in l]
    if not lines:
        return {}
    return {k: float(v) for k, v in re.findall(r"(\w+)=([0-9.]+)", lines[-1])}


def run_phase(bin_dir: Path, phase: str, args) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix=f"bench_gcs_{phase}_"))
    sim_port, gcs_port, sink_port = free_port(), free_port(), free_port()
    scenario = REPO / "mission" / "scenarios" / "case1.toml"
    sim_log = open(tmp / "sim.log", "w+")
    ap_log = open(tmp / "ap.log", "w+")
    sim = subprocess.Popen(
        [str(bin_dir / "sim_bridge"), "--scenario", str(scenario), "--duration",
         str(args.duration), "--speed", "1", "--no-lockstep", "--bind", f"127.0.0.1:{sim_port}"],
        stdout=sim_log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    time.sleep(0.2)
    ap = subprocess.Popen(
        [str(bin_dir / "autopilot"), "--sim", f"127.0.0.1:{sim_port}", "--scenario",
         str(scenario), "--params-file", str(tmp / "ap.params"), "--gcs-udp",
         f"127.0.0.1:{sink_port}", "--gcs-bind", f"127.0.0.1:{gcs_port}", "--no-tcp"],
        stdout=ap_log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
        env=dict(os.environ, RUST_LOG="info"))
    stop = threading.Event()
    sent = [0]

    def load():
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.setblocking(False)
        target = ("127.0.0.1", gcs_port)
        time.sleep(1.0)  # let the flight start
        if phase == "flood":
            frames = flood_frames()
            batch = max(1, args.flood_rate // 200)
            t_next = time.monotonic()
            i = 0
            while not stop.is_set():
                for _ in range(batch):
                    try:
                        s.sendto(frames[i % len(frames)], target)
                        sent[0] += 1
                    except (BlockingIOError, OSError):
                        pass
                    i += 1
                t_next += batch / args.flood_rate
                d = t_next - time.monotonic()
                if d > 0:
                    time.sleep(d)
        elif phase == "burst":
            frames = param_set_frames()
            i = 0
            while not stop.is_set():
                for _ in range(args.burst):
                    try:
                        s.sendto(frames[i % len(frames)], target)
                        sent[0] += 1
                    except (BlockingIOError, OSError):
                        pass
                    i += 1
                stop.wait(args.burst_period)
        # Drain nothing: replies go to our socket and are dropped with it.
        s.close()

    t = threading.Thread(target=load, daemon=True)
    t.start()
    try:
        sim.wait(timeout=args.duration * 3 + 60)
    except subprocess.TimeoutExpired:
        sim.kill()
    stop.set()
    t.join(timeout=5)
    ap.send_signal(2)
    try:
        ap.wait(timeout=20)
    except subprocess.TimeoutExpired:
        ap.kill()
    sim_log.seek(0)
    ap_log.seek(0)
    sim_text, ap_text = sim_log.read(), ap_log.read()
    if sim.returncode != 0:
        print(f"sim_bridge failed ({sim.returncode}); logs in {tmp}", file=sys.stderr)
        return {}
    c = counters(sim_text)
    m = re.search(r"p50_us=(\d+) p99_us=(\d+) max_us=(\d+)", ap_text)
    frames = c.get("frames_sent", 0.0)
    res = {
        "phase": phase,
        "frames_sent": int(frames),
        "missed": int(c.get("missed", 0)),
        "late_applied": int(c.get("late_applied", 0)),
        "late_pct": 100.0 * c.get("missed", 0) / frames if frames else float("nan"),
        "gcs_datagrams_sent": sent[0],
        "ap_interval_p50_us": int(m.group(1)) if m else None,
        "ap_interval_p99_us": int(m.group(2)) if m else None,
        "ap_interval_max_us": int(m.group(3)) if m else None,
    }
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin-dir", default=os.environ.get("SLUNG_BIN_DIR",
                                                        str(REPO / "target" / "release")))
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--phases", default="baseline,flood,burst")
    ap.add_argument("--flood-rate", type=int, default=20000)
    ap.add_argument("--burst", type=int, default=200)
    ap.add_argument("--burst-period", type=float, default=0.5)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    bin_dir = Path(args.bin_dir)
    print(f"== {os.cpu_count()} CPUs; load before: {os.getloadavg()}; binaries {bin_dir}")
    rows = []
    for phase in args.phases.split(","):
        r = run_phase(bin_dir, phase.strip(), args)
        if not r:
            return 1
        rows.append(r)
        print(f"{r['phase']:>8}: late {r['late_pct']:6.2f} % ({r['missed']} of {r['frames_sent']} "
              f"frames; late_applied {r['late_applied']}); GCS datagrams sent "
              f"{r['gcs_datagrams_sent']}; autopilot frame interval p50/p99/max "
              f"{r['ap_interval_p50_us']}/{r['ap_interval_p99_us']}/{r['ap_interval_max_us']} µs",
              flush=True)
    print(f"== load after: {os.getloadavg()}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
