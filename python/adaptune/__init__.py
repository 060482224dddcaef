"""adaptune: tuning and robustness assessment of adaptive augmentation (MRAC with hedging, L1
adaptive control) for a manned aircraft's load-factor controller, from Python.

The functions call the same C++ library as the ``adaptune`` command line, subcommand by
subcommand, so that a result here holds the numbers of the CLI's files:

=====================  ==========================  =========================================
function               CLI                         returns
=====================  ==========================  =========================================
load_config            --config, --set             Config
simulate               adaptune simulate           Timeseries (timeseries.csv's columns)
cost                   adaptune cost               dict (cost.json's J and terms)
time_delay_margin      adaptune tdm                dict (tdm.json; tried delays as arrays)
hq_delay_margin        adaptune tdm                dict (tdm.json's hq_delay_margin)
margins                adaptune margins            dict (python-control's stability_margins
                                                   names: gm, pm, sm, wpc, wgc, wms, ...)
step_info              --                          dict (python-control's step_info keys)
tune                   adaptune tune               dict (result.json, tuned config)
map                    adaptune map                dict (map.json's arrays, grid-shaped)
=====================  ==========================  =========================================

Units are the project's: time in s, load factor nz in g, angles (alpha, eta, u_cmd, ...) in
rad and pitch rate q in rad/s (the model's SI units, docs/model.md), frequencies in rad/s,
phase in deg, overshoot and undershoot of step_info in percent (python-control's), the map's
overshoot_pct in percent (map.csv's).

Every function takes a Config (from load_config) or the path of a config file. Bad input
raises adaptune.ConfigError (a ValueError) whose message names the config path or argument
(``sim.dt = -0.001 violates sim.dt > 0``) and whose ``.path`` attribute is that path. Long work
runs with the GIL released, so Python threads can run several calls at once; results do not
depend on the thread count.
"""

import os as _os
import json as _json

from . import _adaptune
from ._adaptune import Config, ConfigError

__version__ = _adaptune.__version__
__git_commit__ = _adaptune.__git_commit__

__all__ = [
    "Config",
    "ConfigError",
    "Timeseries",
    "controllers",
    "controller_info",
    "load_config",
    "config_from_dict",
    "paper_config_path",
    "simulate",
    "cost",
    "time_delay_margin",
    "hq_delay_margin",
    "margins",
    "broken_loop",
    "step_info",
    "tune",
    "map",
]


def controllers():
    """The registered controllers' names, in registry order (what ``--controller`` accepts,
    besides "desired", the desired loop)."""
    return [c["name"] for c in _adaptune.controllers()]


def controller_info():
    """One dict per registered controller: name, description, config section, adaptive,
    tunable."""
    return _adaptune.controllers()


def paper_config_path():
    """The path of the paper case's config: $ADAPTUNE_CONFIG_DIR/paper.json if that variable is
    set; else, for the package of the build tree, configs/paper.json of the source tree it was
    built from, and for the installed package, PREFIX/share/adaptune/configs/paper.json."""
    d = _os.environ.get("ADAPTUNE_CONFIG_DIR")
    if not d:
        from . import _build

        d = _build.CONFIG_DIR
    return _os.path.join(d, "paper.json")


def _override_list(overrides):
    """`--set` assignments from a list of "path=value" strings or a dict {path: value} (values
    as JSON; strings are passed through as the CLI would take them)."""
    if overrides is None:
        return []
    if isinstance(overrides, dict):
        out = []
        for k, v in overrides.items():
            out.append(f"{k}={v}" if isinstance(v, str) else f"{k}={_json.dumps(v)}")
        return out
    if isinstance(overrides, str):
        return [overrides]
    return [str(s) for s in overrides]


