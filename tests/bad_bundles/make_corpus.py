#!/usr/bin/env python3
"""Regenerates the corpus of bad bundles; each directory holds one defect and
expected.txt the text its one-line error must contain."""
import json, os, shutil
here = os.path.dirname(os.path.abspath(__file__))

def sp(entries, n, m):
    s = "%%%%MatrixMarket matrix coordinate real general\n%d %d %d\n" % (n, m, len(entries))
    return s + "".join("%d %d %r\n" % (i, j, v) for i, j, v in entries)

def dense(rows):
    n, m = len(rows), len(rows[0])
    s = "%%%%MatrixMarket matrix array real general\n%d %d\n" % (n, m)
    return s + "".join("%r\n" % rows[i][j] for j in range(m) for i in range(n))

M = sp([(1, 1, 2.0), (2, 2, 2.0), (3, 3, 2.0), (1, 2, 0.5), (2, 1, 0.5)], 3, 3)
A = sp([(1, 1, -1.0), (2, 2, -1.0), (3, 3, -1.0), (1, 2, 0.3)], 3, 3)
G = sp([(1, 1, 1.0), (2, 1, -1.0)], 3, 1)
B = dense([[1.0], [0.0], [0.0]])
C = dense([[1.0, 1.0, 0.0]])
good = {"Mz.mtx": M, "Az.mtx": A, "G.mtx": G, "Bz.mtx": B, "Cz.mtx": C}
cases = {}
def case(name, expect, files=None, manifest=None, drop=()):
    f = dict(good); f.update(files or {})
    for d in drop: f.pop(d)
    cases[name] = (f, manifest, expect)

case("missing_file", "matrix G: file not found", manifest={"matrices": {"Mz": "Mz.mtx", "Az": "Az.mtx", "G": "nope.mtx", "Bz": "Bz.mtx"}})
case("no_bz", "bundle has no matrix Bz", drop=["Bz.mtx"])
case("mass_not_symmetric", "matrix Mz: is not symmetric", files={"Mz.mtx": sp([(1, 1, 2.0), (2, 2, 2.0), (3, 3, 2.0), (1, 2, 0.5)], 3, 3)})
case("mass_zero_diagonal", "diagonal entry (2, 2) = 0e0 is not positive", files={"Mz.mtx": sp([(1, 1, 2.0), (3, 3, 2.0)], 3, 3)})
case("g_zero_column", "matrix G: column 2 is all zero", files={"G.mtx": sp([(1, 1, 1.0), (2, 1, -1.0), (3, 2, 0.0)], 3, 2)})
case("az_wrong_size", "Az (", files={"Az.mtx": sp([(1, 1, -1.0)], 2, 2)})
case("manifest_nv_mismatch", "declares nv = 4 but Mz gives nv = 3", manifest={"nv": 4})
case("manifest_unknown_matrix", "unknown matrix name 'Q'", manifest={"matrices": {"Q": "Mz.mtx"}})
case("manifest_bad_format", "format is 'other'", manifest={"format": "other"})
case("manifest_bad_version", "version 7 is not supported", manifest={"version": 7})
case("manifest_not_json", "invalid manifest", manifest="{ not json")
case("manifest_misspelled_key", "unknown key 'matrics': did you mean 'matrices'?", manifest={"matrics": {"Mz": "Mz.mtx"}})
case("k0_wrong_shape", "K0 (", files={"K0.mtx": dense([[1.0, 2.0]])})
case("parse_error_in_bundle", "Az.mtx:4: matrix Az: row index 9 out of range", files={"Az.mtx": sp([(1, 1, -1.0), (9, 1, 1.0)], 3, 3)})
case("rw_without_concentration", "bundle has Rw but no concentration", files={"Rw.mtx": sp([(1, 1, 1.0)], 1, 3)})
case("mc_without_ac", "bundle has Mc but no Ac", files={"Mc.mtx": sp([(1, 1, 1.0)], 1, 1)})
case("cz_wrong_columns", "Cz (", files={"Cz.mtx": dense([[1.0, 1.0]])})
case("g_too_many_columns", "cannot have full column rank", files={"G.mtx": sp([(1, 1, 1.0), (2, 2, 1.0), (3, 3, 1.0), (1, 4, 1.0)], 3, 4)})
# size lines no file can back: refused before anything is allocated
HUGE = "%%MatrixMarket matrix coordinate real general\n1000000000000 1000000000000 1\n1 1 1.0\n"
case("bz_huge_size", "matrix Bz: size line declares 1000000000000 x 1000000000000, but at most 3 rows", files={"Bz.mtx": HUGE})
case("k0_huge_size", "matrix K0: size line declares 1000000000000 x 1000000000000", files={"K0.mtx": HUGE})
case("g_huge_columns", "matrix G: size line declares 3 x 100000000000, but at most 3 rows and 28 columns", files={"G.mtx": "%%MatrixMarket matrix coordinate real general\n3 100000000000 1\n1 1 1.0\n"})
case("az_huge_array", "matrix Az: size line declares 100000 x 100000, but at most 3 rows", files={"Az.mtx": "%%MatrixMarket matrix array real general\n100000 100000\n1.0\n"})
case("mz_huge_size", "matrix Mz: size line declares 1000000000000 x 1000000000000: a coordinate file of", files={"Mz.mtx": HUGE})
case("manifest_huge_sizes", "declares nv = 1000000000000 but Mz gives nv = 3", manifest={"nv": 1000000000000, "np": 1000000000000, "m": 1000000000000})
case("cz_huge_dense", "matrix Cz: size line declares 3000000 x 3", files={"Cz.mtx": "%%MatrixMarket matrix coordinate real general\n3000000 3 1\n1 1 1.0\n"})

for d in os.listdir(here):
    if os.path.isdir(os.path.join(here, d)):
        shutil.rmtree(os.path.join(here, d))
lines = ["# bundle | substring the one-line error must contain\n"]
for name, (files, manifest, expect) in sorted(cases.items()):
    d = os.path.join(here, name); os.makedirs(d)
    for fn, txt in files.items():
        open(os.path.join(d, fn), "w").write(txt)
    if manifest is not None:
        if isinstance(manifest, str):
            open(os.path.join(d, "problem.json"), "w").write(manifest)
        else:
            m = {"format": "flowlqr-bundle", "version": 1}
            m.update(manifest)
            open(os.path.join(d, "problem.json"), "w").write(json.dumps(m, indent=2) + "\n")
    lines.append("%s | %s\n" % (name, expect))
# a matrix file given where a bundle is expected
lines.append("az_wrong_size/Az.mtx | is a matrix file, not a bundle\n")
open(os.path.join(here, "expected.txt"), "w").write("".join(lines))
