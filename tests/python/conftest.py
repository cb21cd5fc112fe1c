"""pytest fixtures for the end-to-end client tests: start the SITL stack, connect to it.

The stack comes from ``$SLUNG_BIN_DIR`` (``tools/test.sh`` sets it to ``target/ci``;
default the first of ``<repo>/target/{ci,release,debug}`` holding the binaries; missing
binaries fail the tests with the command that builds them). It is started as ``mission sitl --speed 1`` when the
``mission`` binary has that subcommand, else as ``sim_bridge --speed 1 --on-ground`` plus
``autopilot`` (``SLUNG_STACK=mission|direct`` forces one; ``SLUNG_SITL_SPEED`` changes the
speed, ``SLUNG_SITL_ARGS`` adds `mission sitl` options). Real time by default: the clients
(MAVSDK, MAVProxy) keep wall-clock timeouts, as against a real vehicle; stream rates are
checked on the vehicle's clock.

Ports are the defaults users get (simulator 4560, ground stations UDP 14550 and 14540, TCP
5760), all on 127.0.0.1; ``SLUNG_E2E_PORT_OFFSET=N`` moves all four by N to run beside
another stack or ground station. A port already taken fails the start-up with a clear error.
Run in parallel (pytest-xdist, ``-n 3 --dist loadfile`` as ``tools/test.sh`` does), worker
``gwK`` adds K × 100 to the offset: each worker has its own stack on its own ports, and the
check that ours is the only vehicle sending to the ground-station port is per worker.
``--dist loadfile`` keeps a module's tests on one worker, in file order: they share the
module's stack.

Each test module gets its own freshly started stack (so a failed flight cannot leave the
next module a vehicle in the air), in its own temporary working and home directory (the
autopilot's persisted parameters land there, never in the user's files), with its output in
``stack-*.log`` files whose tails are attached to every failure report. Everything is
stopped at teardown: SIGINT (Ctrl-C, what `mission sitl` expects) to the process group we
started, then SIGTERM, then SIGKILL, each bounded.
"""

from __future__ import annotations

import os
import shlex
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
TOOLS = REPO / "tools"
sys.path.insert(0, str(TOOLS))

import slung_mav as sm  # noqa: E402

#: Port distance between the stacks of two pytest-xdist workers (``pytest -n N``): worker
#: ``gwK`` moves every port by K × this on top of SLUNG_E2E_PORT_OFFSET, so parallel workers
#: never share a port (the four ports of one stack span 4560…14550, so 100 apart never meet).
WORKER_PORT_STRIDE = 100


