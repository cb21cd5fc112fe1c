#!/usr/bin/env python3
"""Soak test of the SITL stack: hours of traffic at full lockstep speed, RSS over time.

Starts ``autopilot`` and, once the flyer has quieted the telemetry streams, ``sim_bridge
--speed 0`` (lockstep, as fast as the two processes go) on their own ports
(``--port-offset``), in a temporary data directory, then runs several ground-station clients
at once until ``--duration`` (wall seconds) is over:

- **flyer** (UDP, the GCS port): uploads a square mission, arms, flies it in MISSION mode
  until it lands and disarms, again and again (every wait is bounded: a stall is an error);
- **missions** (UDP, the offboard port): downloads the stored mission again and again and
  checks it is the flyer's;
- **params** (TCP): sets a parameter to alternating values and reads it back, and fetches
  the whole list now and then;
- **streams** (TCP, a second connection): changes message intervals
  (SET_MESSAGE_INTERVAL) and requests messages.

Every ``--sample-s`` seconds it records both processes' resident memory (VmRSS) and the
clients' progress; at the end it prints the RSS start/end/max per process, the counts of
what the clients did, and every error (a client exception or timeout, a process that died,
a panic or ERROR line in a log). Exit status 0 only with no error and no
process dead. The GCS-loss failsafe is disabled (FS_GCS_ACTION 0): at full lockstep speed
the simulated clock runs 50-250x wall time while the clients' 1 Hz heartbeats are wall-clock.

    tools/soak.sh --duration 3600            # the hour
    tools/soak.sh --duration 60              # the shortened run of the test suite
"""

from __future__ import annotations

import argparse
import csv
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools"))
import slung_mav as sm  # noqa: E402

mavlink = sm.mavlink
HOME_LAT_E7, HOME_LON_E7 = 473977420, 85455940


def udp_drops(ports) -> dict:
    """Datagrams the kernel dropped at our UDP client sockets (full receive buffer), per
    local port, from /proc/net/udp (Linux; empty elsewhere). A client that cannot read
    what the vehicle sends loses replies among the telemetry: this tells such a timeout
    from a vehicle that did not answer."""
    out = {}
    try:
        for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
            f = line.split()
            port = int(f[1].split(":")[1], 16)
            if port in ports:
                out[port] = out.get(port, 0) + int(f[-1])
    except (OSError, ValueError, IndexError):
        pass
    return out


