"""Configs, controllers, version and errors: what the CLI's --config/--set and --controller take."""
import re
import subprocess
import os

import pytest

import adaptune


def test_version_is_the_builds(tmp_path):
    out = subprocess.run([os.environ["ADAPTUNE_BINARY"], "--version"], check=True,
                         capture_output=True, text=True).stdout
    assert out.startswith(adaptune.__version__ + " (")
    assert adaptune.__git_commit__ in out


def test_controllers_are_the_registry_in_order():
    # The CLI lists "desired" and then the registry, in registry order.
    help_text = subprocess.run([os.environ["ADAPTUNE_BINARY"], "simulate", "--help"], check=True,
                               capture_output=True, text=True).stdout
    listed = re.search(r"one of \{([^}]*)\}", help_text).group(1).split(", ")
    assert listed[0] == "desired"
    assert adaptune.controllers() == listed[1:]
    assert adaptune.controllers()[:3] == ["baseline", "mrac", "l1"]
    info = {c["name"]: c for c in adaptune.controller_info()}
    assert info["mrac"]["adaptive"] and info["mrac"]["tunable"]
    assert not info["baseline"]["adaptive"]


def test_overrides_reach_the_resolved_case(paper):
    cfg = adaptune.load_config(adaptune.paper_config_path(),
                               ["plant.Ma=-0.3", "mrac.gamma=[2e-6,1e-6,1e-6]"])
    assert cfg.json["plant"]["Ma"] == -0.3
    assert cfg.json["mrac"]["gamma"] == [2e-6, 1e-6, 1e-6]
    assert paper.json["plant"]["Ma"] != -0.3
    # A dict, and with_overrides on an existing Config, give the same case.
    same = adaptune.load_config(None, {"plant.Ma": -0.3, "mrac.gamma": [2e-6, 1e-6, 1e-6]})
    assert same.json == cfg.json
    assert paper.with_overrides(["plant.Ma=-0.3", "mrac.gamma=[2e-6,1e-6,1e-6]"]).json == cfg.json
    assert adaptune.config_from_dict(cfg.json).json == cfg.json
    assert "plant.Ma=-0.3" in repr(cfg)


def test_a_path_or_a_config_give_the_same_result(paper):
    a = adaptune.cost(paper, "mrac")
    b = adaptune.cost(adaptune.paper_config_path(), "mrac")
    assert a == b


def test_bad_set_path_raises_naming_the_path():
    with pytest.raises(adaptune.ConfigError) as e:
        adaptune.load_config(None, ["plant.nosuch.deeper=1"])
    assert "plant.nosuch" in str(e.value)
    assert e.value.path.startswith("plant.nosuch")
    assert isinstance(e.value, ValueError)


def test_bad_value_raises_the_clis_message(tmp_path):
    with pytest.raises(adaptune.ConfigError) as e:
        adaptune.load_config(None, ["sim.dt=-0.001"])
    assert e.value.path == "sim.dt"
    cli = subprocess.run([os.environ["ADAPTUNE_BINARY"], "cost", "--config",
                          adaptune.paper_config_path(), "--set", "sim.dt=-0.001", "--out",
                          str(tmp_path / "o")], capture_output=True, text=True)
    assert cli.returncode == 2
    assert cli.stderr.strip() == "adaptune: error: " + str(e.value)


def test_bad_arguments_name_the_argument(paper):
    with pytest.raises(adaptune.ConfigError) as e:
        adaptune.simulate(paper, "nosuch")
    assert e.value.path == "controller"
    assert "nosuch" in str(e.value)
    with pytest.raises(adaptune.ConfigError) as e:
        adaptune.simulate(paper, "mrac", horizon=-1)
    assert e.value.path == "horizon"
    with pytest.raises(adaptune.ConfigError) as e:
        adaptune.margins(paper, "mrac")
    assert e.value.path == "controller"
    with pytest.raises(adaptune.ConfigError) as e:
        adaptune.tune(paper, "mrac", population=2)
    assert e.value.path == "tuner.population"
    with pytest.raises(adaptune.ConfigError):
        adaptune.load_config("/nonexistent/config.json")
    with pytest.raises(TypeError):
        adaptune.cost(42)
