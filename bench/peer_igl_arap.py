#!/usr/bin/env python3
"""libigl peer for bench_arap: runs igl.arap_* (SPOKES_AND_RIMS) on the scenes
that bench_arap wrote into --out DIR (same mesh, handles, start U = V and
iteration count), and evaluates both results with one independent numpy
spokes-and-rims energy, so that the comparison does not depend on either
library's normalisation. Where the bench wrote a converged shape, it also
probes which fixed point is the energy's minimum: libigl, an independent
double-precision local-global iteration (SpokesAndRims.step) and the same
with libigl's rotation fits as arap_solve makes them (single precision, on
its rest-by-deformed covariance layout), each started at our shape.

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
import scipy.sparse.linalg as spl

from peer_igl_fit_rotations import stack, unstack


def load(base, name, dtype, cols):
    a = np.fromfile(f"{base}_{name}.bin", dtype=dtype)
    return a.reshape(-1, cols) if cols > 1 else a


def closest_rotations(M):
    U, _, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt))
    U[:, :, 2] *= d[:, None]
    return U @ Vt


def igl_single_precision_rotations(M):
    """What igl::arap_solve does with per-cell covariances M (n x 3 x 3,
    deformed by rest edges): normalise by the largest entry and call
    fit_rotations(S, single_precision=True) on its stack of M_r^T (the rest
    by deformed covariance that its CSM builds)."""
    S = stack(M)
    return unstack(igl.fit_rotations(S / np.abs(S).max(), True))


class SpokesAndRims:
    """The spokes-and-rims energy (Chao et al. 2010) of rest mesh V, F,
    written independently of both libraries: every triangle edge, weighted by
    cot(opposite)/2, in the cells of the triangle's three corners, with
    optimal per-vertex rotations. step() is one double-precision
    local-global iteration on it (L = 3 x cotangent Laplacian), a reference
    for which shape is the energy's fixed point."""

    EDGES = [(1, 2), (2, 0), (0, 1)]  # edge k is opposite corner k

    def __init__(self, V, F):
        self.V, self.F, self.n = V, F, V.shape[0]
        self.e = np.stack([V[F[:, a]] - V[F[:, b]] for a, b in self.EDGES], axis=1)  # F x 3 x 3
        self.w = np.empty((F.shape[0], 3))
        for k, (a, b) in enumerate(self.EDGES):
            u, v = V[F[:, a]] - V[F[:, k]], V[F[:, b]] - V[F[:, k]]
            self.w[:, k] = 0.5 * np.einsum("ij,ij->i", u, v) / np.linalg.norm(np.cross(u, v), axis=1)
        self.inc = sp.csr_matrix((np.ones(F.size), (F.ravel(), np.repeat(np.arange(F.shape[0]), 3))),
                                 shape=(self.n, F.shape[0]))

    def differences(self, U):
        return np.stack([U[self.F[:, a]] - U[self.F[:, b]] for a, b in self.EDGES], axis=1)

    def rotations(self, U, fit=closest_rotations):
        Mf = np.einsum("fk,fki,fkj->fij", self.w, self.differences(U), self.e).reshape(-1, 9)
        return fit(np.asarray(self.inc @ Mf).reshape(self.n, 3, 3))

    def energy(self, U):
        d, R = self.differences(U), self.rotations(U)
        E = 0.0
        for m in range(3):
            Re = np.einsum("fij,fkj->fki", R[self.F[:, m]], self.e)
            E += float(np.sum(self.w * np.sum((d - Re) ** 2, axis=2)))
        return E

    def prepare_steps(self, handles, targets):
        rows, cols, vals = [], [], []
        for k, (a, b) in enumerate(self.EDGES):
            for p, q, sign in [(a, a, 1), (b, b, 1), (a, b, -1), (b, a, -1)]:
                rows.append(self.F[:, p]), cols.append(self.F[:, q]), vals.append(3 * sign * self.w[:, k])
        L = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(self.n, self.n))
        free = np.ones(self.n, bool)
        free[handles] = False
        self.free, self.handles, self.targets = np.where(free)[0], handles, targets
        self.bfix = L[self.free][:, handles] @ targets
        self.factor = spl.splu(L[self.free][:, self.free].tocsc())

    def step(self, U, fit=closest_rotations):
        R = self.rotations(U, fit)
        Rt = R[self.F[:, 0]] + R[self.F[:, 1]] + R[self.F[:, 2]]
        B = np.zeros((self.n, 3))
        for k, (a, b) in enumerate(self.EDGES):
            r = self.w[:, k, None] * np.einsum("fij,fj->fi", Rt, self.e[:, k])
            np.add.at(B, self.F[:, a], r)
            np.add.at(B, self.F[:, b], -r)
        Un = U.copy()
        Un[self.handles] = self.targets
        Un[self.free] = self.factor.solve(B[self.free] - self.bfix)
        return Un


