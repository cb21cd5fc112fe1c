"""The swing-damping controller (CTRL_OUTER = 2) selected live over MAVLink (pymavlink).

In flight the outer loop is switched ADRC -> swing with PARAM_SET, as a ground station
does; the swing estimator's telemetry (SWX_*, SW_SRC) appears while it flies, the hover is
held across the switch (bumpless), and back to ADRC it stops. Real time (--speed 1); all
waits are bounded and generous, the motion is simulation-timed.
"""

from __future__ import annotations

import math
import time

import slung_mav as sm
from slung_mav import mavlink


def named_values(vehicle, seconds: float) -> dict[str, float]:
    """The last NAMED_VALUE_FLOAT of each name seen within `seconds` (wall)."""
    seen: dict[str, float] = {}
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        m = vehicle.recv("NAMED_VALUE_FLOAT", 0.5)
        if m is not None:
            name = m.name.decode() if isinstance(m.name, bytes) else m.name
            seen[name.rstrip("\x00")] = float(m.value)
    return seen


def worst_deviation(vehicle, target, seconds: float) -> float:
    worst = 0.0
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        m = vehicle.recv("LOCAL_POSITION_NED", 0.5)
        if m is not None:
            worst = max(worst, math.dist((m.x, m.y, m.z), target))
    return worst


def test_switch_to_the_swing_controller_in_flight_and_back(vehicle):
    # Given the vehicle hovering after TAKEOFF under ADRC (the default outer loop),
    try:
        alt = float(vehicle.param_read("MIS_TAKEOFF_ALT").value)
    except sm.MavTimeout:
        alt = 2.5
    vehicle.arm(timeout=30.0)
    vehicle.set_mode("TAKEOFF")
    vehicle.wait_until(lambda: vehicle.height() >= 0.85 * alt
                       and vehicle.landed_state == mavlink.MAV_LANDED_STATE_IN_AIR,
                       60.0, f"height {0.85 * alt:.2f} m in the air")
    vehicle.wait_mode("LOITER", 30.0)
    time.sleep(3.0)
    lp = vehicle.wait("LOCAL_POSITION_NED", 3.0)
    hold = (lp.x, lp.y, lp.z)
    # No swing-controller telemetry while ADRC flies.
    assert "SW_SRC" not in named_values(vehicle, 2.0)
    before = worst_deviation(vehicle, hold, 3.0)
    # When CTRL_OUTER is set to 2 (swing),
    echo = vehicle.param_set("CTRL_OUTER", 2)
    assert echo.value == 2, f"CTRL_OUTER echoed {echo.value}"
    # Then the swing estimate's telemetry flows, naming its source (2: fused, the default),
    seen = named_values(vehicle, 3.0)
    for name in ("SWX_TH", "SWX_PH", "SWX_THD", "SWX_PHD", "SW_SRC"):
        assert name in seen, f"{name} not sent while the swing controller flies: {sorted(seen)}"
    assert seen["SW_SRC"] in (0.0, 1.0, 2.0), seen["SW_SRC"]
    assert all(math.isfinite(v) for v in seen.values())
    # and the hover is held across the switch (no more than before, plus 0.2 m).
    after = worst_deviation(vehicle, hold, 4.0)
    assert after <= before + 0.2 and after < 0.5, \
        f"switching to swing moved the hover: {before:.2f} m before, {after:.2f} m after"
    # When switched back to ADRC, Then the hover still holds and the telemetry stops.
    assert vehicle.param_set("CTRL_OUTER", 0).value == 0
    back = worst_deviation(vehicle, hold, 3.0)
    assert back < 0.5, f"back on ADRC {back:.2f} m from the hover point"
    named_values(vehicle, 1.0)  # messages already in flight
    assert "SW_SRC" not in named_values(vehicle, 2.0)
    vehicle.set_mode("LAND")
    vehicle.wait_landed_disarmed(90.0)
