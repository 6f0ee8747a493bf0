"""Writes matrices/meshes/channel-disc.msh, the example Gmsh mesh of the README:
a channel [0, 4] x [0, 1] with a disc of radius 0.15 at (1, 0.5), two control
arcs on the disc (top and bottom, 60 degrees each, also in `obstacle`).

    pip install gmsh && python3 scripts/example_mesh.py

The committed file was written by gmsh 4.15 (ASCII 4.1); our `assemble` reads
it with `--mesh matrices/meshes/channel-disc.msh`.
"""
import math
import os
import sys

import gmsh

out = os.path.join(os.path.dirname(__file__), "..", "matrices", "meshes", "channel-disc.msh")
h, hd = 0.12, 0.04
gmsh.initialize(sys.argv[:1])
gmsh.option.setNumber("General.Terminal", 0)
gmsh.model.add("channel-disc")
geo = gmsh.model.geo
L, H, cx, cy, r = 4.0, 1.0, 1.0, 0.5, 0.15
p = [geo.addPoint(x, y, 0, h) for x, y in [(0, 0), (L, 0), (L, H), (0, H)]]
bottom, outflow, top, inflow = (geo.addLine(p[i], p[(i + 1) % 4]) for i in range(4))
c = geo.addPoint(cx, cy, 0, hd)
# arc end points: control arcs centred at 90 and 270 degrees, 60 degrees wide
angles = [60, 120, 240, 300]
q = [geo.addPoint(cx + r * math.cos(math.radians(a)), cy + r * math.sin(math.radians(a)), 0, hd) for a in angles]
arcs = [geo.addCircleArc(q[i], c, q[(i + 1) % 4]) for i in range(4)]
control1, rest_left, control2, rest_right = arcs
outer = geo.addCurveLoop([bottom, outflow, top, inflow])
disc = geo.addCurveLoop(arcs)
surf = geo.addPlaneSurface([outer, disc])
geo.synchronize()
gmsh.model.addPhysicalGroup(1, [inflow], name="inflow")
gmsh.model.addPhysicalGroup(1, [bottom, top], name="wall")
gmsh.model.addPhysicalGroup(1, [outflow], name="outflow")
gmsh.model.addPhysicalGroup(1, arcs, name="obstacle")
gmsh.model.addPhysicalGroup(1, [control1], name="control1")
gmsh.model.addPhysicalGroup(1, [control2], name="control2")
gmsh.model.addPhysicalGroup(2, [surf], name="domain")
gmsh.model.mesh.generate(2)
gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
gmsh.option.setNumber("Mesh.Binary", 0)
gmsh.write(out)
gmsh.finalize()
print("wrote", os.path.normpath(out))