PROBE = 2000  # iterations of the fixed-point probe from our converged shape
PROBE_COLUMNS = ["igl_from_ours_moved_over_diag", "igl_from_ours_first_energy_rise",
                 "reference_from_ours_moved_over_diag", "reference_single_rotations_moved_over_diag",
                 "reference_single_rotations_to_igl_over_diag", "igl_rotation_fit_max_error_at_ours"]


def probe(terms, V, b, P, ours, diag, data):
    """Whose fixed point is the energy's minimum: PROBE iterations from our
    converged shape `ours` by libigl (`data` precomputed for V, b), by the
    reference local-global, and by the reference with libigl's rotation fits
    (single precision, as arap_solve calls them). Returns PROBE_COLUMNS."""
    ec_ours = terms.energy(ours)
    data.max_iter = 1
    U1 = igl.arap_solve(P, data, ours)
    rise = terms.energy(U1) - ec_ours
    data.max_iter = PROBE - 1
    U_probe = igl.arap_solve(P, data, U1)
    terms.prepare_steps(b, P)
    ref, ref_single = ours, ours
    for _ in range(PROBE):
        ref = terms.step(ref)
        ref_single = terms.step(ref_single, igl_single_precision_rotations)
    # How far libigl's fits are from the exact rotations at our shape (largest entry difference).
    fit_error = np.abs(terms.rotations(ours, igl_single_precision_rotations) - terms.rotations(ours)).max()
    moved = [np.abs(U - ours).max() / diag for U in (U_probe, ref, ref_single)]
    return [float(moved[0]), float(rise), float(moved[1]), float(moved[2]),
            float(np.abs(ref_single - U_probe).max() / diag), float(fit_error)]


def load_scene(out, name):
    base = os.path.join(out, "scene_" + name)
    V = load(base, "V", np.float64, 3)
    F = load(base, "F", np.int32, 3).astype(np.int64)
    return base, V, F, load(base, "h", np.int32, 1), load(base, "P", np.float64, 3)


