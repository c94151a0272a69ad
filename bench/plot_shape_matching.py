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
    has_shape = "shape_error" in rows[0]
    panels = [("height", "final height / rest height")] + ([("shape", "shape error at the end")] if has_shape else [])
    fig, axes = plt.subplots(len(panels), 2, figsize=(11, 4.2 * len(panels)), squeeze=False)
    for col, kind in enumerate(["explicit", "implicit"]):
        r = [x for x in rows if x["integrator"] == kind]
        dts = sorted({float(x["dt"]) for x in r})
        ks = sorted({float(x["stiffness"]) for x in r})
        for row, (panel, title) in enumerate(panels):
            ax = axes[row][col]
            for x in r:
                i, j = dts.index(float(x["dt"])), ks.index(float(x["stiffness"]))
                blew = x["blew_up"] == "1"
                if panel == "height":
                    h = float(x["height_ratio"])
                    color = "black" if blew else plt.cm.RdYlGn(min(max(h, 0.0), 1.0))
                    label = "blow-up" if blew else "%.3f\npen %.1fmm" % (h, 1000 * float(x["max_penetration"]))
                else:
                    e = float(x["shape_error"])
                    # green within 1%, red from 30%
                    color = "black" if blew else plt.cm.RdYlGn(1.0 - min(max((e - 0.01) / 0.29, 0.0), 1.0))
                    label = "blow-up" if blew else "%.1f%%" % (100 * e)
                ax.add_patch(plt.Rectangle((i - 0.5, j - 0.5), 1, 1, color=color))
                ax.text(i, j, label, ha="center", va="center", fontsize=6)
            ax.set_xlim(-0.5, len(dts) - 0.5)
            ax.set_ylim(-0.5, len(ks) - 0.5)
            ax.set_xticks(range(len(dts)))
            ax.set_xticklabels(["1/%.0f" % (1 / t) for t in dts])
            ax.set_yticks(range(len(ks)))
            ax.set_yticklabels(["%g" % k for k in ks])
            ax.set_xlabel("dt [s]")
            ax.set_ylabel("alpha" if kind == "explicit" else "k [1/s^2]")
            ax.set_title("%s: %s" % (kind, title), fontsize=9)
    save(fig, d, "sm_stability.png", machine)

def single_chart(d, name):
    """(machine, rows, fig, ax) for one 6x4 panel of CSV `name`, or None when there is no data."""
    machine, rows = load(d, name)
    if not rows:
        return None
    fig, ax = plt.subplots(figsize=(6, 4))
    return machine, rows, fig, ax


def grouped_lines(ax, rows, key, x, y):
    """One line per distinct key(row); returns {key: rows} for annotations."""
    groups = {}
    for r in rows:
        groups.setdefault(key(r), []).append(r)
    for k in sorted(groups):
        ax.plot([x(r) for r in groups[k]], [y(r) for r in groups[k]], "o-", label=k)
    return groups


def finish(fig, ax, d, png, machine, xlabel, ylabel, title, legend_size=None):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=legend_size)
    save(fig, d, png, machine)


def energy(d):
    c = single_chart(d, "sm_energy.csv")
    if not c:
        return
    machine, rows, fig, ax = c
    grouped_lines(ax, rows, lambda r: r["integrator"], lambda r: float(r["dt"]), lambda r: float(r["energy_kept"]))
    ax.set_xscale("log")
    finish(fig, ax, d, "sm_energy.png", machine, "dt [s]", "E(1 s) / E(0)",
           "energy kept after 1 s free oscillation (k = 1e3)")


