#!/usr/bin/env python3
"""Independent reference for the rightmost eigenvalues of a bundle's pencil.

Reads the bundle's matrix files with scipy (not with the project's reader),
builds the full index-2 pencil of the coupled system (seed paper, eq. 2.12),

    A = [[Az, G, 0], [G^T, 0, 0], [-Rw, 0, Ac]],   E = blkdiag(Mz, 0, Mc)

(unknowns: velocity, pressure, concentration), and runs ARPACK's shift-invert
mode (SuperLU factorizations) at shifts i*w for w in 0, STEP, ..., WMAX,
NEV eigenvalues each. Infinite eigenvalues of the singular E map to 0 under
shift-invert and are never among those returned. Prints one line per
eigenvalue found, "re im", rightmost first.

Usage: rightmost_arpack.py BUNDLE [WMAX=30] [STEP=5] [NEV=12]
"""
import json
import sys

import numpy as np
import scipy.io
import scipy.sparse as sp
import scipy.sparse.linalg as sla


def main():
    bundle = sys.argv[1]
    wmax = float(sys.argv[2]) if len(sys.argv) > 2 else 30.0
    step = float(sys.argv[3]) if len(sys.argv) > 3 else 5.0
    nev = int(sys.argv[4]) if len(sys.argv) > 4 else 12
    files = json.load(open(f"{bundle}/problem.json"))["matrices"]

    def read(key):
        if key not in files:
            return None
        return sp.csc_matrix(scipy.io.mmread(f"{bundle}/{files[key]}"))

    mz, az, g = read("Mz"), read("Az"), read("G")
    mc, ac, rw = read("Mc"), read("Ac"), read("Rw")
    nv, np_ = mz.shape[0], (g.shape[1] if g is not None else 0)
    nc = mc.shape[0] if mc is not None else 0
    zp = sp.csc_matrix((np_, np_))
    blocks_a = [[az, g, None], [g.T, zp, None], [None, None, None]]
    blocks_e = [[mz, None, None], [None, zp, None], [None, None, None]]
    if nc:
        blocks_a[2] = [-rw if rw is not None else None, None, ac]
        blocks_e[2][2] = mc
    else:
        blocks_a = [row[:2] for row in blocks_a[:2]]
        blocks_e = [row[:2] for row in blocks_e[:2]]
    a = sp.bmat(blocks_a, format="csc").astype(complex)
    e = sp.bmat(blocks_e, format="csc").astype(complex)
    found = []
    w = 0.0
    while w <= wmax + 1e-12:
        sigma = complex(0.0, w)
        op = sla.splu(sp.csc_matrix(a - sigma * e))
        # shift-invert by hand: the eigenvalues theta of (A - sigma E)^-1 E
        # of largest modulus, lambda = sigma + 1/theta
        s = sla.LinearOperator(a.shape, matvec=lambda x: op.solve(e @ x), dtype=complex)
        theta, vec = sla.eigs(s, k=nev, which="LM", tol=1e-12, maxiter=5000)
        for t, x in zip(theta, vec.T):
            lam = sigma + 1.0 / t
            res = np.linalg.norm(a @ x - lam * (e @ x)) / (
                np.linalg.norm(a @ x) + abs(lam) * np.linalg.norm(e @ x)
            )
            if res < 1e-8:
                found.append(lam)
        w += step
    # a real pencil: keep the upper member of each pair, merge repeats
    out = []
    for lam in found:
        lam = complex(lam.real, abs(lam.imag))
        if not any(abs(lam - o) <= 1e-7 * max(abs(lam), 1.0) for o in out):
            out.append(lam)
    out.sort(key=lambda z: -z.real)
    for lam in out:
        print(f"{lam.real:.15e} {lam.imag:.15e}")


if __name__ == "__main__":
    main()
