#!/usr/bin/env python3
"""Print golden MAVLink 2 *signed* frames made by pymavlink (an independent implementation
of mavlink.io "Message Signing"), for the autopilot's signing tests
(`autopilot/tests/gcs_signing.rs`): our verifier must accept pymavlink's frames, and our
signer must produce pymavlink's bytes exactly (so each side accepts the other's).

Usage:
    python3 -m venv .venv && .venv/bin/pip install -r tools/requirements.txt
    .venv/bin/python tools/golden/make_signing_frames.py

Fixed inputs: key = bytes 0..31, link id 3, timestamp 0x0123456789AB (10 us ticks since
2015-01-01), then +1 per frame as pymavlink does.
"""

from pymavlink.dialects.v20 import common as mavlink2

KEY = bytes(range(32))
LINK_ID = 3
TIMESTAMP = 0x0123456789AB


def signed(sys_id, comp_id, seq, msg, timestamp):
    mav = mavlink2.MAVLink(None, srcSystem=sys_id, srcComponent=comp_id)
    mav.seq = seq
    mav.signing.secret_key = KEY
    mav.signing.link_id = LINK_ID
    mav.signing.timestamp = timestamp
    mav.signing.sign_outgoing = True
    return bytes(msg.pack(mav))


def show(name, b):
    print(f"// {name} ({len(b)} bytes)")
    print(f'const {name}: &str = "{b.hex()}";')


# A ground station's arm command: COMMAND_LONG 400 (param1 = 1) from 255/190 to 1/1.
show("PYMAVLINK_ARM", signed(255, 190, 7, mavlink2.MAVLink_command_long_message(
    1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0), TIMESTAMP))
# The vehicle's HEARTBEAT as our codec encodes it (quadrotor, PX4, base_mode 81,
# custom_mode AUTO.LOITER, standby), from 1/1, sequence 0, the next timestamp.
show("PYMAVLINK_HEARTBEAT", signed(1, 1, 0, mavlink2.MAVLink_heartbeat_message(
    2, 12, 81, 0x04030000, 3, 3), TIMESTAMP + 1))
