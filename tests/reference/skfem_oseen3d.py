#!/usr/bin/env python3
"""A 3-D bundle written by another finite element code (scikit-fem): the
Oseen operator linearized at a Poiseuille-like flow in a channel
[0, L] x [0, H] x [0, H], Taylor-Hood P2-P1 on tetrahedra, no-slip walls,
Dirichlet inflow (homogeneous for the perturbation) at x = 0, do-nothing
outflow at x = L, two smooth body-force inputs, three velocity probes (the
y-velocity at points in the wake half) as outputs.

    Mz z' = Az z + G p + Bz u,  0 = G^T z,  y = Cz z

Usage: skfem_oseen3d.py OUT_DIR [N=3] [RE=50]   (N: cells per unit length)
"""
import os
import sys

import numpy as np
import scipy.sparse as sp
from skfem import (Basis, BilinearForm, ElementTetP1, ElementTetP2,
                   ElementVector, LinearForm, MeshTet, asm)
from skfem.helpers import dot, grad, div

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ns_bundle  # noqa: E402


def main():
    out = sys.argv[1]
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    re = float(sys.argv[3]) if len(sys.argv) > 3 else 50.0
    L, H = 2.0, 0.5
    xs = np.linspace(0, L, int(round(n * L)) * 2 + 1)
    ys = np.linspace(0, H, max(2, int(round(n * H)) * 2 + 1))
    m = MeshTet.init_tensor(xs, ys, ys)
    ev = ElementVector(ElementTetP2())
    bu = Basis(m, ev, intorder=4)
    bp = Basis(m, ElementTetP1(), intorder=4)
    nu = 1.0 / re

    def wind(x):
        # Poiseuille-like base flow along x, peak 1
        return 16.0 * x[1] * (H - x[1]) * x[2] * (H - x[2]) / H**4

    @BilinearForm
    def mass(u, v, w):
        return dot(u, v)

    @BilinearForm
    def oseen(u, v, w):
        wx = wind(w.x)
        # -(nu grad u : grad v + (w . grad) u . v), w = (wx, 0, 0)
        conv = wx * grad(u)[:, 0]
        return -(nu * np.einsum("ij...,ij...", grad(u), grad(v)) + dot(conv, v))

    @BilinearForm
    def divergence(u, q, w):
        return div(u) * q

    Mz = asm(mass, bu)
    Az = asm(oseen, bu)
    D = asm(divergence, bu, bp)  # np x nu_all
    # fixed velocity: walls y, z in {0, H} and inflow x = 0
    fixed = bu.get_dofs(lambda x: (x[0] < 1e-12) | (x[1] < 1e-12) | (x[1] > H - 1e-12)
                        | (x[2] < 1e-12) | (x[2] > H - 1e-12)).all()
    free = np.setdiff1d(np.arange(bu.N), fixed)
    Mz = Mz[free][:, free]
    Az = Az[free][:, free]
    G = (-D[:, free]).T.tocsc()  # nv x np, G^T z = -div z

    @LinearForm
    def force1(v, w):
        x = w.x
        g = np.exp(-((x[0] - 0.4) ** 2 + (x[1] - 0.35 * H) ** 2 + (x[2] - 0.5 * H) ** 2) / 0.02)
        return g * v[1]

    @LinearForm
    def force2(v, w):
        x = w.x
        g = np.exp(-((x[0] - 0.4) ** 2 + (x[1] - 0.65 * H) ** 2 + (x[2] - 0.5 * H) ** 2) / 0.02)
        return -g * v[1]

    Bz = np.column_stack([asm(force1, bu)[free], asm(force2, bu)[free]])
    # outputs: y-velocity at three points downstream (interpolation rows)
    pts = np.array([[1.2, 1.5, 1.8], [0.5 * H] * 3, [0.5 * H] * 3])
    probes = bu.probes(pts)  # 3 x N: the full field at the points
    # component y: probes of a vector basis return rows per component
    Cz = np.asarray(probes.todense())
    if Cz.shape[0] == 3 * 3:
        Cz = Cz[3:6]
    Cz = Cz[:, free]
    ns_bundle.write(out, Mz, Az, G, Bz, Cz, {"Re": re, "cells_per_unit": n}, "scikit-fem", "3-D Oseen channel, Taylor-Hood P2-P1 tetrahedra (scikit-fem)")

if __name__ == "__main__":
    main()
