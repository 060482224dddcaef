"""simulate and cost against the CLI's files: the same numbers, bit for bit where the file keeps
every digit (summary.json, cost.json) and digit for digit where it prints 10 (timeseries.csv)."""
import threading

import numpy as np
import pytest

import adaptune
from conftest import read_csv, read_json

COLUMNS = ("t,r,nz,q,alpha,eta,eta_rate,u_cmd,eta_hat,nz_m,q_m,nz_des,q_des,lambda_hat,theta_nz,"
           "theta_q,theta_eI").split(",")


def csv_form(v):
    """report/output.h's Csv(v): %.10g, inf and nan spelled out."""
    if np.isnan(v):
        return "nan"
    if np.isinf(v):
        return "inf" if v > 0 else "-inf"
    return "%.10g" % v


@pytest.mark.parametrize("controller,args", [
    ("mrac", []),
    ("l1", []),
    ("baseline", ["--command", "steps:1=2,6=-1", "--horizon", "12"]),
    ("desired", ["--every", "7"]),
])
def test_simulate_matches_the_cli(tmp_path, cli, paper, controller, args):
    out = cli(tmp_path, "simulate", "--controller", controller, *args)
    kw = {}
    if "--command" in args:
        kw = {"command": "steps:1=2,6=-1", "horizon": 12}
    if "--every" in args:
        kw = {"every": 7}
    ts = adaptune.simulate(paper, controller, **kw)
    table = read_csv(out / "timeseries.csv")
    assert list(ts.keys()) == COLUMNS == list(table.keys())
    n = len(table["t"])
    assert n > 100
    for name in COLUMNS:
        assert ts[name].dtype == np.float64 and ts[name].shape == (n,)
        assert [csv_form(v) for v in ts[name]] == table[name], name
    summary = read_json(out / "summary.json")
    assert ts.status == summary["status"] == "ok"
    assert ts.final == summary["final"]  # every digit
    assert ts.tracking_cost == summary["tracking_cost"]
    assert ts.steps == summary["steps"] and ts.horizon_s == summary["horizon_s"]
    if kw.get("every", 1) == 1:
        assert ts["nz"][-1] == summary["final"]["nz"]
        assert ts["t"][-1] == summary["t_end_s"]


def test_simulate_adapts_and_tracks(paper):
    ts = adaptune.simulate(paper, "mrac")
    # The adaptive parameters move, and nz follows the desired loop to within a tenth of a g.
    assert np.ptp(ts["theta_nz"]) > 0 and np.ptp(ts["lambda_hat"]) > 0
    assert np.max(np.abs(ts["nz"] - ts["nz_des"])) < 0.1
    assert ts["t"][0] == 0.0 and ts["t"][-1] == pytest.approx(25.0, abs=1e-12)


def test_repeated_and_concurrent_calls_are_identical(paper):
    first = adaptune.simulate(paper, "l1")
    again = adaptune.simulate(paper, "l1")
    results = [None] * 4

    def run(i):
        results[i] = adaptune.simulate(paper, "l1" if i % 2 == 0 else "mrac")

    threads = [threading.Thread(target=run, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    mrac = adaptune.simulate(paper, "mrac")
    for name in COLUMNS:
        assert np.array_equal(first[name], again[name])
        assert np.array_equal(first[name], results[0][name])
        assert np.array_equal(first[name], results[2][name])
        assert np.array_equal(mrac[name], results[1][name])


@pytest.mark.parametrize("controller", adaptune.controllers())
def test_cost_matches_the_cli_bit_for_bit(tmp_path, cli, paper, controller):
    out = cli(tmp_path, "cost", "--controller", controller)
    j = read_json(out / "cost.json")
    c = adaptune.cost(paper, controller)
    assert c["J"] == j["J"] and c["terms"] == j["terms"]
    assert c["diverged"] == j["diverged"] and c["survived_s"] == j["survived_s"]
    # J is the sum of its weighted terms (a diverged run: the penalty, lower the longer it
    # survived), and equals simulate's tracking cost.
    if c["diverged"]:
        assert c["survived_s"] < 25 and c["J"] >= paper.json["cost"]["diverged_penalty"]
    else:
        assert c["J"] == pytest.approx(sum(c["terms"].values()), rel=1e-15)
    assert adaptune.simulate(paper, controller).tracking_cost["J"] == c["J"]
