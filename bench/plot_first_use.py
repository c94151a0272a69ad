#!/usr/bin/env python3
"""Tables and a chart of bench_first_use (and its libigl peer) from OUT/first_use.csv:
OUT/first_use.md (markdown tables) and OUT/first_use.png (default threads over one
thread, idle and busy, per scene; the bars at 1.10 and 1.25).

    python3 bench/plot_first_use.py --out DIR
"""
import argparse
import csv
import os


def read(path):
    with open(path) as f:
        comment = f.readline().lstrip("# ").strip()
        return comment, list(csv.DictReader(f))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    path = os.path.join(args.out, "first_use.csv")
    if not os.path.exists(path):
        return
    machine, rows = read(path)
    by = {(r["kind"], r["scene"], r["load"], r["threads"]): r for r in rows}
    keys = list(dict.fromkeys((r["kind"], r["scene"], int(r["vertices"])) for r in rows))
    lines = [f"Machine: {machine}. Medians of {rows[0]['repeats']} fresh processes each, default threading and one "
             "thread interleaved; busy: one spin loop per core. ARAP: compute() and a 10-iteration solve(); "
             "shape matching (explicit, lattice clusters): compute() and 10 steps.", "",
             "| kind | scene | n | compute, 1 thread | default / 1 thread (idle) | (busy) | solve, 1 thread | default / 1 thread (idle) | (busy) |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    ratios = []
    for kind, scene, n in keys:
        cells = []
        for col in ("compute_s", "solve_s"):
            one = float(by[(kind, scene, "idle", "1")][col])
            idle = float(by[(kind, scene, "idle", "default")][col]) / one
            busy = float(by[(kind, scene, "busy", "default")][col]) / float(by[(kind, scene, "busy", "1")][col])
            cells += [f"{one * 1e3:.1f} ms", f"{idle:.3f}", f"{busy:.3f}"]
            ratios.append((f"{kind} {scene} {col[:-2]}", idle, busy))
        lines.append(f"| {'ARAP' if kind == 'arap' else 'shape matching'} | {scene} | {n} | " + " | ".join(cells) + " |")
    worst_idle = max(r[1] for r in ratios)
    worst_busy = max(r[2] for r in ratios)
    lines += ["", f"Worst default / one thread: {worst_idle:.3f} idle (bar 1.10), {worst_busy:.3f} busy (bar 1.25)."]
    peer = os.path.join(args.out, "first_use_vs_igl.csv")
    if os.path.exists(peer):
        with open(peer) as f:
            header = f.readline().strip()
            prow = list(csv.DictReader(f))
        lines += ["", f"Against libigl, cold, default options, same run ({header}):", "",
                  "| scene | n | libigl precompute | ours | ratio | libigl 10 iterations | ours | ratio |",
                  "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
        for r in prow:
            if r["igl_precompute_s"] == "nan":
                lines.append(f"| {r['scene']} | {r['vertices']} | fails (a component without handles) | "
                             f"{float(r['ours_default_compute_s']) * 1e3:.1f} ms | | fails | "
                             f"{float(r['ours_default_solve_s']) * 1e3:.1f} ms | |")
                continue
            lines.append(f"| {r['scene']} | {r['vertices']} | {float(r['igl_precompute_s']) * 1e3:.1f} ms | "
                         f"{float(r['ours_default_compute_s']) * 1e3:.1f} ms | {float(r['precompute_ratio_default']):.2f}x | "
                         f"{float(r['igl_solve_s']) * 1e3:.1f} ms | {float(r['ours_default_solve_s']) * 1e3:.1f} ms | "
                         f"{float(r['solve_ratio_default']):.2f}x |")
    with open(os.path.join(args.out, "first_use.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(figsize=(10, 0.28 * len(ratios) + 1.5))
    y = range(len(ratios))
    ax.barh([i - 0.2 for i in y], [r[1] for r in ratios], height=0.4, label="idle")
    ax.barh([i + 0.2 for i in y], [r[2] for r in ratios], height=0.4, label="one busy spin loop per core")
    ax.axvline(1.10, color="C0", ls="--", lw=1)
    ax.axvline(1.25, color="C1", ls="--", lw=1)
    ax.axvline(1.0, color="k", lw=0.8)
    ax.set_yticks(list(y))
    ax.set_yticklabels([r[0] for r in ratios], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("default threading / one thread (fresh process; < 1 is faster)")
    ax.set_title("What a user sees first: default threads against one thread", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "first_use.png"), dpi=110)


if __name__ == "__main__":
    main()
