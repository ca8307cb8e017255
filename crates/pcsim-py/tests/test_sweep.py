"""Sweeps on an executor: the DataFrame is the CLI's results.csv, bit for bit, on a Dask
cluster of two workers and on the default process pool."""

import math
import struct

import pytest

import pcsim
from conftest import cli, read_csv

SPEC = """controllers = ["none", "pid", "fuzzy-pid"]
modes = ["sensor", "both"]
delays_ms = [0, 10]
set = ["catenary.spans=12", "train.start_m=17", "stats.skip_start_spans=4", "stats.skip_end_spans=2"]
"""
TEXT = {"controller", "delay_mode", "verdict", "reason"}


@pytest.fixture(scope="module")
def cli_results(pcsim_bin, tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    (d / "spec.toml").write_text(SPEC)
    r = cli(pcsim_bin, "sweep", "--spec", str(d / "spec.toml"), "--set", "control.gain_scale=0.3", "--out", str(d / "out"))
    assert r.returncode == 0, r.stderr
    return read_csv(d / "out" / "results.csv")


def same_as_csv(df, header, rows):
    assert list(df.columns) == header == pcsim.RESULTS_COLUMNS
    assert len(df) == len(rows)
    for i, row in enumerate(rows):
        for j, name in enumerate(header):
            v = df.iloc[i, j]
            if name in TEXT:
                assert v == row[j], (i, name)
            elif name == "case":
                assert int(v) == int(row[j])
            elif name == "stable":
                assert bool(v) == (row[j] == "true")
            else:
                x = float(row[j]) if row[j] else math.nan
                if math.isnan(x):
                    assert math.isnan(v), (i, name)
                elif x == 0.0:  # the CSV writes ±0 as 0
                    assert v == 0.0, (i, name)
                else:
                    assert struct.pack("<d", v) == struct.pack("<d", x), (i, name, v, x)


def test_dask_local_cluster_gives_results_csv_bit_for_bit(cli_results):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            df = pcsim.sweep(SPEC, client.get_executor(), overrides={"control.gain_scale": 0.3})
    same_as_csv(df, *cli_results)
    assert (df["verdict"] == "ok").any() and df.loc[0, "change_pct"] == 0.0


def test_default_process_pool_gives_the_same(cli_results):
    df = pcsim.sweep(SPEC, overrides={"control.gain_scale": 0.3})
    same_as_csv(df, *cli_results)


def test_bad_specs_name_the_field():
    with pytest.raises(pcsim.ScenarioError) as e:
        pcsim.sweep({"delays_ms": [0, 2000]})
    assert e.value.field == "delays_ms[1]"
    with pytest.raises(pcsim.ScenarioError, match="controllers"):
        pcsim.sweep({"controllers": ["pid", "pid"]})
    with pytest.raises(pcsim.ScenarioError, match="cases"):
        pcsim.sweep(SPEC, cases=[99])
