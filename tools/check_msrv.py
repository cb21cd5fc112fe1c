#!/usr/bin/env python3
"""Checks that the workspace's `rust-version` (Cargo.toml) is no lower than the
`rust-version` any dependency in Cargo.lock declares, on the platforms the README names
(Linux and macOS, x86_64 and aarch64).

A dependency that needs a newer compiler than we claim makes `rust-version` a lie: a user
with the claimed toolchain gets a build error deep in a dependency. Our own code is held to
the same version by clippy's `incompatible_msrv` lint, which reads `rust-version`.

Usage: python3 tools/check_msrv.py   (exit 1 and the offending crates when too low)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PLATFORMS = ("x86_64-unknown-linux-gnu", "aarch64-unknown-linux-gnu",
             "x86_64-apple-darwin", "aarch64-apple-darwin")


def version(text: str) -> tuple[int, ...]:
    """`1.85` and `1.85.0` compare equal."""
    parts = [int(x) for x in text.split(".")]
    return tuple(parts + [0] * (3 - len(parts)))


def needs(platform: str) -> list[tuple[tuple[int, ...], str]]:
    cargo = os.environ.get("CARGO", "cargo")
    out = subprocess.run([cargo, "metadata", "--format-version", "1", "--locked",
                          "--filter-platform", platform], cwd=REPO, check=True,
                         capture_output=True, text=True).stdout
    meta = json.loads(out)
    in_graph = {n["id"] for n in meta["resolve"]["nodes"]}
    ours = set(meta["workspace_members"])
    return [(version(p["rust_version"]), f"{p['name']} {p['version']}")
            for p in meta["packages"]
            if p["id"] in in_graph and p["id"] not in ours and p.get("rust_version")]


def main() -> int:
    claimed_text = None
    section = None
    for line in (REPO / "Cargo.toml").read_text().splitlines():
        s = line.strip()
        if s.startswith("["):
            section = s
        elif section == "[workspace.package]" and s.startswith("rust-version"):
            claimed_text = s.split("=", 1)[1].strip().strip('"')
    if claimed_text is None:
        print("Cargo.toml: no rust-version in [workspace.package]", file=sys.stderr)
        return 1
    claimed = version(claimed_text)
    worst: dict[str, tuple[int, ...]] = {}
    for platform in PLATFORMS:
        for v, name in needs(platform):
            if v > claimed:
                worst[name] = v
    if worst:
        for name, v in sorted(worst.items(), key=lambda kv: kv[1], reverse=True):
            print(f"{name} needs Rust {'.'.join(map(str, v))} > rust-version {claimed_text}",
                  file=sys.stderr)
        return 1
    top = max((v for p in PLATFORMS for v, _ in needs(p)), default=(0, 0, 0))
    print(f"rust-version {claimed_text} covers every dependency (highest declared: "
          f"{'.'.join(map(str, top))})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
