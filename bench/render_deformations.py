#!/usr/bin/env python3
"""Renders before-and-after pictures of what deform does, with the command-line tools.

- render_arap_<mesh>.png: rest pose and an ARAP bend and twist (deform-arap: bottom 15% fixed,
  top 15% moved by a quarter of the diagonal and turned 45 degrees about y) of spot and the
  teapot from ../shared/meshes, or of a generated tube when ../shared is absent;
- render_drop_<mesh>.png: frames of the same mesh dropped on the ground as a shape-matching soft
  body (deform-drop, default options).

Usage: render_deformations.py --bin BUILD/apps [--meshes DIR] [--out DIR]
Needs matplotlib (Debian: python3-matplotlib); flat shading, painter's order.
"""
import argparse
import math
import os
import subprocess
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402


def read_obj(path):
    verts, faces = [], []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                verts.append(tuple(float(c) for c in parts[1:4]))
            elif parts[0] == "f":
                idx = [int(p.split("/")[0]) for p in parts[1:]]
                idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
                for k in range(1, len(idx) - 1):
                    faces.append((idx[0], idx[k], idx[k + 1]))
    return verts, faces


def write_tube(path, rings=40, around=32, radius=0.15, length=1.0):
    with open(path, "w") as f:
        for r in range(rings + 1):
            y = length * r / rings
            for a in range(around):
                t = 2 * math.pi * a / around
                f.write(f"v {radius * math.cos(t):.9g} {y:.9g} {radius * math.sin(t):.9g}\n")
        for r in range(rings):
            for a in range(around):
                i0 = r * around + a + 1
                i1 = r * around + (a + 1) % around + 1
                j0, j1 = i0 + around, i1 + around
                f.write(f"f {i0} {j0} {i1}\nf {i1} {j0} {j1}\n")


def shaded_collection(verts, faces, color):
    light = (0.4, 0.8, 0.45)
    norm = math.sqrt(sum(c * c for c in light))
    light = tuple(c / norm for c in light)
    polys, colors = [], []
    for a, b, c in faces:
        p, q, r = verts[a], verts[b], verts[c]
        u = (q[0] - p[0], q[1] - p[1], q[2] - p[2])
        v = (r[0] - p[0], r[1] - p[1], r[2] - p[2])
        n = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
        ln = math.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2) or 1.0
        lam = abs(sum(n[k] * light[k] for k in range(3))) / ln
        s = 0.35 + 0.65 * lam
        # matplotlib's z axis is up: draw (x, z, y) so the mesh's y is up
        polys.append([(p[0], p[2], p[1]), (q[0], q[2], q[1]), (r[0], r[2], r[1])])
        colors.append((color[0] * s, color[1] * s, color[2] * s))
    return Poly3DCollection(polys, facecolors=colors, edgecolors="none")


def draw(ax, verts, faces, box, title, color):
    ax.add_collection3d(shaded_collection(verts, faces, color))
    lo, hi = box
    c = [(lo[k] + hi[k]) / 2 for k in range(3)]
    h = max(hi[k] - lo[k] for k in range(3)) / 2
    ax.set_xlim(c[0] - h, c[0] + h)
    ax.set_ylim(c[2] - h, c[2] + h)
    ax.set_zlim(c[1] - h, c[1] + h)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=15, azim=-60)
    ax.set_axis_off()
    ax.set_title(title, fontsize=10)


def bounds(vert_sets):
    lo = [min(v[k] for vs in vert_sets for v in vs) for k in range(3)]
    hi = [max(v[k] for vs in vert_sets for v in vs) for k in range(3)]
    return lo, hi


def run(cmd):
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {done.stderr.strip() or done.stdout.strip()}")
    return done.stdout + done.stderr  # the tools report on stderr


def render_arap(bin_dir, mesh, name, out, work):
    verts, faces = read_obj(mesh)
    lo, hi = bounds([verts])
    diag = math.sqrt(sum((hi[k] - lo[k]) ** 2 for k in range(3)))
    deformed = os.path.join(work, f"{name}_arap.obj")
    log = run([os.path.join(bin_dir, "deform-arap"), mesh, "--fix", "y<0.15", "--move", "y>0.85",
               "--by", f"0,0,{diag / 4:.9g}", "--rotate", "0,1,0,45", "-o", deformed])
    moved, _ = read_obj(deformed)
    box = bounds([verts, moved])
    fig = plt.figure(figsize=(8, 4.2))
    draw(fig.add_subplot(1, 2, 1, projection="3d"), verts, faces, box, f"{name}: rest", (0.75, 0.75, 0.8))
    draw(fig.add_subplot(1, 2, 2, projection="3d"), moved, faces, box,
         f"{name}: ARAP, top moved D/4 and turned 45 deg", (0.9, 0.6, 0.35))
    fig.tight_layout()
    path = os.path.join(out, f"render_arap_{name}.png")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    last = log.strip().splitlines()[-1] if log.strip() else ""
    print(f"[render] {path} ({last})", file=sys.stderr)


def render_drop(bin_dir, mesh, name, out, work):
    verts, faces = read_obj(mesh)
    frames_dir = os.path.join(work, f"{name}_drop")
    os.makedirs(frames_dir, exist_ok=True)
    run([os.path.join(bin_dir, "deform-drop"), mesh, "-o", frames_dir, "--ground", "--frames", "60"])
    picks = [0, 20, 30, 59]
    frames = [read_obj(os.path.join(frames_dir, f"frame_{k:04d}.obj"))[0] for k in picks]
    box = bounds(frames)
    fig = plt.figure(figsize=(12, 3.4))
    for i, (k, vs) in enumerate(zip(picks, frames)):
        draw(fig.add_subplot(1, len(picks), i + 1, projection="3d"), vs, faces, box,
             f"{name} dropped: frame {k}", (0.45, 0.7, 0.5))
    fig.tight_layout()
    path = os.path.join(out, f"render_drop_{name}.png")
    fig.savefig(path, dpi=80)
    plt.close(fig)
    print(f"[render] {path}", file=sys.stderr)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", required=True, help="folder with deform-arap and deform-drop")
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--meshes", default=os.path.join(here, "..", "..", "shared", "meshes"))
    ap.add_argument("--out", default=os.path.join(here, "..", "docs", "results"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    with tempfile.TemporaryDirectory() as work:
        meshes = [(os.path.join(args.meshes, f"{n}.obj"), n) for n in ("spot", "teapot")]
        meshes = [(p, n) for p, n in meshes if os.path.isfile(p)]
        if not meshes:
            print(f"[render] {args.meshes} has no spot.obj or teapot.obj: rendering a generated tube",
                  file=sys.stderr)
            tube = os.path.join(work, "tube.obj")
            write_tube(tube)
            meshes = [(tube, "tube")]
        for path, name in meshes:
            render_arap(args.bin, path, name, args.out, work)
        render_drop(args.bin, meshes[0][0], meshes[0][1], args.out, work)


if __name__ == "__main__":
    main()
