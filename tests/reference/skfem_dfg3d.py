#!/usr/bin/env python3
"""A 3-D bundle of the DFG channel written by another finite element code
(Gmsh for the mesh, scikit-fem for the matrices), as a user would bring one:
the channel [0, 2.5] x [0, 0.41] x [0, 0.41] around a cylinder of diameter
0.1 along z through (0.5, 0.2) (Schäfer-Turek 1996, 3D-1Z/3D-2Z), Taylor-Hood
P2-P1 on tetrahedra, linearized Navier-Stokes around the Stokes flow of the
inflow profile 16 U y z (H - y)(H - z) / H^4, no-slip walls and cylinder,
do-nothing outflow; the inputs are Robin (penalized Dirichlet, ε = 1e-3)
velocities normal to the cylinder on two strips along its span (top and
bottom), the outputs the y-velocity at three wake points.

    Mz z' = Az z + G p + Bz u,  0 = G^T z,  y = Cz z

Usage: skfem_dfg3d.py OUT_DIR [H=0.06] [RE=100]   (H: mesh size near the cylinder)
"""
import os
import sys

import gmsh
import meshio
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from skfem import (Basis, BilinearForm, ElementTetP1, ElementTetP2,
                   ElementVector, FacetBasis, LinearForm, MeshTet, asm, solve,
                   condense)
from skfem.helpers import dot, grad, div

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ns_bundle  # noqa: E402

L, W, CX, CY, R = 2.5, 0.41, 0.5, 0.2, 0.05


def mesh(h, path):
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("dfg3d")
    box = gmsh.model.occ.addBox(0, 0, 0, L, W, W)
    cyl = gmsh.model.occ.addCylinder(CX, CY, 0, 0, 0, W, R)
    gmsh.model.occ.cut([(3, box)], [(3, cyl)])
    gmsh.model.occ.synchronize()
    gmsh.option.setNumber("Mesh.MeshSizeMax", 4 * h)
    # finer near the cylinder
    f = gmsh.model.mesh.field.add("Distance")
    surfs = [s[1] for s in gmsh.model.getEntities(2)]
    gmsh.model.mesh.field.setNumbers(f, "SurfacesList", surfs)
    t = gmsh.model.mesh.field.add("Threshold")
    gmsh.model.mesh.field.setNumber(t, "InField", f)
    gmsh.model.mesh.field.setNumber(t, "SizeMin", h)
    gmsh.model.mesh.field.setNumber(t, "SizeMax", 4 * h)
    gmsh.model.mesh.field.setNumber(t, "DistMin", 0.0)
    gmsh.model.mesh.field.setNumber(t, "DistMax", 0.3)
    gmsh.model.mesh.field.setAsBackgroundMesh(t)
    vols = [v[1] for v in gmsh.model.getEntities(3)]
    gmsh.model.addPhysicalGroup(3, vols, name="fluid")
    gmsh.model.mesh.generate(3)
    gmsh.write(path)
    gmsh.finalize()
    m = meshio.read(path)
    return MeshTet(m.points.T, m.cells_dict["tetra"].T)


