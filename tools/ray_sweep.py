#!/usr/bin/env python3
"""Run a slung-sitl campaign on a Ray cluster: the same rows, bit for bit, as `mission sweep`.

    tools/ray_sweep.py CAMPAIGN [--address ADDR] [--out DIR] [--shard i/n] [--resume]
                       [--batch N] [--max-in-flight N] [--no-progress]

(also started by `mission sweep CAMPAIGN --ray ADDR`). The campaign is read and validated
here, on the driver, by the `pyslung` module (slung-sitl's Rust code, built with maturin);
its texts travel to the workers once (`ray.put`), and each Ray task (`num_cpus=1`) runs a
batch of run numbers with `pyslung.run_points_csv`, which releases the GIL and returns the
exact `results.csv` records the local sweep writes. The driver keeps at most
`--max-in-flight` tasks submitted (backpressure with `ray.wait`), appends each finished
batch's rows to DIR/results.csv at once (a killed driver loses no row written; `--resume`
continues), and at the end writes results.parquet and summary.html with the same Rust
code as `mission sweep` (`pyslung.Results`). A task that fails (its worker died, its node
left) after Ray's retries gives rows with status `error` and the reason; it never stops
the sweep.

Every node needs the same `pyslung` wheel (and Python, and Ray) installed: see the
README's Ray section. Plan scenarios read their plan file from the same path on every
node.

Exit codes: 0 every run has its row; 2 a bad campaign, command line or output directory;
1 anything else (Ray not reachable, pyslung missing); 130 interrupted (rows kept: --resume).
"""

import argparse
import json
import math
import os
import sys
import time


def parse_shard(text):
    try:
        i, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--shard wants i/n with 0 <= i < n, got {text!r}")
    if n < 1 or not 0 <= i < n:
        raise argparse.ArgumentTypeError(f"--shard wants i/n with 0 <= i < n, got {text!r}")
    return i, n


def parse_args(argv):
    p = argparse.ArgumentParser(
        description="Run a slung-sitl campaign on a Ray cluster (same results as `mission sweep`)."
    )
    p.add_argument("campaign", help="campaign file (TOML; see mission/sweeps/README.md)")
    p.add_argument(
        "--address",
        default=os.environ.get("RAY_ADDRESS", "auto"),
        help="Ray cluster address, e.g. 10.0.0.5:6379 (default $RAY_ADDRESS, else auto)",
    )
    p.add_argument("--out", help="output directory (default out/sweep-<name>)")
    p.add_argument("--shard", type=parse_shard, default=(0, 1), help="run shard i of n only")
    p.add_argument("--resume", action="store_true", help="continue the sweep in --out")
    p.add_argument("--batch", type=int, default=0, help="runs per Ray task (default: automatic)")
    p.add_argument(
        "--max-in-flight",
        type=int,
        default=0,
        help="tasks submitted at once (default: 2 per cluster CPU)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress line")
    return p.parse_args(argv)


def run_batch(job, indices):
    """A Ray task: the rows (CSV records) of `indices`, in order."""
    import pyslung

    return pyslung.run_points_csv(job, indices)


def default_out(name, shard):
    i, n = shard
    if n > 1:
        return os.path.join("out", f"sweep-{name}-shard{i}of{n}")
    return os.path.join("out", f"sweep-{name}")


def main(argv=None):
    args = parse_args(argv)
    try:
        import pyslung
    except ImportError as e:
        print(
            f"error: the pyslung module is not installed ({e}): build and install its wheel "
            "(see the README's Ray section)",
            file=sys.stderr,
        )
        return 1
    try:
        job = pyslung.load_campaign(args.campaign)
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    info = json.loads(pyslung.campaign_info(job))
    out = args.out or default_out(info["name"], args.shard)
    try:
        import ray
    except ImportError as e:
        print(f"error: ray is not installed ({e})", file=sys.stderr)
        return 1
    try:
        ray.init(address=args.address, log_to_driver=True, logging_level="warning")
    except Exception as e:  # noqa: BLE001 - any failure to connect is reported the same way
        print(f"error: cannot connect to the Ray cluster at {args.address}: {e}", file=sys.stderr)
        return 1
    # The results directory once the cluster is reached: a failed connection writes nothing.
    try:
        results = pyslung.Results(out, job, args.shard[0], args.shard[1], args.resume)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    if args.resume:
        rows, dropped = results.resumed()
        print(
            f"resuming {out}: {rows} of {results.shard_runs()} rows already written"
            + (" (a last line cut short was dropped: that run runs again)" if dropped else "")
        )
    pending = results.pending()
    cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
    # Tasks of ~4 per CPU over the sweep: long enough to amortise Ray's per-task cost,
    # short enough to balance the load and to lose little when a worker dies.
    batch = args.batch or max(1, min(32, math.ceil(len(pending) / (4 * cpus))))
    max_in_flight = args.max_in_flight or 2 * cpus
    print(
        f"sweep {info['name']}: {len(pending)} runs to go of {results.shard_runs()} on Ray at "
        f"{args.address} ({cpus} CPUs, {batch} runs per task, <= {max_in_flight} tasks in "
        f"flight) -> {out}",
        flush=True,
    )

    task = ray.remote(num_cpus=1, max_retries=3)(run_batch)
    job_ref = ray.put(job)
    batches = [pending[k : k + batch] for k in range(0, len(pending), batch)]
    in_flight = {}
    done = 0
    show = not args.no_progress and sys.stderr.isatty()
    t0 = time.monotonic()

    def collect(ready):
        nonlocal done
        for ref in ready:
            indices = in_flight.pop(ref)
            try:
                lines = ray.get(ref)
            except Exception as e:  # noqa: BLE001 - a lost task becomes error rows
                reason = f"Ray task failed after retries: {type(e).__name__}: {e}"
                lines = pyslung.lost_rows_csv(job, indices, reason)
            results.append(lines)
            done += len(lines)
        if show:
            el = time.monotonic() - t0
            rate = done / el * 60 if el > 0 else 0.0
            eta = (len(pending) - done) / (done / el) if done and el > 0 else float("nan")
            sys.stderr.write(
                f"\r{done}/{len(pending)} runs · {rate:.0f} runs/min · ETA {eta:.0f} s   "
            )
            sys.stderr.flush()

    interrupted = False
    try:
        for b in batches:
            while len(in_flight) >= max_in_flight:
                ready, _ = ray.wait(list(in_flight), num_returns=1)
                collect(ready)
            in_flight[task.remote(job_ref, b)] = b
        while in_flight:
            ready, _ = ray.wait(list(in_flight), num_returns=1)
            collect(ready)
    except KeyboardInterrupt:
        interrupted = True
        for ref in in_flight:
            ray.cancel(ref, force=True)
    wall = time.monotonic() - t0
    if show:
        sys.stderr.write("\n")
    f = json.loads(results.finish())
    statuses = ", ".join(f"{s} {n}" for s, n in f["statuses"])
    rate = done / wall * 60 if wall > 0 else 0.0
    print(
        f"{f['rows']} of {f['expected']} rows ({statuses}); {done} runs in {wall:.2f} s: "
        f"{rate:.0f} runs/min"
    )
    print(
        "wrote "
        + ", ".join(
            os.path.join(out, n) for n in ("results.csv", "results.parquet", "summary.html")
        )
    )
    ray.shutdown()
    if interrupted:
        print(f"interrupted: continue with --resume --out {out}", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
