#!/usr/bin/env python3
"""A Gmsh mesh of the DFG 3-D channel with named surface groups, as a user
would write one for `assemble --mesh`: the channel [0, 2.5] x [0, 0.41] x
[0, 0.41] around a cylinder of diameter 0.1 along z through (0.5, 0.2),
linear tetrahedra, surface groups `inflow` (x = 0), `outflow` (x = 2.5),
`obstacle` (the cylinder), `wall` (the rest) and the volume `fluid`. No
control patches (the built-in `--geometry cylinder3d` has them).

Usage: gmsh_dfg3d.py OUT.msh [H=0.05]   (H: mesh size at the cylinder)
"""
import sys

import gmsh

L, W, CX, CY, R = 2.5, 0.41, 0.5, 0.2, 0.05


def main():
    out = sys.argv[1]
    h = float(sys.argv[2]) if len(sys.argv) > 2 else 0.05
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("dfg3d")
    box = gmsh.model.occ.addBox(0, 0, 0, L, W, W)
    cyl = gmsh.model.occ.addCylinder(CX, CY, 0, 0, 0, W, R)
    gmsh.model.occ.cut([(3, box)], [(3, cyl)])
    gmsh.model.occ.synchronize()
    groups = {"inflow": [], "outflow": [], "obstacle": [], "wall": []}
    for _, s in gmsh.model.getEntities(2):
        x0, y0, z0, x1, y1, z1 = gmsh.model.getBoundingBox(2, s)
        if x1 < 1e-6:
            groups["inflow"].append(s)
        elif x0 > L - 1e-6:
            groups["outflow"].append(s)
        elif x0 > CX - R - 1e-6 and x1 < CX + R + 1e-6 and y0 > CY - R - 1e-6 and y1 < CY + R + 1e-6:
            groups["obstacle"].append(s)
        else:
            groups["wall"].append(s)
    for name, tags in groups.items():
        gmsh.model.addPhysicalGroup(2, tags, name=name)
    gmsh.model.addPhysicalGroup(3, [v[1] for v in gmsh.model.getEntities(3)], name="fluid")
    gmsh.option.setNumber("Mesh.MeshSizeMax", 4 * h)
    f = gmsh.model.mesh.field.add("Distance")
    gmsh.model.mesh.field.setNumbers(f, "SurfacesList", groups["obstacle"])
    t = gmsh.model.mesh.field.add("Threshold")
    gmsh.model.mesh.field.setNumber(t, "InField", f)
    gmsh.model.mesh.field.setNumber(t, "SizeMin", h)
    gmsh.model.mesh.field.setNumber(t, "SizeMax", 4 * h)
    gmsh.model.mesh.field.setNumber(t, "DistMin", 0.0)
    gmsh.model.mesh.field.setNumber(t, "DistMax", 0.4)
    gmsh.model.mesh.field.setAsBackgroundMesh(t)
    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    gmsh.model.mesh.generate(3)
    gmsh.write(out)
    gmsh.finalize()


if __name__ == "__main__":
    main()
