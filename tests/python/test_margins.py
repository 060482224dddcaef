"""Time-delay margins, HQ delay margins and analytic margins against the CLI's tdm.json and
margins.json; python-control's names and definitions for the analytic margins."""
import numpy as np
import pytest

import adaptune
from conftest import read_json


@pytest.mark.parametrize("controller", ["baseline", "mrac"])
def test_time_delay_margin_matches_the_cli(tmp_path, cli, paper, controller):
    out = cli(tmp_path, "tdm", "--controller", controller)
    j = read_json(out / "tdm.json")
    r = adaptune.time_delay_margin(paper, controller, threads=2)
    assert r["time_delay_margin_s"] == j["time_delay_margin_s"]
    assert r["at_least"] == j["at_least"] and r["simulations"] == j["simulations"]
    assert 0.05 < r["margin_s"] < 2.0
    tried = r["tried"]
    assert len(tried["tau_s"]) == len(j["tried"]) == r["simulations"]
    for i, v in enumerate(j["tried"]):
        assert tried["tau_s"][i] == v["tau_s"]
        assert bool(tried["stable"][i]) == v["stable"]
        assert bool(tried["diverged"][i]) == v["diverged"]
        if not v["diverged"]:
            assert tried["peak_first_g"][i] == v["peak_first_g"]
            assert tried["peak_last_g"][i] == v["peak_last_g"]
    # The margin is the largest stable delay tried, and a larger one tried was unstable.
    stable = tried["tau_s"][tried["stable"]]
    assert r["margin_s"] == stable.max()
    assert np.any(~tried["stable"] & (tried["tau_s"] > r["margin_s"]))
    hq = adaptune.hq_delay_margin(paper, controller)
    assert hq["margin_s"] == j["hq_delay_margin_s"]


def test_margin_search_is_independent_of_threads(paper):
    one = adaptune.time_delay_margin(paper, "l1", threads=1)
    two = adaptune.time_delay_margin(paper, "l1", threads=2)
    assert one["margin_s"] == two["margin_s"]
    for k in one["tried"]:
        assert np.array_equal(one["tried"][k], two["tried"][k])


def test_margin_check_agrees_with_the_search(paper):
    full = adaptune.time_delay_margin(paper, "baseline")
    ok = adaptune.time_delay_margin(paper, "baseline", required=full["margin_s"] / 2)
    assert ok["satisfied"] and ok["simulations"] < full["simulations"]
    bad = adaptune.time_delay_margin(paper, "baseline", required=min(2.0, full["margin_s"] + 0.1))
    assert not bad["satisfied"]
    assert bad["margin_s"] == pytest.approx(full["margin_s"], abs=paper.json["tdm"]["resolution"])
    with pytest.raises(adaptune.ConfigError) as e:
        adaptune.time_delay_margin(paper, "baseline", required=-1)
    assert e.value.path == "required"


@pytest.mark.parametrize("controller", ["desired", "baseline"])
def test_analytic_margins_match_the_cli(tmp_path, cli, paper, controller):
    out = cli(tmp_path, "margins", "--controller", controller)
    j = read_json(out / "margins.json")
    m = adaptune.margins(paper, controller)
    assert list(m)[:6] == ["gm", "pm", "sm", "wpc", "wgc", "wms"]
    assert m["pm"] == j["phase_margin_deg"]
    assert m["wgc"] == j["crossover_rad_s"]
    assert m["dm"] == j["time_delay_margin_s"]
    if j["gain_margin_db"] is None:
        assert m["gm"] == np.inf and np.isnan(m["wpc"])
    else:
        assert m["gm_db"] == j["gain_margin_db"] and m["wpc"] == j["phase_crossover_rad_s"]
        assert m["gm"] == pytest.approx(10 ** (j["gain_margin_db"] / 20), rel=1e-15)
    assert m["closed_loop_stable"] == j["closed_loop_stable"]
    assert len(m["gain_crossovers"]) == len(j["gain_crossovers"])


@pytest.mark.parametrize("controller", ["desired", "baseline"])
def test_margins_follow_their_definitions_on_the_state_space_loop(paper, controller):
    # L(jw) = C (jw I - A)^-1 B + D of broken_loop, evaluated here with numpy.
    A, B, C, D = adaptune.broken_loop(paper, controller)
    n = A.shape[0]
    assert B.shape == (n, 1) and C.shape == (1, n) and D.shape == (1, 1)

    def L(w):
        return (C @ np.linalg.solve(1j * w * np.eye(n) - A, B) + D)[0, 0]

    m = adaptune.margins(paper, controller)
    # Gain crossover: |L| = 1 and pm = 180 + arg L; delay margin pm / wgc (rad).
    assert abs(L(m["wgc"])) == pytest.approx(1.0, abs=1e-9)
    assert m["pm"] == pytest.approx(180 + np.degrees(np.angle(L(m["wgc"]))), abs=1e-7)
    # Stability margin: |1 + L| at wms, and no smaller on a dense grid.
    assert abs(1 + L(m["wms"])) == pytest.approx(m["sm"], rel=1e-9)
    dense = min(abs(1 + L(w)) for w in np.logspace(-3, 3, 6001))
    assert m["sm"] <= dense + 1e-12 and m["sm"] > 0.9 * dense
    assert 0 < m["sm"] < 1  # a loop with crossovers passes closer to -1 than the origin
    # The closed loop of A - B C / (1 + D) is what closed_loop_stable states.
    poles = np.linalg.eigvals(A - B @ C / (1 + D[0, 0]))
    assert m["closed_loop_stable"] == bool(np.all(poles.real < 0))
