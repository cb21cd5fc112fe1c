"""The Ray path of `mission sweep`: the pyslung module and a local Ray head on 127.0.0.1.

- pyslung gives the same row as `mission sweep` and releases the GIL during a run;
- `mission sweep CAMPAIGN --ray ADDRESS` (tools/ray_sweep.py) on a Ray head started here
  writes results.csv, results.parquet and summary.html byte for byte equal to a local
  `mission sweep --jobs 2` of the same campaign.

The head is started by the test itself (`ray start --head --block`, in its own session
and temporary directory, on ports picked free, dashboard off, usage stats off) and stopped
after: SIGTERM to its process group, then SIGKILL, and any process left that runs from its
temporary directory is killed by pid. Needs ray and the pyslung wheel in this Python
(tools/test.sh builds the wheel with maturin and installs it).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

from conftest import REPO, require_bin

try:
    import pyslung
except ImportError as e:  # pragma: no cover - the message is the point
    pytest.fail(
        f"pyslung is not installed in {sys.executable} ({e}): build it with "
        "`maturin build --profile ci -m pyslung/Cargo.toml` and pip-install the wheel "
        "(tools/test.sh does)",
        pytrace=False,
    )

CAMPAIGN = """
[campaign]
name = "ray"
scenario = "case1"
seed = 5
controllers = ["adrc", "pbc"]
seeds = 2
samples = 2

[set]
"scenario.duration_s" = 4.0
"metrics.window[0].end_s" = 4.0

[[axis]]
key = "plant.physical.payload_mass_kg"
values = [0.3, 0.9]

[[axis]]
key = "initial.swing_deg[1]"
values = [10.0, 30.0]

