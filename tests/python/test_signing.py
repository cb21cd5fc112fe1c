"""MAVLink 2 signing against the real stack (issue 12), with pymavlink (which signs) and
MAVSDK (whose pinned 4.1.0 wheel cannot: see clients/mavsdk_signing.py).

The stack is started as ``mission sitl --sign`` (a passphrase is made in the autopilot's
data directory, the key is its SHA-256, as MAVProxy's ``signing key``), real time, ground
scenario. Proven here: an unsigned arm is refused (no ACK, still disarmed, a STATUSTEXT
says so); a signed one is accepted; the same signed frame sent again is refused (replay);
a frame signed with another key is refused; a key change (SETUP_SIGNING, signed) while
armed is refused and the key stays; the key file is mode 0600, 40 bytes (key + timestamp)
and its timestamp is saved as it advances; MAVSDK discovers the vehicle but its unsigned
arm is refused. Signing is off by default, so every other test module runs unsigned.
"""

from __future__ import annotations

import hashlib
import os
import stat
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

import conftest
from conftest import GCS_URL, OFFBOARD_PORT, Stack
import slung_mav as sm
from pymavlink import mavutil

mavlink = mavutil.mavlink
CLIENT = Path(__file__).parent / "clients" / "mavsdk_signing.py"
ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
EPOCH_2015 = 1420070400


class SignedStack(Stack):
    """The stack with signing on: ``mission sitl --sign`` (or, for SLUNG_STACK=direct, a
    passphrase file given as the autopilot's ``--signing-key``)."""

    def data_dir(self) -> Path:
        return self.workdir / ".local" / "slung-sitl"

    def commands(self):
        cmds = super().commands()
        if cmds[0][0] == "mission-sitl":
            name, cmd = cmds[0]
            return [(name, cmd[:2] + ["--sign"] + cmd[2:])]
        self.data_dir().mkdir(parents=True, exist_ok=True)
        pass_file = self.data_dir() / "sitl-signing-passphrase.txt"
        pass_file.write_text(os.urandom(16).hex() + "\n")
        pass_file.chmod(0o600)
        name, cmd = cmds[1]
        return [cmds[0], (name, cmd + ["--signing-key", str(pass_file)])]

    def passphrase(self) -> str:
        return (self.data_dir() / "sitl-signing-passphrase.txt").read_text().strip()

    def key(self) -> bytes:
        return hashlib.sha256(self.passphrase().encode()).digest()

    def key_file(self) -> Path:
        return self.data_dir() / "mavlink-signing-key.bin"


@pytest.fixture(scope="module")
def signed_stack(tmp_path_factory):
    st = SignedStack(tmp_path_factory.mktemp("sitl-signed"))
    try:
        st.start()
        conftest._current_stack = st
        st.wait_ready()
    except BaseException:
        st.stop()
        conftest._current_stack = None
        raise
    yield st
    st.stop()
    conftest._current_stack = None


def connect(stack: SignedStack, key: bytes | None):
    """A pymavlink ground station on udpin 14550, signing with ``key`` (None: unsigned).
    An unsigned pymavlink accepts the vehicle's signed frames (it cannot check them)."""
    if stack.dead():
        pytest.fail(f"the stack is not running: {stack.dead()}\n{stack.tails()}")
    v = sm.Vehicle.connect(GCS_URL, timeout=15.0)
    if key is not None:
        v.conn.setup_signing(key, sign_outgoing=True)
    return v


def armed_now(stack: SignedStack, seconds: float = 2.5) -> bool:
    """Whether the vehicle's heartbeats say armed (read over a fresh unsigned connection)."""
    with connect(stack, None) as v:
        v.drain(seconds)
        return v.armed


def ready_to_arm(v, timeout: float = 90.0) -> None:
    """Until SYS_STATUS says the pre-arm checks pass (landed and settled again after an
    earlier arming: with the default `gps` sensing the estimate's land detector needs a
    moment after a disarm), as a ground station shows "Ready to fly" before arming."""
    prearm = mavutil.mavlink.MAV_SYS_STATUS_PREARM_CHECK
    deadline = time.monotonic() + timeout
    while True:
        st = v.recv("SYS_STATUS", 1.0)
        if st is not None and st.onboard_control_sensors_health & prearm:
            return
        assert time.monotonic() < deadline, \
            f"not ready to arm within {timeout:.0f} s: {v.statustext_since(0.0)[-5:]}"


def ack_for(v, command: int, timeout: float):
    return v.recv("COMMAND_ACK", timeout, cond=lambda m: m.command == command)


def key_file_record(stack: SignedStack) -> tuple[bytes, int, int]:
    """(key, timestamp, mode) of the key file."""
    p = stack.key_file()
    b = p.read_bytes()
    assert len(b) == 40, f"{p}: {len(b)} bytes"
    return b[:32], struct.unpack("<Q", b[32:])[0], stat.S_IMODE(p.stat().st_mode)


def test_an_unsigned_arm_is_refused_with_a_statustext(signed_stack):
    # Given a ground station that does not sign
    with connect(signed_stack, None) as v:
        t0 = time.monotonic()
        # When it sends arm three times
        acks = []
        for _ in range(3):
            v.conn.mav.command_long_send(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0)
            acks.append(ack_for(v, ARM, 1.0))
        # Then no ACK comes back (the frames are dropped before the vehicle sees them)
        assert acks == [None, None, None]
        # And a STATUSTEXT reports refused frames
        v.wait_until(lambda: any(t.startswith("Signing refused")
                                 for t in v.statustext_since(t0)),
                     8.0, "a 'Signing refused ...' STATUSTEXT")
        assert any("unsigned" in t for t in v.statustext_since(t0)), v.statustext_since(t0)
    # And the vehicle is still disarmed
    assert not armed_now(signed_stack)


