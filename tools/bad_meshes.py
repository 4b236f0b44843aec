#!/usr/bin/env python3
"""Write the hostile mesh corpus: tests/bad/meshes/*.stl and one script per case,
tests/bad/mesh_*.tact, whose first line is its expected diagnostic (see tests/it/hardening.rs).

    python3 tools/bad_meshes.py

Cases that need the file system at test time (a symlink loop, a 5 M-triangle file as a
sparse file) and those that are only warnings (one triangle, inverted normals) are made
and checked by tests/it/mesh.rs.
"""
import os
import struct

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "bad")
MESHES = os.path.join(ROOT, "meshes")


def cube(s):
    p = [(x, y, z) for x in (0, s) for y in (0, s) for z in (0, s)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = []
    for a, b, c, d in faces:
        tris += [(p[a], p[b], p[c]), (p[a], p[c], p[d])]
    return tris


def binary(tris, count=None):
    out = b"tactus bad corpus".ljust(80, b" ") + struct.pack("<I", len(tris) if count is None else count)
    for t in tris:
        out += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *v) for v in t) + b"\0\0"
    return out


GOOD = binary(cube(40.0))
MESH_FILES = {
    "truncated.stl": GOOD[:-7],
    "lying_header.stl": binary(cube(40.0), count=3),
    "nan.stl": binary([((0, 0, 0), (float("nan"), 0, 0), (0, 1, 0))] + cube(40.0)[1:]),
    "absurd.stl": binary([((0, 0, 0), (1e30, 0, 0), (0, 1, 0))] + cube(40.0)[1:]),
    "zero_triangles.stl": binary([]),
    "empty.stl": b"",
    "five_million_header.stl": binary(cube(40.0), count=5_000_000),
    "all_degenerate.stl": binary([((0, 0, 0), (1, 0, 0), (2, 0, 0))] * 4),
    "ascii_garbage.stl": b"solid x\n  facet normal 0 0 0\n    outer loop\n      vertex 0 0 0\n      vertex 1 0 zz\n",
    "ascii_unterminated.stl": b"solid x\nfacet normal 0 0 0\nouter loop\n",
    "km_wide.stl": binary(cube(1000.0)),
    "cube.stl": GOOD,
}

# name: (expected code, file as the script writes it, units clause, the message's words)
CASES = {
    "truncated": ("E081", "meshes/truncated.stl", "units mm", "truncated"),
    "lying_header": ("E081", "meshes/lying_header.stl", "units mm", "longer than its header says"),
    "nan": ("E082", "meshes/nan.stl", "units mm", "not a finite number"),
    "absurd": ("E082", "meshes/absurd.stl", "units mm", "triangle 1"),
    "zero_triangles": ("E081", "meshes/zero_triangles.stl", "units mm", "no triangles"),
    "empty": ("E081", "meshes/empty.stl", "units mm", "empty"),
    "five_million_header": ("E084", "meshes/five_million_header.stl", "units mm", "5000000 triangles"),
    "all_degenerate": ("E081", "meshes/all_degenerate.stl", "units mm", "zero area"),
    "ascii_garbage": ("E081", "meshes/ascii_garbage.stl", "units mm", "found `zz`"),
    "ascii_unterminated": ("E081", "meshes/ascii_unterminated.stl", "units mm", "ends inside"),
    "a_directory": ("E080", "meshes", "units mm", "directory"),
    "dev_zero": ("E080", "/dev/zero", "units mm", "not a regular file"),
    "missing": ("E080", "meshes/no_such.stl", "units mm", "cannot read"),
    "km_wide": ("E082", "meshes/km_wide.stl", "units m", "1000.0 m across"),
}


def main():
    os.makedirs(MESHES, exist_ok=True)
    for name, data in MESH_FILES.items():
        with open(os.path.join(MESHES, name), "wb") as f:
            f.write(data)
    for name, (code, file, units, words) in CASES.items():
        col = len('workpiece part mesh "')  # the string's opening quote, 1-based
        text = (
            f"// expect: {code} at 4:{col}: {words}\n"
            'task "bad mesh"\n'
            "frame fixture at (0.6, 0, 0.1) m\n"
            f'workpiece part mesh "{file}" {units} at fixture\n'
        )
        with open(os.path.join(ROOT, f"mesh_{name}.tact"), "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()
