"""A mission flown through MAVProxy, scripted (no terminal): the test feeds MAVProxy's
command line through a pipe, the way ArduPilot's autotest drives it, and reads its output.

MAVProxy owns UDP 14550 (its `--master`); an independent pymavlink observer on UDP 14540
(the autopilot's second ground-station port) checks what the vehicle actually does.

MAVProxy commands used: `wp load` (QGC WPL 110 upload), `wp list` (download), `param set`,
`arm throttle`, `long MAV_CMD_MISSION_START 0 0`. Not `mode MISSION`: MAVProxy 1.8.75's
`mode` command passes pymavlink's PX4 mode tuple to `set_mode()`, which raises "required
argument is not a float" for every PX4 vehicle (a client bug, independent of this stack).
"""

from __future__ import annotations

import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import slung_mav as sm
from conftest import GCS_PORT, OFFBOARD_PORT
from slung_mav import mavlink

NORTH_M = 4.0
ALT_M = 2.5


def mavproxy_exe() -> list[str]:
    exe = Path(sys.executable).parent / "mavproxy.py"
    if exe.exists():
        return [sys.executable, str(exe)]
    found = shutil.which("mavproxy.py")
    if found is None:
        pytest.fail("mavproxy.py not installed (tools/requirements.txt pins MAVProxy)")
    return [sys.executable, found]


class MavProxy:
    def __init__(self, workdir: Path):
        cmd = mavproxy_exe() + [
            f"--master=udpin:127.0.0.1:{GCS_PORT}", "--source-system=254", "--no-state",
            "--default-modules=cmdlong,arm,wp,param,mode,link", "--nowait",
        ]
        self.proc = subprocess.Popen(cmd, cwd=workdir, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True, bufsize=1, start_new_session=True,
                                     env={**os.environ, "TERM": "dumb"})
        self.lines: list[str] = []
        self.q: queue.Queue = queue.Queue()
        threading.Thread(target=self._reader, daemon=True).start()

    def _reader(self):
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())
            self.q.put(line.rstrip())

    def send(self, command: str) -> None:
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def expect(self, pattern: str, timeout: float, pump=None) -> str:
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self.q.get(timeout=0.2)
            except queue.Empty:
                if pump is not None:
                    pump()
                continue
            if rx.search(line):
                return line
        raise AssertionError(f"MAVProxy never printed /{pattern}/ in {timeout:.0f} s; "
                             f"last output:\n" + "\n".join(self.lines[-30:]))

    def stop(self):
        try:
            self.proc.stdin.close()  # EOF ends MAVProxy's input loop
        except OSError:
            pass
        for sig, grace in ((None, 5.0), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            if sig is not None and self.proc.poll() is None:
                os.killpg(self.proc.pid, sig)
            try:
                self.proc.wait(timeout=grace)
                break
            except subprocess.TimeoutExpired:
                continue


def write_wpl(path: Path, lat_e7: int, lon_e7: int) -> None:
    lat, lon = lat_e7 * 1e-7, lon_e7 * 1e-7
    n_lat, _ = sm.offset_degE7(lat_e7, lon_e7, NORTH_M, 0.0)
    rows = [
        (0, 1, 3, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, lat, lon, ALT_M, 1),
        (1, 0, 3, mavlink.MAV_CMD_NAV_WAYPOINT, 0, 0, 0, 0, n_lat * 1e-7, lon, ALT_M, 1),
        (2, 0, 3, mavlink.MAV_CMD_NAV_LAND, 0, 0, 0, 0, n_lat * 1e-7, lon, 0.0, 1),
    ]
    text = "QGC WPL 110\n" + "".join(
        "\t".join(f"{v:.8f}" if isinstance(v, float) else str(v) for v in r) + "\n"
        for r in rows)
    path.write_text(text)


def test_mavproxy_mission_flight(stack, tmp_path):
    obs = sm.Vehicle.connect(f"udpin:127.0.0.1:{OFFBOARD_PORT}", timeout=15.0)
    mp = None
    try:
        pos = obs.wait("GLOBAL_POSITION_INT", 3.0)
        plan = tmp_path / "mission.txt"
        write_wpl(plan, pos.lat, pos.lon)
        mp = MavProxy(tmp_path)
        pump = lambda: obs.recv(None, 0.05)  # noqa: E731 - keep the observer's link alive
        mp.expect(r"Detected vehicle 1:1", 30.0, pump)
        # MAVProxy downloads the parameter list by itself first (PARAM_REQUEST_LIST).
        mp.expect(r"Received \d+ parameters", 60.0, pump)

        # A parameter through MAVProxy, read back independently.
        mp.send("param set PBC_KP_X 1.25")
        obs.wait_until(lambda: obs.param_read("PBC_KP_X").value == pytest.approx(1.25), 15.0,
                       "PBC_KP_X = 1.25 set by MAVProxy")
        mp.send("param set PBC_KP_X 1.0")

        # Upload with MAVProxy, verify by downloading with MAVProxy and with the observer.
        mp.send(f"wp load {plan}")
        mp.expect(r"Sent all 3 waypoints", 30.0, pump)
        stored = obs.mission_download()
        assert [i.command for i in stored] == [22, 16, 21], stored
        mp.send("wp list")
        mp.expect(r"Requesting 3 waypoints|Saved 3 waypoints|3 waypoints", 20.0, pump)

        # Arm and start the mission through MAVProxy.
        mp.send("arm throttle")
        obs.wait_armed(True, 20.0)
        mp.send("long MAV_CMD_MISSION_START 0 0")
        mp.expect(r"COMMAND_ACK: (MAV_CMD_)?MISSION_START: (MAV_RESULT_)?ACCEPTED", 20.0, pump)
        reached = []
        airborne = False
        deadline = time.monotonic() + 120.0
        while not (airborne and not obs.armed
                   and obs.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND):
            assert time.monotonic() < deadline, \
                f"mission not done in 120 s: reached {reached}, mode {obs.mode}"
            m = obs.recv(["MISSION_ITEM_REACHED", "EXTENDED_SYS_STATE", "HEARTBEAT"], 0.5)
            if m is not None and m.get_type() == "MISSION_ITEM_REACHED":
                reached.append(m.seq)
            airborne = airborne or obs.landed_state == mavlink.MAV_LANDED_STATE_IN_AIR
        assert 1 in reached, f"waypoint 1 never reported reached: {reached}"
        lp = obs.wait("LOCAL_POSITION_NED", 3.0)
        assert abs(lp.x - NORTH_M) < 1.0 and abs(lp.y) < 1.0, f"landed at {lp.x:.2f}, {lp.y:.2f}"
        assert mp.proc.poll() is None, "MAVProxy exited"
    finally:
        if mp is not None:
            mp.stop()
            # Shown by pytest on failure (captured stdout).
            print("--- MAVProxy output ---\n" + "\n".join(mp.lines[-80:]))
        obs.close()
