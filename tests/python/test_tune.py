"""tune against the CLI's result.json (a tiny GA: population 4, 1-2 generations), the progress
callback that stops the run, and independence of the thread count."""
import pytest

import adaptune
from conftest import read_json

TINY = dict(population=4, max_generations=1, seed=7)


def test_tune_matches_the_cli(tmp_path, cli, paper):
    out = cli(tmp_path, "tune", "--controller", "l1", "--population", "4", "--max-generations",
              "1", "--seed", "7", "--threads", "1", "--quiet")
    j = read_json(out / "result.json")
    r = adaptune.tune(paper, "l1", threads=1, **TINY)
    for key in ("best", "verification", "evaluations", "generations", "stop_reason",
                "config_gains"):
        assert r[key] == j[key], key
    assert r["tuned_config"].json == read_json(out / "tuned.json")
    assert r["history_csv"] == (out / "history.csv").read_text()
    assert r["stop_reason"] == "max_generations" and not r["stopped_by_callback"]
    # The tuned config runs: its cost is the reported best's J.
    assert adaptune.cost(r["tuned_config"], "l1")["J"] == r["best"]["J"]


def test_callback_sees_every_generation_and_can_stop_the_run(paper):
    seen = []

    def progress(info):
        seen.append(info)
        return info["generation"] >= 1  # stop after the first generation

    r = adaptune.tune(paper, "mrac", progress=progress, threads=2, population=4,
                      max_generations=5, seed=3)
    assert [s["generation"] for s in seen] == [0, 1]
    assert seen[0]["planned_generations"] == 5 and seen[0]["evaluations"] == 4
    assert r["stopped_by_callback"] and r["stop_reason"] == "stopped by the caller"
    assert r["generations"] == 1
    assert seen[-1]["evaluations"] == r["evaluations"]
    # Stopped at generation 1: the same result as a run limited to one generation.
    limited = adaptune.tune(paper, "mrac", threads=2, population=4, max_generations=1, seed=3)
    assert limited["best"] == r["best"] and limited["evaluations"] == r["evaluations"]


def test_stop_iteration_stops_and_other_exceptions_propagate(paper):
    def stop(info):
        raise StopIteration

    r = adaptune.tune(paper, "mrac", progress=stop, population=4, max_generations=3, seed=3)
    assert r["stopped_by_callback"] and r["generations"] == 0

    def fail(info):
        raise RuntimeError("from the callback")

    with pytest.raises(RuntimeError, match="from the callback"):
        adaptune.tune(paper, "mrac", progress=fail, population=4, max_generations=3, seed=3)


def test_tune_is_independent_of_threads(paper):
    one = adaptune.tune(paper, "mrac", threads=1, population=4, max_generations=2, seed=5)
    two = adaptune.tune(paper, "mrac", threads=2, population=4, max_generations=2, seed=5)
    for key in ("best", "verification", "evaluations", "config_gains", "history_csv"):
        assert one[key] == two[key], key


def test_only_tunable_controllers(paper):
    with pytest.raises(adaptune.ConfigError) as e:
        adaptune.tune(paper, "baseline", **TINY)
    assert e.value.path == "controller"


def test_ctrl_c_interrupts_a_tuning():
    # SIGINT during the search raises KeyboardInterrupt at the next generation (the GIL is
    # released meanwhile, so Python sees the signal only there). In a child process: the signal
    # goes to the whole process.
    import os
    import subprocess
    import sys

    script = """
import adaptune, os, signal, threading, time
signal.signal(signal.SIGINT, signal.default_int_handler)
threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
t0 = time.time()
try:
    adaptune.tune(None, "mrac", population=8, max_generations=200, max_stall_generations=0,
                  seed=1, threads=2)
    print("finished")
except KeyboardInterrupt:
    print("interrupted after %.1f s" % (time.time() - t0))
"""
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       env=dict(os.environ), timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("interrupted after"), r.stdout
    assert float(r.stdout.split()[2]) < 30