def load_config(path=None, overrides=None):
    """Reads and validates a case config, like the CLI's ``--config PATH --set ...``.

    :param path: JSON file (default: the paper case, ``paper_config_path()``).
    :param overrides: ``["plant.Ma=-0.3", "mrac.gamma=[2e-6,1e-6,1e-6]"]`` or
        ``{"plant.Ma": -0.3}``; dotted paths with ``[i]`` for array elements.
    :raises ConfigError: naming the JSON path of the first bad value (``.path``).
    """
    if path is None:
        path = paper_config_path()
    return _adaptune.load_config(_os.fspath(path), _override_list(overrides))


def config_from_dict(d):
    """A Config from a dict holding a whole config (e.g. ``load_config().json``, edited)."""
    return _adaptune.config_from_json(_json.dumps(d))


def _config(cfg):
    if isinstance(cfg, Config):
        return cfg
    if cfg is None:
        return load_config()
    if isinstance(cfg, (str, bytes, _os.PathLike)):
        return load_config(cfg)
    if isinstance(cfg, dict):
        return config_from_dict(cfg)
    raise TypeError(f"config must be an adaptune.Config, a path or a dict, not {type(cfg).__name__}")


class Timeseries(dict):
    """A closed-loop run: the columns of ``timeseries.csv`` as numpy arrays (a dict, so
    ``pandas.DataFrame(ts)`` works), with summary.json's entries as attributes.

    Columns (docs/outputs.md): t (s), r (g, command), nz (g), q (rad/s), alpha (rad), eta (rad,
    elevator), eta_rate (rad/s), u_cmd (rad, controller output), eta_hat (rad, the controllers'
    model of the channel), nz_m, q_m (g, rad/s: reference model or L1 predictor), nz_des (g),
    q_des (rad/s) (the desired loop), lambda_hat, theta_nz, theta_q, theta_eI (the adaptive
    parameters; 0 or 1 where a controller has none).

    Attributes: status ("ok" or "diverged"), message, controller, command (dict), horizon_s,
    dt_s, steps, t_end_s, final (dict), desired (dict), tracking_cost (dict with J and its
    terms, None when the desired loop diverged), summary (all of them as summary.json holds
    them).
    """

    def __init__(self, arrays, summary):
        super().__init__(arrays)
        self.summary = summary
        for k, v in summary.items():
            setattr(self, k, v)

    def __repr__(self):
        return (f"Timeseries(controller={self.controller!r}, status={self.status!r}, "
                f"samples={len(self['t'])}, columns={list(self.keys())})")


def simulate(config=None, controller="mrac", command=None, horizon=None, every=1):
    """One closed-loop run against the desired loop (``adaptune simulate``).

    :param config: Config or path (default: the paper case).
    :param controller: "desired" or a registered name (``controllers()``).
    :param command: None for the config's tuning command, ``"steps:1=1,11=0"`` (g from t s),
        ``"chirp"`` (the config's chirp), or the path of a CSV file of t (s), r (g).
    :param horizon: run length in s (default sim.horizon; for "chirp" its length + 5 s).
    :param every: keep every N-th sample (timeseries.csv's ``--every``).
    :returns: Timeseries: one numpy array per column of timeseries.csv, summary as attributes.
    """
    arrays, summary = _adaptune.simulate(_config(config), controller, command or "",
                                         None if horizon is None else float(horizon), int(every))
    return Timeseries(arrays, summary)


def cost(config=None, controller="mrac"):
    """The tuning cost (``adaptune cost``): J = w_inf max|e| + w_2 rms(e) + w_u rms(u_cmd -
    u_ideal)/max|u_ideal| on the config's tuning command over sim.horizon, e = nz - nz_des in g.

    :returns: dict: J, terms {linf, rms, control} (weighted), diverged, survived_s (s),
        controller, horizon_s.
    """
    return _adaptune.cost(_config(config), controller)


