"""The parameter protocol as a ground station uses it (pymavlink, PX4 bytewise encoding)."""

from __future__ import annotations

import math
import re
import time

import pytest

from slung_mav import mavlink

GAIN = "ADRC_KP_X"  # a REAL32 gain with a documented range (0.01..100)
CHOICE = "CTRL_OUTER"  # an INT32 choice: 0 = ADRC, 1 = PBC


def test_full_download(vehicle):
    # When the whole list is requested (PARAM_REQUEST_LIST, gaps re-read by index),
    # Then every index 0..count-1 arrives exactly once with one consistent count and
    # unique, valid names.
    res = vehicle.param_fetch_all(timeout=60.0)
    assert res.count > 20, f"only {res.count} parameters"
    assert res.counts_seen == {res.count}, f"param_count varies: {res.counts_seen}"
    assert sorted(res.by_index) == list(range(res.count))
    assert not res.duplicates, f"indices sent twice during one list: {res.duplicates[:10]}"
    names = [p.name for p in res.by_index.values()]
    assert len(set(names)) == len(names), "duplicate names"
    bad = [n for n in names if not re.fullmatch(r"[A-Z][A-Z0-9_]{0,15}", n)]
    assert not bad, f"names not upper case / longer than 16: {bad}"
    values = res.values()
    assert values[CHOICE] == 0, "ADRC is the default outer loop"
    assert values[GAIN] == pytest.approx(2.0), "paper Table 5 k_px"
    assert all(math.isfinite(v) for v in values.values())


def test_read_by_name_and_index(vehicle):
    by_name = vehicle.param_read(GAIN)
    assert by_name.index != 65535 and by_name.index >= 0, "answered by name without index"
    vehicle.conn.mav.param_request_read_send(1, 1, b"", by_name.index)
    by_index = vehicle.wait("PARAM_VALUE", 3.0,
                            cond=lambda m: m.param_index == by_name.index)
    assert vehicle.decode_param(by_index).name == GAIN
    ctrl = vehicle.param_read(CHOICE)
    assert ctrl.param_type == mavlink.MAV_PARAM_TYPE_INT32
    assert ctrl.value in (0, 1)


def test_set_echoes_new_value(vehicle):
    old = vehicle.param_read(GAIN)
    new = round(old.value * 1.25, 3)
    try:
        echo = vehicle.param_set(GAIN, new)
        assert echo.name == GAIN and echo.index == old.index
        assert echo.value == pytest.approx(new, rel=1e-6)
        assert vehicle.param_read(GAIN).value == pytest.approx(new, rel=1e-6)
    finally:
        vehicle.param_set(GAIN, old.value)
    assert vehicle.param_read(GAIN).value == pytest.approx(old.value, rel=1e-6)


def test_int_param_set_bytewise(vehicle):
    # CTRL_OUTER 0 -> 1 -> 0, encoded bytewise as PX4/QGC/MAVSDK do.
    assert vehicle.param_read(CHOICE).value == 0
    try:
        assert vehicle.param_set(CHOICE, 1).value == 1
    finally:
        assert vehicle.param_set(CHOICE, 0).value == 0


@pytest.mark.parametrize("bad,kind", [
    (1.0e6, "out of range"),
    (-5.0, "out of range"),
    (float("nan"), "NaN"),
    (float("inf"), "infinite"),
])
def test_bad_value_refused(vehicle, bad, kind):
    # When a gain is set to a value it must not take, Then the old value is echoed and a
    # STATUSTEXT says why.
    old = vehicle.param_read(GAIN)
    t0 = time.monotonic()
    echo = vehicle.param_set(GAIN, bad, mavlink.MAV_PARAM_TYPE_REAL32)
    assert echo.name == GAIN
    assert echo.value == pytest.approx(old.value), f"{kind} value accepted: echo {echo.value}"
    vehicle.recv(None, 1.0)
    texts = vehicle.statustext_since(t0)
    assert texts, f"no STATUSTEXT for a refused {kind} PARAM_SET"
    assert vehicle.param_read(GAIN).value == pytest.approx(old.value)


def test_wrong_type_and_non_integer_refused(vehicle):
    old = vehicle.param_read(CHOICE)
    t0 = time.monotonic()
    # REAL32 sent for an INT32 parameter.
    echo = vehicle.param_set(CHOICE, 1.0, mavlink.MAV_PARAM_TYPE_REAL32)
    assert echo.value == old.value, "a REAL32 PARAM_SET changed an INT32 parameter"
    # An integer out of the choice's range (0..1).
    echo = vehicle.param_set(CHOICE, 7, mavlink.MAV_PARAM_TYPE_INT32)
    assert echo.value == old.value, "CTRL_OUTER accepted 7"
    vehicle.recv(None, 1.0)
    assert len(vehicle.statustext_since(t0)) >= 2, "refusals without STATUSTEXT"
    assert vehicle.param_read(CHOICE).value == old.value


def test_tune_live_tool(vehicle, tool):
    # The user-facing script: switch to PBC and back, set a gain; a bad gain fails loudly.
    vehicle.close()  # the tool binds UDP 14550 itself
    r = tool("tune_live.py", "--controller", "pbc", "--set", "PBC_KP_X=1.5", timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "CTRL_OUTER: 0 -> 1" in r.stdout
    r = tool("tune_live.py", "--controller", "adrc", "--set", "PBC_KP_X=1.0", timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "CTRL_OUTER: 1 -> 0" in r.stdout
    r = tool("tune_live.py", "--set", "PBC_KP_X=1e9", timeout=60)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "refused" in r.stderr