def rss_kib(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        pass
    return -1


class Soak:
    def __init__(self, args):
        self.args = args
        self.t0 = time.monotonic()
        self.stop = threading.Event()
        self.quiet = threading.Event()
        self.errors: list[str] = []
        self.counts: dict[str, int] = {}
        self.lock = threading.Lock()
        off = args.port_offset
        self.sim_port, self.gcs_port, self.off_port, self.tcp_port = (
            4560 + off, 14550 + off, 14540 + off, 5760 + off)
        self.procs: list[tuple[str, subprocess.Popen, Path]] = []
        self.mission = sm.square_mission(HOME_LAT_E7, HOME_LON_E7, side_m=4.0, alt_m=2.5)

    def count(self, what: str, n: int = 1) -> None:
        with self.lock:
            self.counts[what] = self.counts.get(what, 0) + n

    def error(self, what: str) -> None:
        el = time.monotonic() - self.t0
        with self.lock:
            self.errors.append(f"t={el:7.1f} s {what}")
        print(f"ERROR t={el:.1f} s {what}", flush=True)

    # ------------------------------------------------------------------ processes
    def start(self, work: Path) -> None:
        bins = Path(os.environ.get("SLUNG_BIN_DIR", REPO / "target" / "ci"))
        sim = [str(bins / "sim_bridge"), "--speed", "0", "--on-ground",
               "--bind", f"127.0.0.1:{self.sim_port}"]
        ap = [str(bins / "autopilot"), "--sim", f"127.0.0.1:{self.sim_port}",
              "--gcs-udp", f"127.0.0.1:{self.gcs_port},127.0.0.1:{self.off_port}",
              "--tcp", f"127.0.0.1:{self.tcp_port}", "--data-dir", str(work / "data"),
              "--param", "FS_GCS_ACTION=0"]
        self.env = dict(os.environ, RUST_LOG=os.environ.get("RUST_LOG", "info"), HOME=str(work))
        self.sim_cmd = sim
        self.spawn(work, "autopilot", ap)

    def spawn(self, work: Path, name: str, cmd: list[str]) -> None:
        log = work / f"{name}.log"
        f = open(log, "wb")
        p = subprocess.Popen(cmd, cwd=work, env=self.env, stdout=f, stderr=subprocess.STDOUT,
                             stdin=subprocess.DEVNULL, start_new_session=True)
        self.procs.append((name, p, log))
        time.sleep(0.3)

    def start_simulator(self, work: Path) -> None:
        """The simulator starts once the flyer has quieted the streams: until its first
        frame the vehicle's clock is the wall clock (1 Hz heartbeats), after it the lockstep
        races at 50-250x and default-rate telemetry would bury the quieting commands' ACKs
        in the clients' receive buffers (the soak once began with three such timeouts)."""
        if not self.quiet.wait(60.0):
            self.error("the flyer did not quiet the streams within 60 s")
        self.spawn(work, "sim_bridge", self.sim_cmd)

    def stop_all(self) -> None:
        for sig, grace in ((signal.SIGINT, 8.0), (signal.SIGKILL, 4.0)):
            alive = [p for _, p, _ in self.procs if p.poll() is None]
            for p in alive:
                try:
                    os.killpg(p.pid, sig)
                except ProcessLookupError:
                    pass
            for p in alive:
                try:
                    p.wait(timeout=grace)
                except subprocess.TimeoutExpired:
                    pass

    # ------------------------------------------------------------------ clients
    def client(self, name, url, body) -> None:
        """Run ``body`` until the end; an error is recorded, and the client reconnects and
        goes on (so an hour measures how often things fail, not just the first failure)."""
        first = True
        while not self.stop.is_set():
            v = None
            try:
                v = sm.Vehicle.connect(url, timeout=45.0)
                if name == "flyer" and first:
                    self.quiet_streams(v)
                    self.quiet.set()
                first = False
                self.quiet.wait(60.0)
                while not self.stop.is_set():
                    body(v)
            except Exception as e:  # noqa: BLE001 - every client failure is a soak error
                if not self.stop.is_set():
                    self.error(f"{name}: {type(e).__name__}: {e}")
                    self.stop.wait(1.0)
            finally:
                if v is not None:
                    v.close()

    def upload_burst(self, v: sm.Vehicle) -> int:
        """MISSION_COUNT and every item at once, then wait for the MISSION_ACK: the vehicle
        takes them in order from its socket (the items it requests are already there), so
        the upload does not depend on our answer time."""
        v.conn.mav.mission_count_send(1, 1, len(self.mission), 0)
        for seq, it in enumerate(self.mission):
            it.send(v.conn, seq, 0)
        ack = v.recv("MISSION_ACK", 10.0)
        if ack is None:
            raise sm.MavTimeout("no MISSION_ACK for a burst upload")
        return ack.type

    # Stream rates are the vehicle's (every link gets them). At 1 Hz of simulated time:
    # SYS_STATUS, HOME_POSITION, ATTITUDE (the streams client varies it), LOCAL_POSITION_NED,
    # GLOBAL_POSITION_INT, VFR_HUD, BATTERY_STATUS, SYSTEM_TIME, MISSION_CURRENT,
    # ESTIMATOR_STATUS; off: the bulk ones (ATTITUDE_QUATERNION, GPS_RAW_INT,
    # SERVO_OUTPUT_RAW, NAMED_VALUE_FLOAT — 14 frames per sample —, DEBUG_VECT,
    # POSITION_TARGET_LOCAL_NED, ATTITUDE_TARGET). HEARTBEAT and EXTENDED_SYS_STATE (what
    # the flyer reads) keep their 1 Hz.
    QUIET = (1, 242, 30, 32, 33, 74, 147, 2, 42, 230)
    OFF = (31, 24, 36, 251, 250, 85, 83)

    def quiet_streams(self, v: sm.Vehicle) -> None:
        """Few streams, at 1 Hz of simulated time: at full lockstep speed (50-250x) the
        default ~100 messages per simulated second, one datagram each, would be 5 000-25 000
        per wall second to every client, more than Python clients read. Measured before
        (ATTITUDE_TARGET, POSITION_TARGET_LOCAL_NED and NAMED_VALUE_FLOAT left on, the
        streams client raising ATTITUDE to 50 Hz): the clients' kernel receive buffers
        overflowed (1 300 and 48 000 datagrams dropped in 90 s) and now and then a
        MISSION_ACK or PARAM_VALUE among them was lost — the soak's client timeouts, not
        the vehicle's."""
        for mid, interval in [(m, 1e6) for m in self.QUIET] + [(m, -1.0) for m in self.OFF]:
            ack = v.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, [mid, interval])
            v.require_accepted(ack, f"SET_MESSAGE_INTERVAL {mid}")

    def fly_once(self, v: sm.Vehicle) -> None:
        # The mission protocol's item timeouts run on the simulated clock (MIS_RETRY_T 0.25 s,
        # a few ms of wall clock at full lockstep speed), so an upload may be cancelled
        # (OPERATION_CANCELLED) before a busy client answers: retried, and counted.
        for attempt in range(20):
            ack = self.upload_burst(v)
            if ack == mavlink.MAV_MISSION_ACCEPTED:
                break
            if ack != mavlink.MAV_MISSION_OPERATION_CANCELLED:
                raise sm.MavError(f"upload refused: MISSION_ACK {ack}")
            self.count("upload retries (sim-clock timeout)")
        else:
            raise sm.MavError("upload cancelled 20 times in a row")
        self.count("missions uploaded")
        v.wait_until(lambda: v.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND
                     and not v.armed, 60.0, "on the ground, disarmed")
        v.arm(timeout=30.0)
        v.set_mode("MISSION")
        self.count("flights started")
        v.wait_landed_disarmed(timeout=300.0)
        self.count("flights completed")

    def missions_once(self, v: sm.Vehicle) -> None:
        items = v.mission_download(timeout=30.0)
        self.count("missions downloaded")
        if items and (len(items) != len(self.mission)
                      or not all(a.same_as(b) for a, b in zip(items, self.mission))):
            raise sm.MavError(f"downloaded mission differs from the uploaded one: {items}")
        v.drain(0.2)

    def params_once(self, v: sm.Vehicle, state: dict) -> None:
        state["i"] = state.get("i", 0) + 1
        value = 20.0 if state["i"] % 2 else 30.0
        # PARAM_SET (REAL32), then the echo carrying the new value (an older PARAM_VALUE,
        # e.g. a late answer to a read, may come first and is skipped).
        for _ in range(3):
            v.conn.mav.param_set_send(1, 1, b"FS_GCS_DELAY", value, mavlink.MAV_PARAM_TYPE_REAL32)
            echo = v.recv("PARAM_VALUE", 3.0, cond=lambda m: m.param_id == "FS_GCS_DELAY"
                          and abs(m.param_value - value) < 1e-4)
            if echo is not None:
                break
            self.count("param set retries")
        else:
            raise sm.MavError(f"no PARAM_VALUE echo of FS_GCS_DELAY = {value}")
        v.conn.mav.param_request_read_send(1, 1, b"FS_GCS_DELAY", -1)
        back = v.recv("PARAM_VALUE", 3.0, cond=lambda m: m.param_id == "FS_GCS_DELAY")
        if back is None or abs(back.param_value - value) > 1e-4:
            raise sm.MavError(f"FS_GCS_DELAY read back {back and back.param_value}, set {value}")
        self.count("param sets")
        if state["i"] % 50 == 0:
            res = v.param_fetch_all(timeout=60.0)
            if len(res.by_index) != res.count:
                raise sm.MavError(f"param list incomplete: {len(res.by_index)} of {res.count}")
            self.count("param lists")

    def streams_once(self, v: sm.Vehicle, state: dict) -> None:
        state["i"] = state.get("i", 0) + 1
        # Rates of simulated time, and the vehicle's for every link: at 50-250x real time
        # even 2 Hz is 100-500 ATTITUDE per wall second to each client.
        hz = (0.5, 1.0, 2.0)[state["i"] % 3]
        ack = v.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                             [mavlink.MAVLINK_MSG_ID_ATTITUDE, 1e6 / hz])
        v.require_accepted(ack, "SET_MESSAGE_INTERVAL")
        v.request_message(mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        self.count("stream commands")
        v.drain(0.5)

    # ------------------------------------------------------------------ run
    def run(self) -> int:
        a = self.args
        work = Path(tempfile.mkdtemp(prefix="slung-soak-"))
        (work / "data").mkdir()
        out_csv = Path(a.csv) if a.csv else work / "rss.csv"
        print(f"soak: {a.duration:.0f} s, work dir {work}, RSS samples in {out_csv}", flush=True)
        self.start(work)
        udp_ports = (self.gcs_port, self.off_port)
        drops0 = udp_drops(udp_ports)
        pstate, sstate = {}, {}
        tcp = f"tcp:127.0.0.1:{self.tcp_port}"
        clients = [
            ("flyer", f"udpin:127.0.0.1:{self.gcs_port}", self.fly_once),
            ("missions", f"udpin:127.0.0.1:{self.off_port}", self.missions_once),
            ("params", tcp, lambda v: self.params_once(v, pstate)),
            ("streams", tcp, lambda v: self.streams_once(v, sstate)),
        ]
        threads = [threading.Thread(target=self.client, args=c, daemon=True) for c in clients]
        for t in threads:
            t.start()
        self.start_simulator(work)
        t0 = self.t0 = time.monotonic()
        samples = []
        with open(out_csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t_s"] + [f"{n}_rss_kib" for n, _, _ in self.procs] + ["counts"])
            while True:
                el = time.monotonic() - t0
                row = [round(el, 1)] + [rss_kib(p.pid) for _, p, _ in self.procs]
                with self.lock:
                    row.append(";".join(f"{k}={v}" for k, v in sorted(self.counts.items())))
                w.writerow(row)
                f.flush()
                samples.append(row)
                for n, p, _ in self.procs:
                    if p.poll() is not None:
                        self.error(f"{n} exited with {p.returncode}")
                if el >= a.duration or any(p.poll() is not None for _, p, _ in self.procs):
                    break
                if int(el) // 300 != int(el + a.sample_s) // 300:
                    print(f"  t={el:6.0f} s rss_kib={row[1:-1]} {row[-1]}", flush=True)
                self.stop.wait(min(a.sample_s, max(0.1, a.duration - el)))
        drops = udp_drops(udp_ports)
        self.stop.set()
        for t in threads:
            t.join(timeout=30)
        self.stop_all()
        for n, _, log in self.procs:
            text = log.read_text(errors="replace")
            for line in text.splitlines():
                if "panicked" in line or " ERROR " in line:
                    self.error(f"{n} log: {line.strip()}")
        print("\n== soak summary")
        print(f"duration {time.monotonic() - t0:.0f} s, {len(samples)} RSS samples ({out_csv})")
        for i, (n, _, _) in enumerate(self.procs):
            col = [s[1 + i] for s in samples if s[1 + i] > 0]
            if col:
                print(f"{n:<11} RSS start {col[0] / 1024:7.1f} MiB  end {col[-1] / 1024:7.1f} MiB"
                      f"  max {max(col) / 1024:7.1f} MiB")
        for k, v in sorted(self.counts.items()):
            print(f"{k:<20} {v}")
        for port, name in ((self.gcs_port, "flyer"), (self.off_port, "missions")):
            if port in drops:
                print(f"kernel drops at the {name} client (udp {port}): "
                      f"{drops[port] - drops0.get(port, 0)}")
        print(f"errors: {len(self.errors)}")
        for e in self.errors[:100]:
            print(f"  {e}")
        if len(self.errors) > 100:
            print(f"  ... and {len(self.errors) - 100} more")
        need = {"flights completed": a.min_flights, "param sets": 1, "missions downloaded": 1}
        short = [k for k, n in need.items() if self.counts.get(k, 0) < n]
        if short:
            print(f"too little traffic: {short}")
        return 0 if not self.errors and not short else 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=3600.0, help="wall seconds")
    ap.add_argument("--sample-s", type=float, default=10.0, help="RSS sample period, s")
    ap.add_argument("--port-offset", type=int, default=int(os.environ.get(
        "SLUNG_E2E_PORT_OFFSET", "0")), help="moves ports 4560/14550/14540/5760 by N")
    ap.add_argument("--csv", default="", help="where to write the RSS samples")
    ap.add_argument("--min-flights", type=int, default=1, help="flights that must complete")
    return Soak(ap.parse_args()).run()


if __name__ == "__main__":
    sys.exit(main())
