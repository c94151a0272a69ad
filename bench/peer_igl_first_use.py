#!/usr/bin/env python3
"""libigl peer for bench_first_use: on the ARAP scenes of OUT/first_use.csv,
one igl.arap_precomputation and one 10-iteration igl.arap_solve
(SPOKES_AND_RIMS, deform-arap's first example as handles), each in a fresh
python process (the import is not timed), 5 processes a scene (median). The
generated scenes' meshes come from `bench_first_use --dump`.

    python3 bench/peer_igl_first_use.py --out DIR [--bench BUILD/bench/bench_first_use]

Writes DIR/igl_first_use.csv and DIR/first_use_vs_igl.csv (ours with the
default options and one thread, idle machine, against libigl, same run).
"""
import argparse
import csv
import os
import platform
import statistics
import subprocess
import sys
import tempfile

REPEATS = 5
ITERATIONS = 10
SHARED = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", "..", "shared", "meshes"))

CHILD = r"""
import sys, time
import numpy as np
import igl
V, F = igl.read_triangle_mesh(sys.argv[1])
V = np.ascontiguousarray(V, dtype=np.float64); F = np.ascontiguousarray(F, dtype=np.int64)
lo, hi = V.min(axis=0), V.max(axis=0)
axis = 1 if hi[1] - lo[1] >= hi[0] - lo[0] else 0
t = (V[:, axis] - lo[axis]) / (hi[axis] - lo[axis])
fixed, moved = np.nonzero(t < 0.15)[0], np.nonzero(t > 0.85)[0]
b = np.concatenate([fixed, moved]).astype(np.int64)
c = V[moved].mean(axis=0)
a = np.pi / 4
R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
P = np.vstack([V[fixed], (V[moved] - c) @ R.T + c + np.array([0, 0, 0.25 * np.linalg.norm(hi - lo)])])
t0 = time.perf_counter()
data = igl.ARAPData()
data.energy = igl.ARAP_ENERGY_TYPE_SPOKES_AND_RIMS
data.max_iter = int(sys.argv[2])
try:
    igl.arap_precomputation(V, F, 3, b, data)
except RuntimeError as e:  # a component without handles, unreferenced vertices: a singular system
    print(f"{len(V)},nan,nan")
    sys.exit(0)
t1 = time.perf_counter()
U = igl.arap_solve(P, data, V.copy())
t2 = time.perf_counter()
print(f"{len(V)},{t1 - t0:.6g},{t2 - t1:.6g}")
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--bench", default=os.path.join("build-bench", "bench", "bench_first_use"))
    args = ap.parse_args()
    ours_path = os.path.join(args.out, "first_use.csv")
    if not os.path.exists(ours_path):
        print("peer_igl_first_use: no first_use.csv in", args.out, "(run bench_first_use first)", file=sys.stderr)
        return
    with open(ours_path) as f:
        machine = f.readline().strip()
        ours = [r for r in csv.DictReader(f) if r["kind"] == "arap" and r["load"] == "idle"]
    scenes = list(dict.fromkeys(r["scene"] for r in ours))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for scene in scenes:
            path = os.path.join(SHARED, scene)
            if ":" in scene:
                path = os.path.join(tmp, scene.replace(":", "_") + ".obj")
                subprocess.run([args.bench, "--dump", scene, path], check=True)
            pre, sol = [], []
            n = 0
            for repeat in range(REPEATS):
                out = subprocess.run([sys.executable, "-c", CHILD, path, str(ITERATIONS)], check=True,
                                     capture_output=True, text=True).stdout.strip().splitlines()[-1]
                n, p, s = out.split(",")
                pre.append(float(p))
                sol.append(float(s))
                if p == "nan":  # it fails the same way every time
                    break
            rows.append((scene, int(n), statistics.median(pre), statistics.median(sol)))
            note = "  (arap_precomputation failed)" if rows[-1][2] != rows[-1][2] else ""
            print(f"igl {scene:28s} {int(n):8d}  precompute {rows[-1][2]:.4f} s  solve {rows[-1][3]:.4f} s{note}", flush=True)
    peer = f"{platform.processor() or platform.machine()}; python {platform.python_version()}; libigl (PyPI)"
    with open(os.path.join(args.out, "igl_first_use.csv"), "w", newline="") as f:
        f.write(f"# {peer}\n")
        w = csv.writer(f)
        w.writerow(["scene", "vertices", "precompute_s", "solve_s", "iterations", "repeats"])
        for r in rows:
            w.writerow([*r, ITERATIONS, REPEATS])
    by = {(r["scene"], r["threads"]): r for r in ours}
    with open(os.path.join(args.out, "first_use_vs_igl.csv"), "w", newline="") as f:
        f.write(f"{machine}; peer: {peer}\n")
        w = csv.writer(f)
        w.writerow(["scene", "vertices", "igl_precompute_s", "igl_solve_s", "ours_default_compute_s", "ours_default_solve_s",
                    "ours_1t_compute_s", "ours_1t_solve_s", "precompute_ratio_default", "solve_ratio_default"])
        print(f"{'scene':28s} {'n':>8s} {'igl/ours precompute':>20s} {'igl/ours per iteration':>23s}")
        for scene, n, p, s in rows:
            d, o = by[(scene, "default")], by[(scene, "1")]
            rp, rs = p / float(d["compute_s"]), s / float(d["solve_s"])
            w.writerow([scene, n, p, s, d["compute_s"], d["solve_s"], o["compute_s"], o["solve_s"], f"{rp:.3f}", f"{rs:.3f}"])
            print(f"{scene:28s} {n:8d} {rp:20.2f} {rs:23.2f}")


if __name__ == "__main__":
    main()
