"""map against the CLI's map.json on a small grid, and independence of the thread count."""
import numpy as np

import adaptune
from conftest import read_json

AXES = ["plant.Ma=-1:0.5:4", "plant.Mq=-1.5:0:3"]


def test_map_matches_the_cli(tmp_path, cli, paper):
    out = cli(tmp_path, "map", "--axis", AXES[0], "--axis", AXES[1], "--controllers",
              "baseline,mrac,l1", "--no-plot", "--quiet")
    j = read_json(out / "map.json")
    m = adaptune.map(paper, controllers=["baseline", "mrac", "l1"], axes=AXES)
    assert m["shape"] == j["shape"] == [4, 3]
    for a, ja in zip(m["axes"], j["axes"]):
        assert a["path"] == ja["path"] and list(a["values"]) == ja["values"]
    # In the order asked (map.json's object has its keys sorted).
    assert list(m["controllers"]) == ["baseline", "mrac", "l1"]
    assert sorted(m["controllers"]) == sorted(j["controllers"])
    for name, c in m["controllers"].items():
        jc = j["controllers"][name]
        assert c["level"].shape == (4, 3) and c["level"].dtype.kind == "i"
        assert c["level"].ravel().tolist() == jc["level"]
        assert c["overshoot_pct"].ravel().tolist() == jc["overshoot_pct"]
        for k in ("rise80_s", "settle5_s", "settle1_s"):
            assert [None if np.isinf(v) else v for v in c[k].ravel()] == jc[k], k
        assert c["level_counts"] == jc["level_counts"]
        assert c["nominal"] == jc["nominal"]
    assert m["desired"] == j["nominal"]["desired"]


def test_map_is_independent_of_threads(paper):
    one = adaptune.map(paper, controllers=["mrac", "l1"], axes=["plant.lambda=0.2:3:8"], threads=1)
    two = adaptune.map(paper, controllers=["mrac", "l1"], axes=["plant.lambda=0.2:3:8"], threads=2)
    for name in ("mrac", "l1"):
        for k in ("level", "overshoot_pct", "rise80_s", "settle5_s", "settle1_s", "diverged"):
            assert np.array_equal(one["controllers"][name][k], two["controllers"][name][k])


def test_map_bad_axis_names_the_field(paper):
    import pytest

    with pytest.raises(adaptune.ConfigError) as e:
        adaptune.map(paper, axes=["plant.nosuch=0:1:3"])
    assert "plant.nosuch" in str(e.value)
    with pytest.raises(adaptune.ConfigError) as e:
        adaptune.map(paper, grid="nosuch")
    assert e.value.path == "grid"
