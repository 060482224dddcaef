#!/usr/bin/env python3
"""MRAC with hedging against L1 adaptive control on the paper case, in one figure.

    PYTHONPATH=build/python /usr/bin/python3 python/examples/compare.py --out compare.png
    PYTHONPATH=build/python /usr/bin/python3 python/examples/compare.py \
        --set plant.Ma=-0.3 --out compare-Ma.png

Panels: the load factor on the tuning command against the desired loop, the elevator command,
the tracking error, and the stability verdict of every delay the time-delay-margin search ran.
The table printed on stdout holds the numbers drawn: the tracking cost J, the time-delay margin
and python-control's step characteristics of the map's 1 g step command on the case's plant
(pitch break on, as the tuning run; the map's cells run without it), per controller.
"""
import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import adaptune  # noqa: E402

COLOURS = {"desired": "black", "baseline": "#2ca02c", "mrac": "#d62728", "l1": "#1f77b4"}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=None, help="case config (default: the paper case)")
    ap.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                    help="override a config value, as the CLI's --set (repeatable)")
    ap.add_argument("--controllers", default="baseline,mrac,l1",
                    help="comma-separated registered controllers (default baseline,mrac,l1)")
    ap.add_argument("--out", default="compare.png", help="PNG file to write")
    ap.add_argument("--threads", type=int, default=0, help="threads for the margin searches")
    a = ap.parse_args()

    cfg = adaptune.load_config(a.config, a.set)
    names = a.controllers.split(",")
    runs = {n: adaptune.simulate(cfg, n) for n in names}
    margins = {n: adaptune.time_delay_margin(cfg, n, threads=a.threads) for n in names}
    steps = {n: adaptune.step_info(cfg, n) for n in names}

    fig, ax = plt.subplots(2, 2, figsize=(13, 8.5), constrained_layout=True)
    first = runs[names[0]]
    ax[0, 0].plot(first["t"], first["r"], color="grey", ls=":", lw=1, label="command r")
    ax[0, 0].plot(first["t"], first["nz_des"], color="black", lw=2, label="desired")
    for n, ts in runs.items():
        c = COLOURS.get(n)
        ax[0, 0].plot(ts["t"], ts["nz"], color=c, lw=1.3, label=n)
        ax[0, 1].plot(ts["t"], np.degrees(ts["u_cmd"]), color=c, lw=1.3, label=n)
        ax[1, 0].plot(ts["t"], ts["nz"] - ts["nz_des"], color=c, lw=1.3,
                      label=f"{n}: J = {ts.tracking_cost['J']:.4g}")
    ax[0, 0].set(xlabel="t (s)", ylabel="n_z (g)", title="load factor, tuning command")
    ax[0, 1].set(xlabel="t (s)", ylabel="u_cmd (deg)", title="elevator command")
    ax[1, 0].set(xlabel="t (s)", ylabel="n_z - n_z,des (g)", title="tracking error")
    for i, n in enumerate(names):
        tr = margins[n]["tried"]
        y = np.full(len(tr["tau_s"]), i, dtype=float)
        ax[1, 1].scatter(tr["tau_s"][tr["stable"]], y[tr["stable"]], marker="o", s=14,
                         color=COLOURS.get(n))
        ax[1, 1].scatter(tr["tau_s"][~tr["stable"]], y[~tr["stable"]], marker="x", s=24,
                         color="red")
        m = margins[n]
        ax[1, 1].annotate(("≥ " if m["at_least"] else "") + f"{m['margin_s']:.3f} s",
                          (m["margin_s"], i), textcoords="offset points", xytext=(0, 8),
                          ha="center", fontsize=9)
    ax[1, 1].axvline(cfg.json["tdm"]["required"], color="grey", ls="--", lw=1,
                     label="required margin")
    ax[1, 1].set_yticks(range(len(names)), names)
    ax[1, 1].set_ylim(-0.6, len(names) - 0.4)
    ax[1, 1].set(xlabel="pure delay tau (s)",
                 title="time-delay margin search (o stable, x unstable)")
    for a_ in ax.flat:
        a_.grid(alpha=0.3)
        a_.legend(fontsize=8, loc="best")
    fig.suptitle(f"adaptune {adaptune.__version__}: " + " vs ".join(names) +
                 (f"  ({', '.join(a.set)})" if a.set else ""))
    fig.savefig(a.out, dpi=110)

    print(f"{'controller':12s} {'J':>10s} {'TDM (s)':>9s} {'RiseTime':>9s} {'Settling':>9s} "
          f"{'Overshoot%':>10s}")
    for n in names:
        m, s = margins[n], steps[n]
        tdm = (">=" if m["at_least"] else "") + f"{m['margin_s']:.3f}"
        print(f"{n:12s} {runs[n].tracking_cost['J']:10.5g} {tdm:>9s} {s['RiseTime']:9.3f} "
              f"{s['SettlingTime']:9.3f} {s['Overshoot']:10.3f}")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