def time_delay_margin(config=None, controller="mrac", required=None, threads=0):
    """The time-delay margin by simulation (``adaptune tdm``): the tuning command over
    tdm.horizon with a pure delay tau in the input channel, tau scanned in tdm.scan_step from 0
    and the first failing interval bisected to tdm.resolution.

    :param required: None for the full search; a delay in s for the tuner's cheaper check
        (``adaptune tdm --check --required``): stable for every scanned delay up to it?
    :param threads: oneTBB threads for the scan (0: all cores); the result does not depend on it.
    :returns: dict: margin_s (s, the largest delay found stable; tdm.max_delay when at_least),
        at_least, time_delay_margin_s (tdm.json's form: a number or ">= 2"), simulations,
        (check: satisfied, required), tried {tau_s, stable, diverged, peak_first_g,
        peak_last_g} as arrays in the order run.
    """
    return _adaptune.time_delay_margin(_config(config), controller,
                                       None if required is None else float(required), int(threads))


def hq_delay_margin(config=None, controller="mrac", threads=0):
    """The handling-qualities delay margin (tdm.json's hq_delay_margin): per level of Table 5,
    the largest grid delay (tdm.hq_grid, s) up to which the map's step keeps that level.

    :returns: dict: margin_s {level_1, level_2, level_3} (s, ">= 2" or None), grid_s, taus,
        levels (4: worse than level 3), ...
    """
    return _adaptune.hq_delay_margin(_config(config), controller, int(threads))


def margins(config=None, controller="desired", omega_min=1e-4, omega_max=1e4,
            points_per_decade=2000):
    """Analytic margins of the LTI loop broken at u_cmd (``adaptune margins``; desired or
    baseline), closed loop 1 + L = 0.

    The first six keys are python-control's ``stability_margins`` (gm, pm, sm, wpc, wgc, wms):
    gm the gain margin as a ratio (inf without a phase crossover), pm the phase margin in deg,
    sm the stability margin min |1 + L(j omega)|, wpc the phase-crossover, wgc the gain-crossover
    and wms the stability-margin frequency in rad/s. Then gm_db (dB), dm (the time-delay margin
    in s, PM / omega over every gain crossover), wdm (rad/s), closed_loop_stable,
    gain_crossovers, phase_crossovers, closed_loop_poles, warnings.

    :param omega_min, omega_max: search grid in rad/s; points_per_decade: its density.
    """
    return _adaptune.margins(_config(config), controller, float(omega_min), float(omega_max),
                             int(points_per_decade))


def broken_loop(config=None, controller="desired"):
    """The loop gain L(s) that ``margins`` analyses as state-space matrices (A, B, C, D)
    (numpy arrays; input u_cmd in rad, output the baseline's -u_BL in rad), e.g. for
    ``control.ss(*adaptune.broken_loop())``."""
    return _adaptune.broken_loop(_config(config), controller)


def step_info(data=None, controller="mrac", T=None, yfinal=None, SettlingTimeThreshold=0.02,
              RiseTimeLimits=(0.1, 0.9), amplitude=None, step_time=None, after_step=None,
              signal="nz"):
    """Step-response characteristics with python-control's ``step_info`` keys and definitions:
    RiseTime (s, from RiseTimeLimits[0] to [1] of the final value), SettlingTime (s, within
    SettlingTimeThreshold of it from then on), SettlingMin, SettlingMax, Overshoot (%),
    Undershoot (%), Peak (max |y|), PeakTime (s), SteadyStateValue.

    Two forms:

    * ``step_info(y, T=t, yfinal=...)``: on given samples (y over times t, the step at t[0]);
      yfinal defaults to y[-1], as python-control's for data.
    * ``step_info(config, controller)``: simulates the map's step (map.step_amplitude g at
      map.step_time s, map.after_step s after it; or ``amplitude``, ``step_time``,
      ``after_step``) on the case's plant and measures ``signal`` (nz, g) from the step on, times
      from the step; yfinal defaults to the commanded amplitude (the loops have integral action).
    """
    if T is not None:
        import numpy as _np

        y = _np.asarray(data, dtype=float).ravel()
        t = _np.asarray(T, dtype=float).ravel()
        yf = float(y[-1]) if yfinal is None else float(yfinal)
        return _adaptune.step_info(t.tolist(), y.tolist(), yf, float(SettlingTimeThreshold),
                                   float(RiseTimeLimits[0]), float(RiseTimeLimits[1]))
    cfg = _config(data)
    m = cfg.json["map"]
    a = float(m["step_amplitude"] if amplitude is None else amplitude)
    t0 = float(m["step_time"] if step_time is None else step_time)
    after = float(m["after_step"] if after_step is None else after_step)
    ts = simulate(cfg, controller, command=f"steps:{t0!r}={a!r}", horizon=t0 + after)
    keep = ts["t"] >= t0
    return _adaptune.step_info((ts["t"][keep] - t0).tolist(), ts[signal][keep].tolist(),
                               a if yfinal is None else float(yfinal),
                               float(SettlingTimeThreshold), float(RiseTimeLimits[0]),
                               float(RiseTimeLimits[1]))


