#!/usr/bin/python3
"""Charts for bench_arap + peer_igl_arap.py, from the CSVs in --out DIR:
  arap_energy_time_<mesh>_<n>.png: energy against wall time (ours plain,
      ours Anderson, ours L-BFGS, ours Nesterov, libigl), log-log;
  arap_iteration_time.png: time per iteration against mesh size (log-log).
Run with /usr/bin/python3 (matplotlib)."""
import argparse
import csv
import os
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def rows(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    hist = defaultdict(lambda: ([], []))
    for r in rows(os.path.join(a.out, "arap_history.csv")):
        h = hist[(r["mesh"], int(r["vertices"]), "ours " + r["method"])]
        h[0].append(float(r["time_s"]))
        h[1].append(float(r["energy"]))
    for r in rows(os.path.join(a.out, "igl_history.csv")):
        h = hist[(r["mesh"], int(r["vertices"]), "libigl")]
        h[0].append(float(r["time_s"]))
        h[1].append(float(r["energy"]))
    scenes = sorted({(m, n) for m, n, _ in hist})
    for m, n in scenes:
        plt.figure(figsize=(6, 4))
        for label in ("ours plain", "ours anderson", "ours lbfgs", "ours nesterov", "libigl"):
            if (m, n, label) in hist:
                t, e = hist[(m, n, label)]
                plt.loglog(t, e, label=label)
        plt.xlabel("wall time [s]")
        plt.ylabel("ARAP energy (note: libigl's evaluated with the numpy S&R energy)")
        plt.title(f"{m}, {n} vertices")
        plt.legend()
        plt.tight_layout()
        plt.savefig(os.path.join(a.out, f"arap_energy_time_{m}_{n}.png"), dpi=110)
        plt.close()

    per = defaultdict(dict)
    for r in rows(os.path.join(a.out, "arap_modes.csv")):
        per[(r["mesh"], r["mode"], "ours")][int(r["vertices"])] = float(r["iteration_s"])
        per[(r["mesh"], r["mode"], "floor")][int(r["vertices"])] = float(r["solve_floor_s"])
    for r in rows(os.path.join(a.out, "igl_results.csv")):
        per[(r["mesh"], "libigl", "libigl")][int(r["vertices"])] = float(r["iteration_s"])
    if per:
        # One panel per mesh; one colour per set-up, solid for a whole
        # iteration and dashed for its solve alone (the floor); libigl black.
        meshes = sorted({m for m, _, _ in per})
        modes = sorted({mode for _, mode, kind in per if kind != "libigl"})
        colour = {mode: f"C{i}" for i, mode in enumerate(modes)}
        fig, axes = plt.subplots(1, len(meshes), figsize=(5.5 * len(meshes), 4.5), sharey=True, squeeze=False)
        for ax, m in zip(axes[0], meshes):
            for (mm, mode, kind), d in sorted(per.items()):
                if mm != m:
                    continue
                ns = sorted(d)
                if kind == "libigl":
                    ax.loglog(ns, [d[n] for n in ns], marker="s", color="black", linewidth=2, label="libigl")
                else:
                    ax.loglog(ns, [d[n] for n in ns], marker="o" if kind == "ours" else ".",
                              linestyle="-" if kind == "ours" else "--", color=colour[mode],
                              label=f"ours, {mode}" if kind == "ours" else f"solve alone, {mode}")
            ax.set_title(m)
            ax.set_xlabel("vertices")
            ax.grid(True, which="major", alpha=0.3)
            ax.legend(fontsize=7)
        axes[0][0].set_ylabel("time per iteration [s] (plain local-global)")
        fig.tight_layout()
        fig.savefig(os.path.join(a.out, "arap_iteration_time.png"), dpi=110)
        plt.close()


if __name__ == "__main__":
    main()