def test_a_signed_arm_is_accepted(signed_stack):
    with connect(signed_stack, signed_stack.key()) as v:
        ready_to_arm(v)
        ack = v.command_long(ARM, [1])
        v.require_accepted(ack, "signed arm")
        v.wait_armed(True, 5.0)
        v.require_accepted(v.command_long(ARM, [0]), "signed disarm")
        v.wait_armed(False, 5.0)


def test_a_replayed_signed_frame_is_refused(signed_stack):
    with connect(signed_stack, signed_stack.key()) as v:
        ready_to_arm(v)
        # Given the bytes of a signed arm command, sent once: armed
        msg = v.conn.mav.command_long_encode(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0)
        raw = bytes(msg.pack(v.conn.mav))
        assert raw[2] & mavlink.MAVLINK_IFLAG_SIGNED
        v.conn.write(raw)
        ack = ack_for(v, ARM, 3.0)
        assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
        v.wait_armed(True, 5.0)
        v.require_accepted(v.command_long(ARM, [0]), "signed disarm")
        v.wait_armed(False, 5.0)
        # When the same bytes are sent again
        v.conn.write(raw)
        # Then no ACK, and the vehicle stays disarmed
        assert ack_for(v, ARM, 2.0) is None
        v.drain(1.0)
        assert not v.armed


def test_a_frame_signed_with_another_key_is_refused(signed_stack):
    wrong = hashlib.sha256(b"not the passphrase").digest()
    # (a ground station with the wrong key cannot read the vehicle's frames either: they
    # fail its own signature check)
    v = connect(signed_stack, wrong)
    try:
        for _ in range(3):
            v.conn.mav.command_long_send(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0)
            time.sleep(0.3)
    finally:
        v.close()
    assert not armed_now(signed_stack)


def test_a_key_change_while_armed_is_refused(signed_stack):
    key = signed_stack.key()
    new_key = hashlib.sha256(b"another passphrase").digest()
    with connect(signed_stack, key) as v:
        ready_to_arm(v)
        v.require_accepted(v.command_long(ARM, [1]), "signed arm")
        v.wait_armed(True, 5.0)
        t0 = time.monotonic()
        # When a signed SETUP_SIGNING with a new key arrives while armed
        ts = int((time.time() - EPOCH_2015) * 1e5)
        v.conn.mav.setup_signing_send(1, 1, list(new_key), ts)
        # Then it is refused, said so, and the key stays
        v.wait_until(lambda: any("SETUP_SIGNING refused while armed" in t
                                 for t in v.statustext_since(t0)),
                     5.0, "'SETUP_SIGNING refused while armed'")
        assert key_file_record(signed_stack)[0] == key
        # and the old key still commands the vehicle
        v.require_accepted(v.command_long(ARM, [0]), "signed disarm with the old key")
        v.wait_armed(False, 5.0)
    # An unsigned SETUP_SIGNING (on an untrusted UDP link) is refused once a key is set
    with connect(signed_stack, None) as v:
        v.conn.mav.setup_signing_send(1, 1, list(new_key), 0)
        v.drain(1.5)
    assert key_file_record(signed_stack)[0] == key
    with connect(signed_stack, key) as v:
        ready_to_arm(v)
        v.require_accepted(v.command_long(ARM, [1]), "signed arm after the refused change")
        v.wait_armed(True, 5.0)
        v.require_accepted(v.command_long(ARM, [0]), "signed disarm")


def test_the_key_file_is_private_and_its_timestamp_is_saved_as_it_advances(signed_stack):
    # The key file: mode 0600, 40 bytes, the passphrase's SHA-256, then the timestamp
    key, ts1, mode = key_file_record(signed_stack)
    assert mode == 0o600, oct(mode)
    assert key == signed_stack.key()
    now = int((time.time() - EPOCH_2015) * 1e5)
    assert abs(ts1 - now) < 120 * 100_000, (ts1, now)
    # saved every 10 s while it advances (every frame the vehicle signs advances it)
    deadline = time.monotonic() + 25.0
    ts2 = ts1
    while ts2 <= ts1 and time.monotonic() < deadline:
        time.sleep(1.0)
        ts2 = key_file_record(signed_stack)[1]
    assert ts2 > ts1, "the timestamp was not saved again within 25 s"
    assert key_file_record(signed_stack)[2] == 0o600


def test_mavsdk_sees_the_signed_vehicle_but_its_unsigned_commands_are_refused(signed_stack):
    try:
        r = subprocess.run([sys.executable, str(CLIENT), "--connect",
                            f"udpin://127.0.0.1:{OFFBOARD_PORT}"],
                           capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired as e:
        raise AssertionError(f"MAVSDK client did not finish: {e.stdout}") from None
    done = [ln.split()[1] for ln in r.stdout.splitlines() if ln.startswith("STEP ")]
    assert r.returncode == 0 and r.stdout.rstrip().endswith("PASS"), \
        f"steps: {done}\n{r.stdout}\n{r.stderr[-3000:]}"
    assert done == ["connect", "arm_refused"]
    assert not armed_now(signed_stack)