def xdist_worker_index() -> int:
    """K of pytest-xdist's worker ``gwK`` (``PYTEST_XDIST_WORKER``), 0 without xdist."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    return int(worker[2:]) if worker.startswith("gw") and worker[2:].isdigit() else 0


#: The default ports (DESIGN.md "Ports"); SLUNG_E2E_PORT_OFFSET=N moves them all by N so the
#: suite can run beside another SITL or ground station on the same machine, and each
#: pytest-xdist worker moves them by another WORKER_PORT_STRIDE.
PORT_OFFSET = (int(os.environ.get("SLUNG_E2E_PORT_OFFSET", "0"))
               + WORKER_PORT_STRIDE * xdist_worker_index())
SIM_PORT = 4560 + PORT_OFFSET
GCS_PORT = 14550 + PORT_OFFSET
OFFBOARD_PORT = 14540 + PORT_OFFSET
TCP_PORT = 5760 + PORT_OFFSET
GCS_URL = f"udpin:127.0.0.1:{GCS_PORT}"
#: Wall-clock budget for the stack to come up (cold start on a loaded 2-core CI machine).
STARTUP_TIMEOUT_S = 45.0
#: Simulated time the vehicle may take to pass its pre-arm checks once up (with the default
#: `gps` sensing the EKF aligns and converges on the ground first, as PX4's "Ready for
#: takeoff" waits for EKF2), and the wall-clock cap on that wait (a slowed simulation).
READY_SIM_S = 60.0
READY_WALL_CAP_S = 240.0
SPEED = os.environ.get("SLUNG_SITL_SPEED", "1")


#: The binaries the tests start, and the command that builds them.
BINARIES = ("mission", "sim_bridge", "autopilot")
BUILD_COMMAND = ("cargo build --release -p sim_bridge -p autopilot -p mission --bins "
                 "(or bash tools/test.sh, which builds them and sets SLUNG_BIN_DIR)")


def bin_dir() -> Path:
    """``$SLUNG_BIN_DIR``, else the first of ``target/{ci,release,debug}`` holding all the
    binaries (else ``target/release``, so that errors name it)."""
    env = os.environ.get("SLUNG_BIN_DIR")
    if env:
        return Path(env)
    for profile in ("ci", "release", "debug"):
        d = REPO / "target" / profile
        if all((d / b).is_file() for b in BINARIES):
            return d
    return REPO / "target" / "release"


def require_bin(name: str) -> Path:
    """The binary ``name`` of :func:`bin_dir`; a missing one fails the test with the command
    that builds it (a test that needs the binaries never passes by skipping)."""
    exe = bin_dir() / name
    if not exe.is_file():
        pytest.fail(f"{exe} not found: build it with `{BUILD_COMMAND}`, or set SLUNG_BIN_DIR",
                    pytrace=False)
    return exe


def _port_free(port: int, kind: int) -> bool:
    s = socket.socket(socket.AF_INET, kind)
    try:
        s.bind(("127.0.0.1", port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def _help(exe: Path, *args: str) -> str:
    try:
        out = subprocess.run([str(exe), *args, "--help"], capture_output=True, text=True,
                             timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return ""
    return out.stdout + out.stderr


class Stack:
    """The running SITL processes."""

    def __init__(self, workdir: Path):
        self.workdir = workdir
        self.procs: list[tuple[str, subprocess.Popen, Path]] = []

    def commands(self) -> list[tuple[str, list[str]]]:
        d = bin_dir()
        mission, sim, ap = d / "mission", d / "sim_bridge", d / "autopilot"
        extra = shlex.split(os.environ.get("SLUNG_SITL_ARGS", ""))
        gcs_ports = []  # the autopilot's defaults unless moved
        if PORT_OFFSET:
            gcs_ports = ["--gcs-udp", f"127.0.0.1:{GCS_PORT},127.0.0.1:{OFFBOARD_PORT}",
                         "--tcp", f"127.0.0.1:{TCP_PORT}"]
        choice = os.environ.get("SLUNG_STACK", "auto")
        if choice not in ("auto", "mission", "direct"):
            raise pytest.UsageError(f"SLUNG_STACK={choice!r}: use auto, mission or direct")
        if choice in ("auto", "mission") and mission.exists() and "--speed" in _help(mission,
                                                                                    "sitl"):
            cmd = [str(mission), "sitl", "--speed", SPEED]
            if PORT_OFFSET:
                cmd += ["--sim-port", str(SIM_PORT), *gcs_ports]
            cmd += extra
            return [("mission-sitl", cmd)]
        if choice == "mission":
            raise RuntimeError(f"{mission} has no working `sitl` subcommand")
        for exe in (sim, ap):
            if not exe.exists():
                raise RuntimeError(f"{exe} not found: build with `{BUILD_COMMAND}`, "
                                   "or set SLUNG_BIN_DIR")
        sim_cmd = [str(sim), "--speed", SPEED, "--bind", f"127.0.0.1:{SIM_PORT}"]
        if "--on-ground" in _help(sim):
            sim_cmd.append("--on-ground")  # as `mission sitl`: landed, payload on the ground
        return [("sim_bridge", sim_cmd), ("autopilot", [str(ap), "--sim", f"127.0.0.1:{SIM_PORT}",
                                                    *gcs_ports, *extra])]

    def start(self) -> None:
        busy = [p for p, k in ((SIM_PORT, socket.SOCK_DGRAM), (GCS_PORT, socket.SOCK_DGRAM),
                               (OFFBOARD_PORT, socket.SOCK_DGRAM), (TCP_PORT, socket.SOCK_STREAM))
                if not _port_free(p, k)]
        if busy:
            raise RuntimeError(f"127.0.0.1 port(s) {busy} already in use: is another SITL "
                               "or ground station running?")
        env = dict(os.environ)
        env.update(HOME=str(self.workdir), XDG_CONFIG_HOME=str(self.workdir / ".config"),
                   XDG_DATA_HOME=str(self.workdir / ".local"), RUST_LOG=env.get("RUST_LOG",
                                                                               "info"))
        for name, cmd in self.commands():
            log = self.workdir / f"stack-{name}.log"
            with open(log, "wb") as f:
                f.write(("$ " + " ".join(cmd) + "\n").encode())
                f.flush()
                p = subprocess.Popen(cmd, cwd=self.workdir, env=env, stdout=f,
                                     stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     start_new_session=True)
            self.procs.append((name, p, log))
            time.sleep(0.3)

    def dead(self) -> list[str]:
        return [f"{n} exited with {p.returncode}" for n, p, _ in self.procs
                if p.poll() is not None]

    def wait_ready(self) -> None:
        """HEARTBEAT from 1/1 and a LOCAL_POSITION_NED (the simulator link is up)."""
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        last_err = None
        while time.monotonic() < deadline:
            if self.dead():
                raise RuntimeError(f"stack died during start-up: {self.dead()}\n{self.tails()}")
            try:
                v = sm.Vehicle.connect(GCS_URL, timeout=5.0)
            except sm.MavTimeout as e:
                last_err = e
                continue
            try:
                v.wait("LOCAL_POSITION_NED", max(1.0, deadline - time.monotonic()),
                       what="LOCAL_POSITION_NED (simulator link up)")
                self._wait_armable(v)
                # Two heartbeats' worth: is ours the only vehicle sending to this port?
                v.drain(2.2)
                if len(v.udp_senders()) > 1:
                    raise RuntimeError(
                        f"{sorted(v.udp_senders())} all send to {GCS_URL}: another vehicle "
                        "is running (stop it, or set SLUNG_E2E_PORT_OFFSET to move the "
                        "suite's ports)")
                return
            finally:
                v.close()
        raise RuntimeError(f"stack not ready within {STARTUP_TIMEOUT_S:.0f} s: {last_err}\n"
                           f"{self.tails()}")

    def _wait_armable(self, v) -> None:
        """Until SYS_STATUS reports the pre-arm check passing (what MAVSDK's is_armable and
        QGroundControl's "Ready to fly" read), within READY_SIM_S of simulated time."""
        prearm = sm.mavlink.MAV_SYS_STATUS_PREARM_CHECK
        t0 = v.local_position.time_boot_ms * 1e-3 if v.local_position else 0.0
        wall_end = time.monotonic() + READY_WALL_CAP_S
        while True:
            if self.dead():
                raise RuntimeError(f"stack died while getting ready: {self.dead()}\n"
                                   f"{self.tails()}")
            st = v.recv("SYS_STATUS", 1.0)
            if st is not None and st.onboard_control_sensors_health & prearm:
                return
            sim = v.local_position.time_boot_ms * 1e-3 if v.local_position else 0.0
            if sim - t0 > READY_SIM_S or time.monotonic() > wall_end:
                texts = v.statustext_since(0.0)[-5:] if hasattr(v, "statustext_since") else []
                raise RuntimeError(f"vehicle not ready to arm after {sim - t0:.0f} s simulated "
                                   f"(last texts {texts})\n{self.tails()}")

    def stop(self) -> None:
        for sig, grace in ((signal.SIGINT, 8.0), (signal.SIGTERM, 4.0), (signal.SIGKILL, 4.0)):
            alive = [p for _, p, _ in self.procs if p.poll() is None]
            if not alive:
                break
            for p in alive:
                try:
                    os.killpg(p.pid, sig)  # our child's own session (start_new_session)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + grace
            for p in alive:
                try:
                    p.wait(timeout=max(0.1, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        # The session leader is gone; make sure no child of it lingers (e.g. `mission sitl`
        # killed before it could stop its two binaries).
        for _, p, _ in self.procs:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass

    def tails(self, n: int = 40) -> str:
        out = []
        for name, _, log in self.procs:
            try:
                lines = log.read_text(errors="replace").splitlines()[-n:]
            except OSError:
                lines = ["<no log>"]
            out.append(f"--- {name} ({log}) last {len(lines)} lines ---\n" + "\n".join(lines))
        return "\n".join(out)


_current_stack: Stack | None = None


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    """A freshly started SITL stack for this test module."""
    global _current_stack
    st = Stack(tmp_path_factory.mktemp("sitl"))
    try:
        st.start()
        _current_stack = st
        st.wait_ready()
    except BaseException:
        st.stop()
        _current_stack = None
        raise
    yield st
    st.stop()
    _current_stack = None


@pytest.fixture
def vehicle(stack):
    """A pymavlink connection (udpin 14550, as a ground station) to the running stack."""
    dead = stack.dead()
    if dead:
        pytest.fail(f"the stack is not running: {dead}\n{stack.tails()}")
    v = sm.Vehicle.connect(GCS_URL, timeout=15.0)
    try:
        v.fetch_capabilities()
    except sm.MavTimeout:
        pass  # test_identity checks AUTOPILOT_VERSION itself
    yield v
    v.close()
    if len(v.udp_senders()) > 1:
        pytest.fail(f"{sorted(v.udp_senders())} all sent to {GCS_URL} during the test: "
                    "another vehicle is running (set SLUNG_E2E_PORT_OFFSET to move the suite)")
    dead = stack.dead()
    if dead:
        pytest.fail(f"the stack died during the test: {dead}\n{stack.tails()}")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    if rep.failed and _current_stack is not None:
        rep.sections.append(("SITL stack logs", _current_stack.tails()))


def run_tool(script: str, *args: str, timeout: float) -> subprocess.CompletedProcess:
    """Run ``tools/<script> --connect GCS_URL ARGS`` with this interpreter, bounded by
    ``timeout`` seconds."""
    return subprocess.run([sys.executable, str(TOOLS / script), "--connect", GCS_URL, *args],
                          capture_output=True, text=True, timeout=timeout, cwd=REPO)


@pytest.fixture
def tool():
    """``tool(script, *args, timeout=...)``: run a script of ``tools/``."""
    return run_tool