def refresh_probe(out):
    """--probe-only: recomputes the probe columns of an existing
    OUT/igl_results.csv (deterministic, no timing) and keeps the others."""
    path = os.path.join(out, "igl_results.csv")
    with open(path) as f:
        comment = f.readline()
        rows = list(csv.DictReader(f))
    with open(os.path.join(out, "arap_scenes.csv")) as f:
        names = [s["name"] for s in csv.DictReader(f)]
    for r, name in zip(rows, names):
        if int(r["converged_iterations"]) <= 0:
            r.update({c: "nan" for c in PROBE_COLUMNS})
            continue
        base, V, F, b, P = load_scene(out, name)
        data = igl.ARAPData()
        data.energy = igl.ARAP_ENERGY_TYPE_SPOKES_AND_RIMS
        igl.arap_precomputation(V, F, 3, b, data)
        diag = np.linalg.norm(V.max(axis=0) - V.min(axis=0))
        r.update(zip(PROBE_COLUMNS, probe(SpokesAndRims(V, F), V, b, P, load(base, "Uconv", np.float64, 3), diag, data)))
        print(name, {c: r[c] for c in PROBE_COLUMNS}, flush=True)
    header = [c for c in rows[0] if c not in PROBE_COLUMNS] + PROBE_COLUMNS
    with open(path, "w", newline="") as f:
        f.write(comment.rstrip("\n") + "; probe columns recomputed by --probe-only\n")
        w = csv.DictWriter(f, fieldnames=header, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    # run_all.sh passes its size flag to every peer; the sizes come from the scenes the bench wrote.
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--history-iterations", type=int, default=0, help="0: by size")
    ap.add_argument("--probe-only", action="store_true",
                    help="only recompute the fixed-point probe columns of an existing igl_results.csv")
    args = ap.parse_args()
    if args.probe_only:
        refresh_probe(args.out)
        return
    machine = f"{platform.processor() or platform.machine()}; python {platform.python_version()}; libigl (PyPI)"
    res = open(os.path.join(args.out, "igl_results.csv"), "w", newline="")
    his = open(os.path.join(args.out, "igl_history.csv"), "w", newline="")
    res.write(f"# {machine}\n")
    his.write(f"# {machine}\n")
    rw, hw = csv.writer(res), csv.writer(his)
    rw.writerow(["mesh", "vertices", "precompute_s", "iteration_s", "K", "energy_after_K_igl", "energy_after_K_ours",
                 "converged_iterations", "converged_max_diff_over_diag", "igl_moved_last_half_over_diag",
                 "energy_converged_igl", "energy_converged_ours"] + PROBE_COLUMNS)
    hw.writerow(["mesh", "vertices", "iteration", "time_s", "energy"])
    with open(os.path.join(args.out, "arap_scenes.csv")) as f:
        scenes = list(csv.DictReader(f))
    for s in scenes:
        base, V, F, b, P = load_scene(args.out, s["name"])
        UK = load(base, "UK", np.float64, 3)
        K = int(s["K"])
        n = V.shape[0]
        terms = SpokesAndRims(V, F)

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
        e_igl, e_ours = terms.energy(U), terms.energy(UK)

        conv_iters = int(s["converged_iterations"])
        # Converged shapes: libigl runs the bench's count in two halves, so
        # that it also says how far its own shape still moved in the second.
        diff = moved = ec_igl = ec_ours = float("nan")
        probe_cols = [float("nan")] * len(PROBE_COLUMNS)
        if conv_iters > 0:
            data.max_iter = conv_iters // 2
            U_half = igl.arap_solve(P, data, V)
            Uc = igl.arap_solve(P, data, U_half)
            ours = load(base, "Uconv", np.float64, 3)
            diag = np.linalg.norm(V.max(axis=0) - V.min(axis=0))
            diff = float(np.abs(Uc - ours).max() / diag)
            moved = float(np.abs(Uc - U_half).max() / diag)
            ec_igl, ec_ours = terms.energy(Uc), terms.energy(ours)
            probe_cols = probe(terms, V, b, P, ours, diag, data)
        rw.writerow([s["name"].split("_")[0], n, pre, it, K, e_igl, e_ours, conv_iters, diff, moved, repr(ec_igl),
                     repr(ec_ours)] + probe_cols)
        res.flush()
        print(f"{s['name']}: libigl precompute {pre:.4f} s, {1e3 * it:.3f} ms/iteration; energy after {K}: "
              f"libigl {e_igl:.6g}, ours {e_ours:.6g}; converged diff/diag {diff:.2e} (libigl moved {moved:.2e} "
              f"in its last {conv_iters // 2}), energy libigl {ec_igl:.15g}, ours {ec_ours:.15g}", flush=True)
        if conv_iters > 0:
            print("  from our converged shape, %d iterations: libigl moves %.2e of the diagonal (its first raises "
                  "the energy by %.3e), the reference %.2e, the reference with libigl's rotation fits %.2e, to %.1e "
                  "of libigl's end (the fits differ from the exact rotations by up to %.1e there)"
                  % (PROBE, *probe_cols), flush=True)

        # Energy against wall time: one iteration per call, continuing from U.
        hn = args.history_iterations or (200 if n <= 20000 else 30 if n <= 200000 else 5)
        data.max_iter = 1
        U, t = V.copy(), 0.0
        for i in range(hn):
            t0 = time.perf_counter()
            U = igl.arap_solve(P, data, U)
            t += time.perf_counter() - t0
            hw.writerow([s["name"].split("_")[0], n, i + 1, t, terms.energy(U)])
        his.flush()


if __name__ == "__main__":
    main()