[[axis]]
key = "plant.physical.cable_length_m"
distribution = "loguniform"
low = 0.5
high = 1.2
"""

#: Wall-clock budget for a Ray head to come up on a loaded 2-core machine.
RAY_START_TIMEOUT_S = 240.0


def free_ports(n):
    socks, ports = [], []
    for _ in range(n):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        socks.append(s)
        ports.append(s.getsockname()[1])
    for s in socks:
        s.close()
    return ports


def ray_exe():
    return str(Path(sys.executable).with_name("ray"))


def our_leftovers(temp_dir):
    """Pids of processes whose command line names our Ray temporary directory."""
    pids = []
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            cmd = (p / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if temp_dir in cmd:
            pids.append(int(p.name))
    return pids


@pytest.fixture(scope="module")
def ray_head():
    temp_dir = tempfile.mkdtemp(prefix="rsw", dir="/tmp")  # short: Ray's socket paths
    gcs, nm, om, agent, agent_grpc, rtenv, metrics, wmin = free_ports(8)
    log = open(Path(temp_dir) / "head.log", "w")
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
    cmd = [
        ray_exe(), "start", "--head", "--block", "--disable-usage-stats",
        "--node-ip-address", "127.0.0.1", "--port", str(gcs),
        "--node-manager-port", str(nm), "--object-manager-port", str(om),
        "--dashboard-agent-listen-port", str(agent), "--dashboard-agent-grpc-port",
        str(agent_grpc), "--runtime-env-agent-port", str(rtenv), "--metrics-export-port",
        str(metrics), "--min-worker-port", str(wmin), "--max-worker-port", str(wmin + 40),
        "--include-dashboard", "false", "--num-cpus", "2",
        "--object-store-memory", str(200 * 1024 * 1024), "--temp-dir", temp_dir,
    ]
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env,
                            start_new_session=True)
    address = f"127.0.0.1:{gcs}"
    try:
        deadline = time.monotonic() + RAY_START_TIMEOUT_S
        while "Ray runtime started" not in (Path(temp_dir) / "head.log").read_text():
            if proc.poll() is not None:
                pytest.fail("ray start exited:\n" + (Path(temp_dir) / "head.log").read_text())
            if time.monotonic() > deadline:
                pytest.fail("ray start did not come up:\n"
                            + (Path(temp_dir) / "head.log").read_text())
            time.sleep(0.5)
        yield address
    finally:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            pass
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait(timeout=30)
        for pid in our_leftovers(temp_dir):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        log.close()
        left = our_leftovers(temp_dir)
        shutil.rmtree(temp_dir, ignore_errors=True)
        assert not left, f"Ray processes left running: {left}"


@pytest.fixture
def campaign(tmp_path):
    p = tmp_path / "ray.toml"
    p.write_text(CAMPAIGN)
    return p


def mission(*args, env=None, timeout=900):
    r = subprocess.run([str(require_bin("mission")), "sweep", *map(str, args), "--no-progress"],
                       capture_output=True, text=True, timeout=timeout, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    return r


def test_pyslung_rows_equal_mission_sweep_rows(tmp_path, campaign):
    mission(campaign, "--jobs", "1", "--out", tmp_path / "local")
    lines = (tmp_path / "local" / "results.csv").read_text().splitlines()
    job = pyslung.load_campaign(str(campaign))
    info = json.loads(pyslung.campaign_info(job))
    assert info["total"] == 32 and lines[0] == info["header"]
    assert pyslung.run_points_csv(job, [0, 7, 31]) == [lines[1], lines[8], lines[32]]
    row = json.loads(pyslung.run_point(job, 7))
    assert row["index"] == 7 and row["status"] == "ok" and row["controller"] == "pbc"
    with pytest.raises(ValueError, match="does not exist"):
        pyslung.run_point(job, 32)
    bad = tmp_path / "bad.toml"
    bad.write_text(CAMPAIGN.replace("payload_mass_kg", "payload_mas_kg"))
    with pytest.raises(ValueError, match="payload_mas_kg"):
        pyslung.load_campaign(str(bad))


def test_pyslung_releases_the_gil_during_a_run(tmp_path):
    # A 60 s case-1 run; a pure-Python thread counts while it runs. With the GIL held for
    # the whole call the counter could not move between the two reads.
    p = tmp_path / "one.toml"
    p.write_text('[campaign]\nname = "one"\nscenario = "case1"\n')
    job = pyslung.load_campaign(str(p))
    count = [0]
    stop = threading.Event()

    def counter():
        while not stop.is_set():
            count[0] += 1

    t = threading.Thread(target=counter)
    t.start()
    time.sleep(0.05)
    before = count[0]
    row = json.loads(pyslung.run_point(job, 0))
    during = count[0] - before
    stop.set()
    t.join()
    assert row["status"] == "ok"
    assert during > 1000, f"the counting thread advanced {during} times during the run"


def test_ray_sweep_writes_the_local_sweeps_bytes(tmp_path, campaign, ray_head):
    mission(campaign, "--jobs", "2", "--out", tmp_path / "local")
    env = dict(os.environ, SLUNG_PYTHON=sys.executable, SLUNG_TOOLS_DIR=str(REPO / "tools"),
               RAY_USAGE_STATS_ENABLED="0")
    r = mission(campaign, "--ray", ray_head, "--out", tmp_path / "ray", env=env)
    assert "32 of 32 rows" in r.stdout, r.stdout + r.stderr
    for f in ("results.csv", "results.parquet", "summary.html"):
        a = (tmp_path / "local" / f).read_bytes()
        b = (tmp_path / "ray" / f).read_bytes()
        assert a == b, f"{f} differs between the local and the Ray sweep"
    # The driver itself, resuming a finished directory: nothing to run, nothing changed.
    r = subprocess.run([sys.executable, str(REPO / "tools" / "ray_sweep.py"), str(campaign),
                        "--address", ray_head, "--out", str(tmp_path / "ray"), "--resume",
                        "--no-progress"], capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 runs to go" in r.stdout
    assert (tmp_path / "ray" / "results.csv").read_bytes() == \
        (tmp_path / "local" / "results.csv").read_bytes()