def accuracy(d):
    c = single_chart(d, "sm_accuracy_cost.csv")
    if not c:
        return
    machine, rows, fig, ax = c
    cost = lambda r: float(r["ms_per_step"])  # noqa: E731
    error = lambda r: max(float(r["error"]), 1e-16)  # noqa: E731
    groups = grouped_lines(ax, rows, lambda r: r["method"], cost, error)
    for kind, r in groups.items():
        if kind.startswith("implicit"):
            for x in r:
                ax.annotate(x["iterations"], (cost(x), error(x)), fontsize=6)
    ax.set_xscale("log")
    ax.set_yscale("log")
    finish(fig, ax, d, "sm_accuracy_cost.png", machine, "cost [ms / step]", "max |x - x_converged| / diagonal",
           "accuracy vs cost of one step (labels: iterations)", legend_size=7)


def explicit_cost(d):
    c = single_chart(d, "sm_explicit_cost.csv")
    if not c:
        return
    machine, rows, fig, ax = c
    w = [int(x["half_width"]) for x in rows]
    ax.plot(w, [float(x["us_per_particle_step"]) for x in rows], "o-", label="lattice fast summation")
    ax.plot(w, [float(x["generic_us_per_particle_step"]) for x in rows], "s-", label="generic cluster lists")
    ax.axhline(0.2, color="gray", ls="--", label="0.2 us target")
    finish(fig, ax, d, "sm_explicit_cost.png", machine, "region half-width w (cluster (2w+1)^3)",
           "us / particle / step (1 thread)", "explicit cost, %s particles" % rows[0]["particles"])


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
    c = single_chart(d, "sm_cantilever.csv")
    if not c:
        return
    machine, rows, fig, ax = c
    grouped_lines(ax, rows, lambda r: "%s (%s it)" % (r["integrator"], r["iterations"]),
                  lambda r: float(r["dt"]), lambda r: float(r["sag"]))
    ax.set_xscale("log")
    finish(fig, ax, d, "sm_cantilever.png", machine, "dt [s]", "static tip sag [m]",
           "cantilever sag across dt and iterations", legend_size=7)


def solvers(d):
    """Time per implicit step to reach 1e-3 and 1e-5 of the converged step
    against particles, one line per solver and accuracy (sm_solver_summary.csv),
    with the explicit step of the same run."""
    machine, rows = load(d, "sm_solver_summary.csv")
    if not rows:
        return
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    names = sorted({r["solver"] for r in rows}, key=lambda s: (s != "direct", s))
    for i, name in enumerate(names):
        color = "C%d" % i
        sel = [r for r in rows if r["solver"] == name]
        for key, style in (("ms_to_1e-3", "o-"), ("ms_to_1e-5", "s--")):
            pts = [(int(r["particles"]), float(r[key])) for r in sel if float(r[key]) > 0]
            if pts:
                ax[0].loglog([p[0] for p in pts], [p[1] for p in pts], style, color=color,
                             label="%s, %s" % (name, key[6:]))
        ax[1].loglog([int(r["particles"]) for r in sel], [max(float(r["setup_ms"]), 1e-3) for r in sel], "o-",
                     color=color, label=name)
    ex = sorted({(int(r["particles"]), float(r["explicit_ms"])) for r in rows})
    ax[0].loglog([p[0] for p in ex], [p[1] for p in ex], "k:", label="explicit step")
    ax[0].loglog([p[0] for p in ex], [10 * p[1] for p in ex], "k-.", lw=0.8, label="10x explicit")
    ax[0].set_xlabel("particles")
    ax[0].set_ylabel("ms per step to the accuracy")
    ax[0].set_title("twisted block, k = 1e5, dt = 1/30: accuracy against cost", fontsize=9)
    ax[0].legend(fontsize=6)
    ax[1].set_xlabel("particles")
    ax[1].set_ylabel("set-up [ms]")
    ax[1].set_title("set-up (factor, or matrix-free system)", fontsize=9)
    ax[1].legend(fontsize=7)
    save(fig, d, "sm_solvers.png", machine)


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--out"]
    d = args[0] if args else "."
    for f in (stability, energy, accuracy, explicit_cost, implicit_scaling, cantilever, solvers):
        f(d)
