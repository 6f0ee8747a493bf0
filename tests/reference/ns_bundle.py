"""Writing a Navier-Stokes bundle (no concentration) from scipy matrices, for
the reference scripts beside this file: Matrix Market files and the manifest
problem.json of docs/bundle.md."""
import json
import os
import sys

import numpy as np
import scipy.io
import scipy.sparse as sp


def write(out, Mz, Az, G, Bz, Cz, parameters, tool, description):
    """Mz, Az, G sparse; Bz (nv x m), Cz (p x nv) dense."""
    os.makedirs(out, exist_ok=True)
    for name, a in [("Mz", Mz), ("Az", Az), ("G", G)]:
        scipy.io.mmwrite(f"{out}/{name}.mtx", sp.csc_matrix(a))
    for name, a in [("Bz", Bz), ("Cz", Cz)]:
        scipy.io.mmwrite(f"{out}/{name}.mtx", np.asarray(a))
    man = {
        "format": "flowlqr-bundle", "version": 1,
        "nv": int(Mz.shape[0]), "np": int(G.shape[1]), "nc": 0,
        "m": int(np.asarray(Bz).shape[1]), "mc": 0, "p": int(np.asarray(Cz).shape[0]),
        "parameters": parameters,
        "provenance": {"tool": tool, "version": "", "command": " ".join(sys.argv), "date": ""},
        "description": description,
    }
    with open(f"{out}/problem.json", "w") as f:
        json.dump(man, f, indent=2)
    print(f"nv = {Mz.shape[0]}, np = {G.shape[1]}, p = {np.asarray(Cz).shape[0]}")