def tune(config=None, controller="mrac", progress=None, threads=0, **tuner_options):
    """Tunes the adaptive gains under the time-delay-margin constraint (``adaptune tune``):
    the config's ``tuner`` section (GA, ISRES or GA + COBYLA), then the reported best's
    verification on the tuner.verification_grid, its full time-delay and HQ delay margins.

    :param tuner_options: any key of the tuner section, as the CLI's flags set them:
        ``population=8, max_generations=2, seed=1, algorithm="ga"``, ...
    :param progress: called after every generation (GA) or block of ``population``
        evaluations (NLopt) with a dict: generation, planned_generations, evaluations, best_J,
        best_violation_s, best_feasible, best_constraint_margin_s (s), best_genes,
        feasible_fraction, stall. Returning True (or raising StopIteration) ends the search
        there; the best so far is then verified and reported as usual, with stop_reason
        "stopped by the caller". Any other exception ends the run and is raised. Ctrl-C too.
    :param threads: evaluation threads (0: all cores); results do not depend on it.
    :returns: dict: result.json's keys (best {parameters, J, terms, feasible,
        time_delay_margin_s, hq_delay_margin_s, ...}, verification, evaluations, generations,
        stop_reason, config_gains, ...), history_csv (history.csv's text), timing,
        stopped_by_callback, and tuned_config: a Config with the best gains written in.
    """
    sets = []
    for k, v in tuner_options.items():
        sets.append(f"tuner.{k}={v}" if isinstance(v, str) else f"tuner.{k}={_json.dumps(v)}")
    return _adaptune.tune(_config(config), controller, sets, int(threads), progress)


def map(config=None, controllers=None, grid=None, axes=None, threads=0):  # noqa: A001
    """Robust-performance map (``adaptune map``): every controller on every cell of a grid of
    true-plant parameters, the map's step classified into handling-quality levels (Table 5).

    :param controllers: names (default map.controllers; "desired" is not one).
    :param grid: a named grid of map.grids (default map.default_grid), or
    :param axes: axes in the CLI's ``--axis`` form, ``["plant.Ma=-1:0.5:21", "plant.lambda=0.5,1"]``.
    :param threads: oneTBB threads (0: all cores); the result does not depend on it.
    :returns: dict: axes [{path, values}], shape, controllers {name: {level (1, 2, 3; 4 worse
        than 3), diverged, overshoot_pct (%), rise80_s, settle5_s, settle1_s (s; inf if never
        reached), level_counts, nominal}}, each array of the grid's shape (axis order as given,
        the last varying fastest, as map.json's cells), desired, scenario, grid, elapsed_s.
    """
    ctl = None if controllers is None else ([controllers] if isinstance(controllers, str)
                                            else list(controllers))
    return _adaptune.map(_config(config), ctl, grid or "",
                         [] if axes is None else ([axes] if isinstance(axes, str) else list(axes)),
                         int(threads))
