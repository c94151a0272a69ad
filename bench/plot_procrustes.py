#!/usr/bin/python3
"""Speed vs accuracy of the closest-rotation methods, one panel per input class.

Reads OUT/procrustes.csv (bench_procrustes) and, when present,
OUT/procrustes_igl.csv (bench/peer_igl_fit_rotations.py); draws ns per
rotation against the worst error (max of orthogonality, |det - 1| and
suboptimality), log-log, one point per method (3D; double, plus the float
SIMD batch), and writes OUT/procrustes_speed_accuracy.png.
Run with /usr/bin/python3 (Debian's, which has matplotlib).
"""
import argparse
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

FLOOR = 1e-17  # exact (0) errors are drawn here


def read(path):
    with open(path) as f:
        lines = [l for l in f if not l.startswith("#")]
    return list(csv.DictReader(lines))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=".", help="folder with procrustes.csv; the PNG goes there")
    args = ap.parse_args()
    rows = read(os.path.join(args.out, "procrustes.csv"))
    igl_path = os.path.join(args.out, "procrustes_igl.csv")
    if os.path.exists(igl_path):
        rows += read(igl_path)
    else:
        print("note: %s missing: chart without the libigl peer" % igl_path)
    pts = [r for r in rows if r["dim"] == "3" and (r["scalar"] == "double" or r["method"] == "FastBatch")]
    classes = list(dict.fromkeys(r["input"] for r in pts))
    labels = list(dict.fromkeys("%s (%s)" % (r["method"], r["scalar"]) for r in pts))
    markers = "os^vD<>phH*xP+1234"
    cmap = plt.get_cmap("tab20")
    style = {l: (markers[i % len(markers)], cmap(i % 20)) for i, l in enumerate(labels)}
    ncol = 4
    nrow = math.ceil(len(classes) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.4 * nrow), squeeze=False)
    for ax, cls in zip(axes.flat, classes):
        for r in (r for r in pts if r["input"] == cls):
            err = max(float(r["worst_orth"]), float(r["worst_det"]), float(r["worst_subopt"]))
            if not math.isfinite(err):
                err = 1e3  # NaN/Inf output: drawn at the right edge
            label = "%s (%s)" % (r["method"], r["scalar"])
            m, c = style[label]
            fails = int(r["failures"])
            ax.scatter(max(err, FLOOR), float(r["ns_per_rotation"]), marker=m, color=c, s=40,
                       edgecolors="red" if fails else "none", linewidths=1.2)
        ax.axvline(1e-13, color="gray", lw=0.8, ls="--")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(FLOOR / 3, 1e4)
        ax.set_title(cls, fontsize=10)
        ax.grid(True, which="major", alpha=0.3)
    for ax in axes.flat[len(classes):]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel("ns per rotation")
    for ax in axes[-1, :]:
        ax.set_xlabel("worst error")
    handles = [plt.Line2D([], [], ls="", marker=style[l][0], color=style[l][1], label=l) for l in labels]
    fig.legend(handles=handles, loc="lower right", fontsize=8, ncol=2, frameon=False)
    fig.suptitle("Closest rotation 3x3: speed vs worst error (dashed: 1e-13 double bar; red edge: failures)",
                 fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    png = os.path.join(args.out, "procrustes_speed_accuracy.png")
    fig.savefig(png, dpi=110)
    print("wrote", png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
