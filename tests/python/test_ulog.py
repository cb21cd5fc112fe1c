"""ULog flight logs as PX4 users read them: pyulog (the reader Flight Review uses) and its
``ulog_info`` / ``ulog_params`` command-line tools, on the logs `mission sitl` makes by
default (one per arming, in ``log/`` of the autopilot's data directory).

A short flight at real time: arm, take off, a PARAM_SET in the air (and a refused one, whose
STATUSTEXT must be logged), land and auto-disarm; then a second arming on the ground. Every
``.ulg`` reads; the PX4-named and our own topics are there with monotonic timestamps at the
configured rates (control rate 250 Hz, ``vehicle_status`` 5 Hz, ±5 %); the parameters at
start equal what the vehicle reports over MAVLink, the in-flight PARAM_SET is a logged
change; the STATUSTEXTs the ground station received in flight are logged strings.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import conftest
import slung_mav as sm
from slung_mav import mavlink

from pyulog import ULog  # tools/requirements.txt

CONTROL_RATE_HZ = 250.0
STATUS_RATE_HZ = 5.0
GAIN = "ADRC_KP_X"

PX4_TOPICS = ["vehicle_local_position", "vehicle_attitude", "vehicle_angular_velocity",
              "vehicle_local_position_setpoint", "vehicle_attitude_setpoint",
              "vehicle_rates_setpoint", "actuator_motors", "vehicle_status"]
OUR_TOPICS = ["payload_swing", "eso_disturbance", "controller_outer"]


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    """`mission sitl` (ULogs on by default) in a fresh home: this module needs its logs."""
    old = os.environ.get("SLUNG_STACK")
    os.environ["SLUNG_STACK"] = "mission"
    st = conftest.Stack(tmp_path_factory.mktemp("sitl-ulog"))
    try:
        st.start()
        conftest._current_stack = st
        st.wait_ready()
    except BaseException:
        st.stop()
        raise
    finally:
        if old is None:
            os.environ.pop("SLUNG_STACK", None)
        else:
            os.environ["SLUNG_STACK"] = old
    yield st
    st.stop()
    conftest._current_stack = None


def log_dir(stack) -> Path:
    # conftest gives the stack XDG_DATA_HOME=<workdir>/.local
    return stack.workdir / ".local" / "slung-sitl" / "log"


def closed_logs(stack) -> int:
    text = "\n".join(p.read_text(errors="replace") for _, _, p in stack.procs)
    return len(re.findall(r"ULog: closed ", text))


@pytest.fixture(scope="module")
def flight(stack):
    """Fly once, arm once more on the ground; return what the ground station saw."""
    v = sm.Vehicle.connect(conftest.GCS_URL, timeout=15.0)
    try:
        try:
            alt = float(v.param_read("MIS_TAKEOFF_ALT").value)
        except sm.MavTimeout:
            alt = 2.5
        start_value = v.param_read(GAIN).value
        # Heights from the start point (the estimate's z on the ground is not exactly the
        # local origin's with the default `gps` sensing; the takeoff altitude is above home).
        z0 = v.wait("LOCAL_POSITION_NED", 3.0).z
        v.arm(timeout=30.0)
        t_armed = time.monotonic()
        v.set_mode("TAKEOFF")
        v.wait_until(lambda: v.height() + z0 >= 0.85 * alt
                     and v.landed_state == mavlink.MAV_LANDED_STATE_IN_AIR,
                     60.0, f"height {0.85 * alt:.2f} m in the air")
        # In the air: a PARAM_SET that is taken, and one that is refused with a STATUSTEXT
        new_value = round(start_value * 1.1, 3)
        echo = v.param_set(GAIN, new_value)
        assert echo.value == pytest.approx(new_value, rel=1e-6)
        t_refused = time.monotonic()
        refused = v.param_set(GAIN, 1.0e6)
        assert refused.value == pytest.approx(new_value, rel=1e-6)
        v.wait_until(lambda: v.statustext_since(t_refused), 5.0, "STATUSTEXT for the refusal")
        refusal_texts = v.statustext_since(t_refused)
        v.recv(None, 2.0)
        t_land = time.monotonic()
        in_flight_texts = [t for (ts, _s, t) in v.statustexts if t_armed + 0.5 <= ts < t_land]
        params = v.param_fetch_all(timeout=60.0).values()
        v.set_mode("LAND")
        v.wait_landed_disarmed(90.0)
        # A second arming on the ground: its own log
        v.recv(None, 1.0)
        v.arm(timeout=30.0)
        v.recv(None, 2.0)
        v.disarm()
        deadline = time.monotonic() + 20.0
        while closed_logs(stack) < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
        assert closed_logs(stack) >= 2, stack.tails()
        v.param_set(GAIN, start_value)
    finally:
        v.close()
    return {"params": params, "new_value": new_value, "refusal_texts": refusal_texts,
            "in_flight_texts": in_flight_texts}


def logs(stack) -> list[Path]:
    files = sorted(log_dir(stack).glob("*.ulg"))
    assert files, f"no .ulg in {log_dir(stack)}"
    return files


def test_one_log_per_arming_and_every_log_reads(stack, flight):
    files = logs(stack)
    assert len(files) == 2, [f.name for f in files]
    assert all(re.fullmatch(r"log_\d{3}_\d{4}-\d\d-\d\d_\d\d-\d\d-\d\d\.ulg", f.name)
               for f in files), [f.name for f in files]
    for f in files:
        u = ULog(str(f))
        names = {d.name for d in u.data_list}
        missing = [t for t in PX4_TOPICS + OUR_TOPICS if t not in names]
        assert not missing, f"{f.name}: missing topics {missing}"
        assert u.msg_info_dict["sys_name"] == "slung-sitl"
        assert "ver_sw" in u.msg_info_dict
        assert not u.dropouts, f"{f.name}: dropouts {u.dropouts}"
        assert not u.file_corruption, f"{f.name}: pyulog found corruption"
        for d in u.data_list:
            ts = d.data["timestamp"]
            assert len(ts) > 0
            assert np.all(np.diff(ts.astype(np.int64)) > 0), \
                f"{f.name}: {d.name} timestamps not strictly increasing"
            assert d.multi_id == 0


def rate_hz(u: ULog, topic: str) -> float:
    ts = u.get_dataset(topic).data["timestamp"].astype(np.float64) * 1e-6
    return (len(ts) - 1) / (ts[-1] - ts[0])


def test_rates_as_configured(stack, flight):
    flight_log = ULog(str(logs(stack)[0]))
    duration = (flight_log.last_timestamp - flight_log.start_timestamp) * 1e-6
    assert duration > 10.0, f"the flight log covers {duration:.1f} s"
    for topic in ["vehicle_local_position", "vehicle_attitude", "actuator_motors",
                  "payload_swing", "controller_outer", "vehicle_attitude_setpoint"]:
        r = rate_hz(flight_log, topic)
        assert r == pytest.approx(CONTROL_RATE_HZ, rel=0.05), f"{topic}: {r:.1f} Hz"
    r = rate_hz(flight_log, "vehicle_status")
    assert r == pytest.approx(STATUS_RATE_HZ, rel=0.05), f"vehicle_status: {r:.2f} Hz"


def test_frames_and_values_are_px4s(stack, flight):
    u = ULog(str(logs(stack)[0]))
    lp = u.get_dataset("vehicle_local_position").data
    # NED: in the air z is negative (up is −z), the takeoff altitude above the start
    assert np.nanmin(lp["z"]) < lp["z"][0] - 1.0
    att = u.get_dataset("vehicle_attitude").data
    norm = np.sqrt(sum(att[f"q[{i}]"] ** 2 for i in range(4)))
    assert np.allclose(norm, 1.0, atol=1e-5)
    st = u.get_dataset("vehicle_status").data
    assert st["arming_state"][0] == 2 and st["arming_state"][-1] == 1  # armed … disarmed
    assert 17 in set(st["nav_state"]), "AUTO_TAKEOFF seen"
    motors = u.get_dataset("actuator_motors").data
    assert np.nanmax(motors["control[0]"]) > 0.2
    assert np.all(np.isnan(motors["control[4]"]))


def test_parameters_at_start_and_the_change_in_flight(stack, flight):
    u = ULog(str(logs(stack)[0]))
    want = flight["params"]
    assert want, "no parameters fetched over MAVLink"
    got = u.initial_parameters
    missing = sorted(set(want) - set(got))
    assert not missing, f"parameters not in the log: {missing[:10]}"
    # MAVLink carries REAL32 / INT32, the log float / int32: the same numbers, except the
    # one set in flight (the fetch happened after the set)
    for name, value in want.items():
        if name == GAIN:
            continue
        assert got[name] == pytest.approx(value, rel=1e-6, abs=1e-9), name
    assert got[GAIN] != pytest.approx(flight["new_value"])
    changes = [(t, n, v) for (t, n, v) in u.changed_parameters if n == GAIN]
    assert len(changes) == 1, u.changed_parameters
    t, _, v = changes[0]
    assert v == pytest.approx(flight["new_value"], rel=1e-6)
    assert u.start_timestamp < t <= u.last_timestamp
    # PX4's 'Q' messages: the system-wide defaults of every parameter
    assert u.has_default_parameters
    defaults = u.get_default_parameters(0)
    assert set(want) <= set(defaults)
    assert defaults["CTRL_OUTER"] == 0


def test_statustexts_are_logged_strings(stack, flight):
    u = ULog(str(logs(stack)[0]))
    logged = [m.message for m in u.logged_messages]
    assert flight["refusal_texts"], "the refused PARAM_SET sent no STATUSTEXT"
    for text in flight["refusal_texts"] + flight["in_flight_texts"]:
        assert text in logged, f"{text!r} not in the log: {logged}"
    refusal = [m for m in u.logged_messages if m.message == flight["refusal_texts"][0]][0]
    assert refusal.log_level <= ord("4"), "a refusal is a warning or worse"
    assert u.start_timestamp <= refusal.timestamp <= u.last_timestamp


@pytest.mark.parametrize("tool,expect", [
    ("ulog_info", ["vehicle_attitude", "payload_swing", "sys_name: slung-sitl"]),
    ("ulog_params", [GAIN, "CTRL_OUTER"]),
])
def test_pyulog_command_line_tools(stack, flight, tool, expect):
    exe = Path(sys.executable).parent / tool
    exe = str(exe) if exe.exists() else shutil.which(tool)
    assert exe, f"{tool} not installed (pyulog's console script)"
    for f in logs(stack):
        r = subprocess.run([exe, str(f)], capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stdout + r.stderr
        for e in expect:
            assert e in r.stdout, f"{tool} {f.name}: {e!r} missing"
