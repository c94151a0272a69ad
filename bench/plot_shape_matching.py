#!/usr/bin/python3
"""Charts for bench_shape_matching's CSVs.

usage: /usr/bin/python3 bench/plot_shape_matching.py [--out] [DIR]   (DIR: the bench --out folder)
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(d, name):
    path = os.path.join(d, name)
    if not os.path.exists(path):
        return None, []
    with open(path) as f:
        lines = f.read().splitlines()
    machine = lines[0][2:] if lines and lines[0].startswith("#") else ""
    rows = list(csv.DictReader([l for l in lines if not l.startswith("#")]))
    return machine, rows


def save(fig, d, name, machine):
    fig.suptitle(machine, fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(d, name), dpi=120)
    plt.close(fig)
    print("wrote", os.path.join(d, name))


def stability(d):
    machine, rows = load(d, "sm_stability.csv")
    if not rows:
        return
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, kind in zip(axes, ["explicit", "implicit"]):
        r = [x for x in rows if x["integrator"] == kind]
        dts = sorted({float(x["dt"]) for x in r})
        ks = sorted({float(x["stiffness"]) for x in r})
        for x in r:
            i, j = dts.index(float(x["dt"])), ks.index(float(x["stiffness"]))
            blew = x["blew_up"] == "1"
            h = float(x["height_ratio"])
            color = "black" if blew else plt.cm.RdYlGn(min(max(h, 0.0), 1.0))
            ax.add_patch(plt.Rectangle((i - 0.5, j - 0.5), 1, 1, color=color))
            label = "blow-up" if blew else "%.2f\npen %.0fmm" % (h, 1000 * float(x["max_penetration"]))
            ax.text(i, j, label, ha="center", va="center", fontsize=6)
        ax.set_xlim(-0.5, len(dts) - 0.5)
        ax.set_ylim(-0.5, len(ks) - 0.5)
        ax.set_xticks(range(len(dts)))
        ax.set_xticklabels(["1/%.0f" % (1 / t) for t in dts])
        ax.set_yticks(range(len(ks)))
        ax.set_yticklabels(["%g" % k for k in ks])
        ax.set_xlabel("dt [s]")
        ax.set_ylabel("alpha" if kind == "explicit" else "k [1/s^2]")
        ax.set_title("%s: final height / rest height (green = holds shape)" % kind, fontsize=9)
    save(fig, d, "sm_stability.png", machine)


def energy(d):
    machine, rows = load(d, "sm_energy.csv")
    if not rows:
        return
    fig, ax = plt.subplots(figsize=(6, 4))
    for kind in sorted({x["integrator"] for x in rows}):
        r = [x for x in rows if x["integrator"] == kind]
        ax.plot([float(x["dt"]) for x in r], [float(x["energy_kept"]) for x in r], "o-", label=kind)
    ax.set_xscale("log")
    ax.set_xlabel("dt [s]")
    ax.set_ylabel("E(1 s) / E(0)")
    ax.set_title("energy kept after 1 s free oscillation (k = 1e3)", fontsize=9)
    ax.legend()
    save(fig, d, "sm_energy.png", machine)


def accuracy(d):
    machine, rows = load(d, "sm_accuracy_cost.csv")
    if not rows:
        return
    fig, ax = plt.subplots(figsize=(6, 4))
    for kind in sorted({x["method"] for x in rows}):
        r = [x for x in rows if x["method"] == kind]
        ax.plot([float(x["ms_per_step"]) for x in r], [max(float(x["error"]), 1e-16) for x in r], "o-", label=kind)
        if kind.startswith("implicit"):
            for x in r:
                ax.annotate(x["iterations"], (float(x["ms_per_step"]), max(float(x["error"]), 1e-16)), fontsize=6)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("cost [ms / step]")
    ax.set_ylabel("max |x - x_converged| / diagonal")
    ax.set_title("accuracy vs cost of one step (labels: iterations)", fontsize=9)
    ax.legend(fontsize=7)
    save(fig, d, "sm_accuracy_cost.png", machine)


def explicit_cost(d):
    machine, rows = load(d, "sm_explicit_cost.csv")
    if not rows:
        return
    fig, ax = plt.subplots(figsize=(6, 4))
    w = [int(x["half_width"]) for x in rows]
    ax.plot(w, [float(x["us_per_particle_step"]) for x in rows], "o-", label="lattice fast summation")
    ax.plot(w, [float(x["generic_us_per_particle_step"]) for x in rows], "s-", label="generic cluster lists")
    ax.axhline(0.2, color="gray", ls="--", label="0.2 us target")
    ax.set_xlabel("region half-width w (cluster (2w+1)^3)")
    ax.set_ylabel("us / particle / step (1 thread)")
    ax.set_title("explicit cost, %s particles" % rows[0]["particles"], fontsize=9)
    ax.legend()
    save(fig, d, "sm_explicit_cost.png", machine)


def implicit_scaling(d):
    machine, rows = load(d, "sm_implicit_scaling.csv")
    if not rows:
        return
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    n = [int(x["particles"]) for x in rows]
    ax[0].loglog(n, [float(x["us_per_iteration"]) / 1e3 for x in rows], "o-", label="ms / iteration")
    ax[0].loglog(n, [float(x["prefactor_s"]) * 1e3 for x in rows], "s-", label="prefactor [ms]")
    ax[0].set_xlabel("particles")
    ax[0].legend()
    ax[1].semilogx(n, [abs(int(x["iterations_to_tol"])) for x in rows], "o-", label="plain")
    ax[1].semilogx(n, [abs(int(x["chebyshev_iterations_to_tol"])) for x in rows], "s-", label="Chebyshev")
    ax[1].set_xlabel("particles")
    ax[1].set_ylabel("iterations to tolerance 1e-6")
    ax[1].legend()
    save(fig, d, "sm_implicit_scaling.png", machine)


def cantilever(d):
    machine, rows = load(d, "sm_cantilever.csv")
    if not rows:
        return
    fig, ax = plt.subplots(figsize=(6, 4))
    for kind, it in sorted({(x["integrator"], x["iterations"]) for x in rows}):
        r = [x for x in rows if x["integrator"] == kind and x["iterations"] == it]
        ax.plot([float(x["dt"]) for x in r], [float(x["sag"]) for x in r], "o-", label="%s (%s it)" % (kind, it))
    ax.set_xscale("log")
    ax.set_xlabel("dt [s]")
    ax.set_ylabel("static tip sag [m]")
    ax.set_title("cantilever sag across dt and iterations", fontsize=9)
    ax.legend(fontsize=7)
    save(fig, d, "sm_cantilever.png", machine)


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--out"]
    d = args[0] if args else "."
    for f in (stability, energy, accuracy, explicit_cost, implicit_scaling, cantilever):
        f(d)
