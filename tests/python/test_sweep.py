"""`mission sweep` results read by pandas and pyarrow: the same table from results.csv and
results.parquet, the documented column types, and values bit for bit equal to the CSV's.

Needs the `mission` binary (``$SLUNG_BIN_DIR``) and pandas + pyarrow (tools/requirements.txt).
"""

from __future__ import annotations

import struct
import subprocess

import pandas as pd
import pyarrow.parquet as pq

from conftest import require_bin

CAMPAIGN = """
[campaign]
name = "pandas"
scenario = "case1"
controllers = ["adrc", "pbc"]
seeds = 2

[set]
"scenario.duration_s" = 3.0
"metrics.window[0].end_s" = 3.0

[[axis]]
key = "plant.physical.payload_mass_kg"
values = [0.25, 0.75]

[[axis]]
key = "initial.swing_deg"
values = [[0.0, 20.0], [10.0, 20.0]]

[[axis]]
key = "params.ESO_METHOD"
values = [0, 2]
"""


def sweep(tmp_path, campaign_text, *args):
    campaign = tmp_path / "c.toml"
    campaign.write_text(campaign_text)
    out = tmp_path / "out"
    r = subprocess.run(
        [str(require_bin("mission")), "sweep", str(campaign), "--out", str(out), "--no-progress", *args],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return out


def bits(x):
    return struct.pack("<d", x)


def test_csv_and_parquet_are_the_same_table(tmp_path):
    out = sweep(tmp_path, CAMPAIGN, "--jobs", "2")
    csv = pd.read_csv(out / "results.csv")
    par = pd.read_parquet(out / "results.parquet")
    table = pq.read_table(out / "results.parquet")

    # 2 masses x 2 swings x 2 ESO methods x 2 seeds x 2 controllers.
    assert len(csv) == len(par) == table.num_rows == 32
    assert list(csv.columns) == list(par.columns) == table.column_names
    assert list(csv["index"]) == list(range(32))
    assert set(csv["status"]) == {"ok"}
    assert set(csv["controller"]) == {"adrc", "pbc"}

    # Column types: documented in mission/src/sweep/row.rs.
    schema = {f.name: str(f.type) for f in table.schema}
    assert schema["index"] == "int64" and schema["seed"] == "int64"
    assert schema["params.ESO_METHOD"] == "int64"
    assert schema["plant.physical.payload_mass_kg"] == "double"
    assert schema["initial.swing_deg"] == "string"  # an array value, as inline TOML
    assert schema["controller"] == "string" and schema["status"] == "string"
    assert schema["all.swing_peak_deg"] == "double"
    assert table.schema.field("index").nullable is False

    # Same values, float bits included; nulls where the CSV field is empty.
    for col in csv.columns:
        a, b = csv[col], par[col]
        assert a.isna().equals(b.isna()), col
        for x, y in zip(a[a.notna()], b[b.notna()]):
            if isinstance(x, float):
                assert bits(x) == bits(y), (col, x, y)
            else:
                assert x == y, (col, x, y)
    # ADRC-only fields are null for PBC; sensing not chosen: the scenario's (ideal).
    pbc = par[par["controller"] == "pbc"]
    assert pbc["all.td_z_final"].isna().all()
    assert (par["sensing"] == "ideal").all()
    assert (par["initial.swing_deg"].unique() == ["[0.0, 20.0]", "[10.0, 20.0]"]).all()


def test_failed_rows_keep_their_error_text(tmp_path):
    # A random cable length ~ N(0.1, 0.5^2): the plant refuses the negative draws.
    text = CAMPAIGN.replace("seeds = 2", "seeds = 1\nsamples = 8") + (
        '\n[[axis]]\nkey = "plant.physical.cable_length_m"\ndistribution = "normal"\n'
        "mean = 0.1\nstd = 0.5\n"
    )
    out = sweep(tmp_path, text, "--jobs", "2")
    par = pd.read_parquet(out / "results.parquet")
    csv = pd.read_csv(out / "results.csv")
    err = par[par["status"] == "error"]
    assert len(err) > 0 and len(par[par["status"] == "ok"]) > 0
    assert err["error"].str.contains("cable_length_m").all()
    assert err["all.swing_peak_deg"].isna().all()
    assert list(csv["error"].fillna("")) == list(par["error"].fillna(""))
