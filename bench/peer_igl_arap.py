#!/usr/bin/env python3
"""libigl peer for bench_arap: runs igl.arap_* (SPOKES_AND_RIMS) on the scenes
that bench_arap wrote into --out DIR (same mesh, handles, start U = V and
iteration count), and evaluates both results with one independent numpy
spokes-and-rims energy, so that the comparison does not depend on either
library's normalisation.

    python3 bench/peer_igl_arap.py --out DIR [--history-iterations N]

Writes DIR/igl_results.csv and DIR/igl_history.csv. Needs PyPI libigl 2.6.3,
numpy and scipy (the pyenv python3 on PATH).
"""
import argparse
import csv
import os
import platform
import time

import igl
import numpy as np
import scipy.sparse as sp


def load(base, name, dtype, cols):
    a = np.fromfile(f"{base}_{name}.bin", dtype=dtype)
    return a.reshape(-1, cols) if cols > 1 else a


def closest_rotations(M):
    U, _, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt))
    U[:, :, 2] *= d[:, None]
    return U @ Vt


def sr_energy(V, F, U):
    """Spokes-and-rims energy (Chao et al. 2010) with optimal per-vertex
    rotations: every triangle edge, weighted by cot(opposite)/2, in the cells
    of the triangle's three corners."""
    edges = [(1, 2), (2, 0), (0, 1)]
    e = np.stack([V[F[:, a]] - V[F[:, b]] for a, b in edges], axis=1)  # F x 3 x 3
    d = np.stack([U[F[:, a]] - U[F[:, b]] for a, b in edges], axis=1)
    w = np.empty((F.shape[0], 3))
    for k, (a, b) in enumerate(edges):
        u, v = V[F[:, a]] - V[F[:, k]], V[F[:, b]] - V[F[:, k]]
        w[:, k] = 0.5 * np.einsum("ij,ij->i", u, v) / np.linalg.norm(np.cross(u, v), axis=1)
    Mf = np.einsum("fk,fki,fkj->fij", w, d, e).reshape(-1, 9)
    n = V.shape[0]
    inc = sp.csr_matrix((np.ones(F.size), (F.ravel(), np.repeat(np.arange(F.shape[0]), 3))), shape=(n, F.shape[0]))
    R = closest_rotations(np.asarray(inc @ Mf).reshape(n, 3, 3))
    E = 0.0
    for m in range(3):
        Re = np.einsum("fij,fkj->fki", R[F[:, m]], e)
        E += float(np.sum(w * np.sum((d - Re) ** 2, axis=2)))
    return E


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    # run_all.sh passes its size flag to every peer; the sizes come from the scenes the bench wrote.
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--history-iterations", type=int, default=0, help="0: by size")
    args = ap.parse_args()
    machine = f"{platform.processor() or platform.machine()}; python {platform.python_version()}; libigl (PyPI)"
    res = open(os.path.join(args.out, "igl_results.csv"), "w", newline="")
    his = open(os.path.join(args.out, "igl_history.csv"), "w", newline="")
    res.write(f"# {machine}\n")
    his.write(f"# {machine}\n")
    rw, hw = csv.writer(res), csv.writer(his)
    rw.writerow(["mesh", "vertices", "precompute_s", "iteration_s", "K", "energy_after_K_igl", "energy_after_K_ours",
                 "converged_iterations", "converged_max_diff_over_diag", "igl_moved_last_half_over_diag",
                 "energy_converged_igl", "energy_converged_ours"])
    hw.writerow(["mesh", "vertices", "iteration", "time_s", "energy"])
    with open(os.path.join(args.out, "arap_scenes.csv")) as f:
        scenes = list(csv.DictReader(f))
    for s in scenes:
        base = os.path.join(args.out, "scene_" + s["name"])
        V = load(base, "V", np.float64, 3)
        F = load(base, "F", np.int32, 3).astype(np.int64)
        b = load(base, "h", np.int32, 1)
        P = load(base, "P", np.float64, 3)
        UK = load(base, "UK", np.float64, 3)
        K = int(s["K"])
        n = V.shape[0]

        # Medians over as many repeats as bench_arap takes for this size.
        reps = 5 if n <= 200000 else 1
        pres, its = [], []
        for _ in range(reps):
            data = igl.ARAPData()
            data.energy = igl.ARAP_ENERGY_TYPE_SPOKES_AND_RIMS
            data.max_iter = K
            t0 = time.perf_counter()
            igl.arap_precomputation(V, F, 3, b, data)
            pres.append(time.perf_counter() - t0)
        for _ in range(reps):
            t0 = time.perf_counter()
            U = igl.arap_solve(P, data, V)
            its.append((time.perf_counter() - t0) / K)
        pre, it = float(np.median(pres)), float(np.median(its))
        e_igl, e_ours = sr_energy(V, F, U), sr_energy(V, F, UK)

        conv_iters = int(s["converged_iterations"])
        # Converged shapes: libigl runs the bench's count in two halves, so
        # that it also says how far its own shape still moved in the second.
        diff = moved = ec_igl = ec_ours = float("nan")
        if conv_iters > 0:
            data.max_iter = conv_iters // 2
            U_half = igl.arap_solve(P, data, V)
            Uc = igl.arap_solve(P, data, U_half)
            ours = load(base, "Uconv", np.float64, 3)
            diag = np.linalg.norm(V.max(axis=0) - V.min(axis=0))
            diff = float(np.abs(Uc - ours).max() / diag)
            moved = float(np.abs(Uc - U_half).max() / diag)
            ec_igl, ec_ours = sr_energy(V, F, Uc), sr_energy(V, F, ours)
        rw.writerow([s["name"].split("_")[0], n, pre, it, K, e_igl, e_ours, conv_iters, diff, moved, repr(ec_igl),
                     repr(ec_ours)])
        res.flush()
        print(f"{s['name']}: libigl precompute {pre:.4f} s, {1e3 * it:.3f} ms/iteration; energy after {K}: "
              f"libigl {e_igl:.6g}, ours {e_ours:.6g}; converged diff/diag {diff:.2e} (libigl moved {moved:.2e} "
              f"in its last {conv_iters // 2}), energy libigl {ec_igl:.15g}, ours {ec_ours:.15g}", flush=True)

        # Energy against wall time: one iteration per call, continuing from U.
        hn = args.history_iterations or (200 if n <= 20000 else 30 if n <= 200000 else 5)
        data.max_iter = 1
        U, t = V.copy(), 0.0
        for i in range(hn):
            t0 = time.perf_counter()
            U = igl.arap_solve(P, data, U)
            t += time.perf_counter() - t0
            hw.writerow([s["name"].split("_")[0], n, i + 1, t, sr_energy(V, F, U)])
        his.flush()


if __name__ == "__main__":
    main()