def main():
    out = sys.argv[1]
    h = float(sys.argv[2]) if len(sys.argv) > 2 else 0.06
    re = float(sys.argv[3]) if len(sys.argv) > 3 else 100.0
    os.makedirs(out, exist_ok=True)
    m = mesh(h, f"{out}/mesh.msh")
    u_mean = 1.0
    u_peak = 9.0 / 4.0 * u_mean  # U_mean = 4/9 U_peak
    nu = u_mean * 2 * R / re
    eps = 1e-3
    ev = ElementVector(ElementTetP2())
    bu = Basis(m, ev, intorder=4)
    bp = Basis(m, ElementTetP1(), intorder=4)
    # boundary facets by where their midpoints are (on the curved cylinder a
    # facet's midpoint lies inside the circle, by about h^2 / R)
    near_cyl = lambda x: np.hypot(x[0] - CX, x[1] - CY) < 1.5 * R
    walls = lambda x: (x[1] < 1e-9) | (x[1] > W - 1e-9) | (x[2] < 1e-9) | (x[2] > W - 1e-9)
    inflow = lambda x: x[0] < 1e-9
    cyl_f = m.facets_satisfying(near_cyl, boundaries_only=True)
    wall_f = m.facets_satisfying(lambda x: walls(x) & ~near_cyl(x), boundaries_only=True)
    in_f = m.facets_satisfying(inflow, boundaries_only=True)
    # Dirichlet: inflow, walls, cylinder for the base flow (no slip); the
    # linearized model prescribes the velocity on the cylinder weakly (Robin)
    fixed_all = bu.get_dofs(np.concatenate([in_f, wall_f, cyl_f])).all()
    fixed_lin = bu.get_dofs(np.concatenate([in_f, wall_f])).all()

    @BilinearForm
    def mass(u, v, w):
        return dot(u, v)

    @BilinearForm
    def visc(u, v, w):
        return nu * np.einsum("ij...,ij...", grad(u), grad(v))

    @BilinearForm
    def divergence(u, q, w):
        return div(u) * q

    K = asm(visc, bu)
    D = asm(divergence, bu, bp)
    Mz_all = asm(mass, bu)
    # the Stokes base flow
    S = sp.bmat([[K, -D.T], [-D, None]], format="csc")
    x0 = np.zeros(S.shape[0])
    dofs = bu.doflocs
    prof = 16 * u_peak * dofs[1] * (W - dofs[1]) * dofs[2] * (W - dofs[2]) / W**4
    xin = bu.get_dofs(in_f).all(["u^1"])  # the x-component on the inflow
    x0[xin] = prof[xin]
    fixed_s = np.concatenate([fixed_all])
    sol = solve(*condense(S, np.zeros(S.shape[0]), x=x0, D=fixed_s))
    wfield = sol[: bu.N]
    wi = bu.interpolate(wfield)

    @BilinearForm
    def convection(u, v, w):
        # (w . grad) u + (u . grad) w, tested with v
        gw = w["wb"].grad
        a = np.einsum("j...,ij...->i...", w["wb"].value, grad(u))
        b = np.einsum("j...,ij...->i...", u, gw)
        return dot(a + b, v)

    C = asm(convection, bu, wb=wi)
    # Robin penalty on the whole cylinder (velocity prescribed weakly there)
    fb = FacetBasis(m, ev, facets=cyl_f, intorder=4)

    @BilinearForm
    def robin(u, v, w):
        return dot(u, v) / eps

    Rb = asm(robin, fb)
    A_all = -(K + C + Rb)

    def strip(sign):
        @LinearForm
        def g(v, w):
            x = w.x
            dy = x[1] - CY
            # top (sign > 0) or bottom strip: |angle - ±90°| < 30°
            ang = np.arctan2(dy, x[0] - CX)
            on = np.abs(ang - sign * np.pi / 2) < np.pi / 6
            nrm = np.array([(x[0] - CX) / R, dy / R, 0 * x[0]])
            return on * dot(nrm, v) / eps
        return asm(g, fb)

    free = np.setdiff1d(np.arange(bu.N), fixed_lin)
    Mz = Mz_all[free][:, free]
    Az = A_all[free][:, free]
    G = (-D[:, free]).T.tocsc()
    Bz = np.column_stack([strip(+1)[free], strip(-1)[free]])
    pts = np.array([[0.7, 1.0, 1.5], [CY] * 3, [W / 2] * 3])
    P = bu.probes(pts)
    Cz = np.asarray(P.todense())[:, :]
    # rows of the y component: probes of a vector basis give all three per point
    if Cz.shape[0] == 9:
        Cz = Cz[3:6]
    Cz = Cz[:, free]
    os.remove(f"{out}/mesh.msh")
    ns_bundle.write(out, Mz, Az, G, Bz, Cz, {"Re": re, "h": h}, "gmsh + scikit-fem", "DFG 3-D channel, linearized at the Stokes flow, P2-P1 tetrahedra (scikit-fem)")

if __name__ == "__main__":
    main()
