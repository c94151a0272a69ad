#!/usr/bin/env python3
"""Peer point for bench_procrustes: libigl's fit_rotations (PyPI `libigl`).

Reads OUT/procrustes_inputs.bin written by bench_procrustes (11 doubles per
matrix: class index, M row-major, tr_opt/|M|_F from the long-double
reference), times igl.fit_rotations on each class's whole stack (batch, one
call; median of repeats; ns per rotation), measures the same errors as the
bench and writes OUT/procrustes_igl.csv in the bench's CSV columns.

libigl's layout: S is (3n) by 3 with row i of matrix r at row i*n + r
(interleaved, as in its ARAP code); R is 3 by 3n with block r at columns
3r..3r+2; block r is the closest rotation to S_r^T, so S_r = M_r^T. Both are
checked below on known rotations before timing. Run with the pyenv `python3` (has libigl + numpy). When igl is not
installed this prints a note and writes nothing (the chart then omits it).
"""
import argparse
import os
import platform
import statistics
import sys
import time

import numpy as np

CLASSES = ["gaussian", "near_rotation", "stretch", "negdet", "negdet_equal", "rank2", "rank1", "zero",
           "near_equal", "tiny", "huge", "exact_rotation", "pi_rotation", "reflection", "nonfinite"]


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def stack(M):
    """n x 3 x 3 matrices M_r -> libigl's interleaved (3n) x 3 stack of M_r^T."""
    return np.ascontiguousarray(np.transpose(np.transpose(M, (0, 2, 1)), (1, 0, 2)).reshape(-1, 3))


def unstack(R):
    """libigl's 3 x 3n rotations -> n x 3 x 3."""
    return np.ascontiguousarray(np.transpose(R.reshape(3, -1, 3), (1, 0, 2)))


def errors(M, R, ref):
    """Worst orthogonality, |det - 1|, suboptimality; failures above `bar`."""
    eye = np.eye(3)
    with np.errstate(invalid="ignore"):  # NaN results are counted below
        orth = np.linalg.norm(np.einsum("nji,njk->nik", R, R) - eye, axis=(1, 2))
        det = np.abs(np.linalg.det(R) - 1)
    fro = np.linalg.norm(M, axis=(1, 2))
    finite = np.isfinite(M).all(axis=(1, 2)) & (fro > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        tr = np.einsum("nij,nij->n", R, M) / np.where(finite, fro, 1)
    sub = np.where(finite, np.maximum(ref - tr, 0), 0)
    # a non-finite result counts as an infinite error
    orth, det, sub = (np.where(np.isfinite(x), x, np.inf) for x in (orth, det, sub))
    return orth, det, sub


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=".", help="folder with procrustes_inputs.bin; CSV goes there")
    # run_all.sh passes its size flag to every peer; the sizes come from the scenes the bench wrote.
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--repeats", type=int, default=11)
    args = ap.parse_args()
    try:
        import igl  # noqa: F401
    except ImportError:
        print("note: libigl (PyPI `libigl`) is not installed for", sys.executable, "- peer skipped")
        return 0
    import igl
    path = os.path.join(args.out, "procrustes_inputs.bin")
    if not os.path.exists(path):
        print("note:", path, "missing - run bench_procrustes --out", args.out, "first")
        return 1
    rec = np.fromfile(path, dtype=np.float64).reshape(-1, 11)

    # layout/convention check on three known rotations
    Q = np.stack([rot_z(0.3), rot_x(0.7), rot_z(-1.1) @ rot_x(0.4)])
    if np.abs(unstack(igl.fit_rotations(stack(Q), False)) - Q).max() > 1e-12:
        print("error: libigl fit_rotations layout/convention not as expected")
        return 1

    out = os.path.join(args.out, "procrustes_igl.csv")
    with open(out, "w") as f:
        f.write("# %s; python %s; libigl fit_rotations (batch, one call per class)\n"
                % (platform.processor() or platform.machine(), platform.python_version()))
        f.write("scalar,dim,method,input,ns_per_rotation,worst_orth,worst_det,worst_subopt,failures,count\n")
        for k, name in enumerate(CLASSES):
            rows = rec[rec[:, 0] == k]
            if len(rows) == 0:
                continue
            M = rows[:, 1:10].reshape(-1, 3, 3)
            ref = rows[:, 10]
            S = stack(M)
            for single in (False, True):
                times = []
                R = None
                for _ in range(args.repeats):
                    t0 = time.perf_counter()
                    Rs = igl.fit_rotations(S, single)
                    times.append(time.perf_counter() - t0)
                    R = Rs
                R = unstack(R)
                orth, det, sub = errors(M, R, ref)
                bar = 1e-5 if single else 1e-13
                worst = np.maximum(np.maximum(orth, det), sub)
                fails = int(np.sum(~(worst <= bar)))
                method = "igl_fit_rotations_single" if single else "igl_fit_rotations"
                ns = 1e9 * statistics.median(times) / len(M)
                f.write("double,3,%s,%s,%.6g,%.6g,%.6g,%.6g,%d,%d\n"
                        % (method, name, ns, orth.max(), det.max(), sub.max(), fails, len(M)))
    print("wrote", out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
