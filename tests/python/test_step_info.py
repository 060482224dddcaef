"""step_info: python-control's keys and definitions, on a known response and on the simulated
step of each adaptive controller (against an independent numpy version of the definitions)."""
import math

import numpy as np
import pytest

import adaptune

KEYS = ["RiseTime", "SettlingTime", "SettlingMin", "SettlingMax", "Overshoot", "Undershoot",
        "Peak", "PeakTime", "SteadyStateValue"]


def reference_step_info(t, y, yfinal, threshold=0.02, limits=(0.1, 0.9)):
    """python-control's step_info for data, written out with numpy."""
    sgn = np.sign(yfinal)
    peak_index = np.abs(y).argmax()
    outside = np.nonzero(np.abs(y - yfinal) >= threshold * abs(yfinal))[0]
    settled = outside[-1] + 1 if len(outside) else 0
    lo = np.nonzero(sgn * (y - limits[0] * yfinal) >= 0)[0][0]
    hi = np.nonzero(sgn * (y - limits[1] * yfinal) >= 0)[0][0]
    dy = abs((sgn * y).max()) - abs(yfinal)
    y_us = y[(sgn * y).argmin()]
    return {
        "RiseTime": t[hi] - t[lo],
        "SettlingTime": t[settled] if settled < len(t) else math.nan,
        "SettlingMin": y[hi:].min(),
        "SettlingMax": y.max(),
        "Overshoot": abs(100.0 * dy / yfinal) if dy > 0 else 0.0,
        "Undershoot": -100.0 * y_us / yfinal if sgn * y_us < 0 else 0.0,
        "Peak": abs(y[peak_index]),
        "PeakTime": t[peak_index],
        "SteadyStateValue": yfinal,
    }


def same(a, b):
    return a == b or (math.isnan(a) and math.isnan(b))


def test_second_order_known_answers():
    # y = 1 - exp(-z w t) (cos wd t + z / sqrt(1 - z^2) sin wd t): overshoot
    # 100 exp(-z pi / sqrt(1 - z^2)) % at t = pi / wd.
    z, w = 0.3, 2.0
    wd = w * math.sqrt(1 - z * z)
    t = np.linspace(0, 20, 200001)
    y = 1 - np.exp(-z * w * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t))
    s = adaptune.step_info(y, T=t, yfinal=1.0)
    assert list(s) == KEYS
    assert s["Overshoot"] == pytest.approx(100 * math.exp(-z * math.pi / math.sqrt(1 - z * z)),
                                           abs=1e-6)
    assert s["PeakTime"] == pytest.approx(math.pi / wd, abs=1e-4)
    assert s["Peak"] == pytest.approx(1 + s["Overshoot"] / 100, abs=1e-9)
    assert s["Undershoot"] == 0.0 and s["SteadyStateValue"] == 1.0
    ref = reference_step_info(t, y, 1.0)
    for k in KEYS:
        assert s[k] == ref[k], k
    # yfinal defaults to the last sample, as python-control's for data.
    assert adaptune.step_info(y, T=t)["SteadyStateValue"] == y[-1]


@pytest.mark.parametrize("controller", ["baseline", "mrac", "l1"])
def test_simulated_step_follows_the_definitions(paper, controller):
    s = adaptune.step_info(paper, controller)
    m = paper.json["map"]
    ts = adaptune.simulate(paper, controller, command=f"steps:{m['step_time']}={m['step_amplitude']}",
                           horizon=m["step_time"] + m["after_step"])
    keep = ts["t"] >= m["step_time"]
    ref = reference_step_info(ts["t"][keep] - m["step_time"], ts["nz"][keep], m["step_amplitude"])
    for k in KEYS:
        assert same(s[k], ref[k]), k
    # The load-factor loop rises within 3 s; the adaptive controllers settle within 2 % of the
    # command within the run (the baseline alone keeps an offset on the plant with pitch break).
    assert 0 < s["RiseTime"] < 3
    if controller != "baseline":
        assert 0 < s["SettlingTime"] < m["after_step"]
    # The same step as the map's nominal cell (its plant without the pitch break, map.pitch_break
    # false): the same overshoot as the project's step metrics (the map's overshoot_pct, in %).
    assert m["pitch_break"] is False
    no_break = paper.with_overrides(["plant.pitch_break=false"])
    mp = adaptune.map(no_break, controllers=[controller], axes=["plant.lambda=0.5,1"], threads=1)
    nominal = mp["controllers"][controller]["nominal"]
    assert nominal["overshoot_pct"] == pytest.approx(
        adaptune.step_info(no_break, controller)["Overshoot"], rel=1e-12, abs=1e-12)


def test_negative_and_custom_steps(paper):
    up = adaptune.step_info(paper, "baseline", amplitude=2.0)
    down = adaptune.step_info(paper, "baseline", amplitude=-2.0)
    assert up["SteadyStateValue"] == 2.0 and down["SteadyStateValue"] == -2.0
    assert up["RiseTime"] > 0 and down["RiseTime"] > 0
    with pytest.raises(ValueError):
        adaptune.step_info([1.0, 2.0], T=[0.0, 1.0, 2.0])
