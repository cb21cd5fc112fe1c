"""The shortened soak (issue 12): ``tools/soak.py`` for 15 s of wall clock — lockstep at full
speed, a flyer flying missions over UDP, a mission downloader on the offboard port, parameter
sets/reads/lists and stream commands over two TCP connections (all clients system 255,
component 190, on different links) — must end with no error: no client timeout, no process
death, no panic or ERROR line, and some of every kind of traffic.

Regression: the soak's clients once timed out (no MISSION_ACK for a burst upload, no
PARAM_VALUE echo, no COMMAND_ACK) a few times a minute. The vehicle had answered; the
clients' kernel receive buffers had overflowed with telemetry (streams left at their default
rates, ATTITUDE raised to 50 Hz of simulated time, at 50-250x real time) and dropped the
reply. The summary now reports those kernel drops beside the errors.
"""

from __future__ import annotations

import os
import subprocess
import sys

from conftest import PORT_OFFSET, REPO, TOOLS, bin_dir


def test_a_short_soak_ends_without_an_error():
    # Its own ports (the offset moved by 500): a module's stack may still hold the usual ones.
    env = dict(os.environ, SLUNG_BIN_DIR=str(bin_dir()))
    r = subprocess.run(
        [sys.executable, str(TOOLS / "soak.py"), "--duration", "15", "--sample-s", "5",
         "--port-offset", str(PORT_OFFSET + 500)],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=180,
    )
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert "errors: 0" in out, out
    for what in ("flights completed", "missions downloaded", "param sets", "stream commands"):
        assert what in out, f"no {what}:\n{out}"
    assert "RSS start" in out, out
