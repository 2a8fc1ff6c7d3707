#!/usr/bin/env python3
"""Writes fuzz/seeds/: the fuzz targets' starting inputs, from genu's own files.

Run from the repository root: python3 fuzz/make_seeds.py
- model_loader: the shipped model, it on the sampled geometry, and the small model of
  crates/genu-core/tests/model_errors.rs.
- obj: the tibial tray (`genu mesh`) and a cube with texture coordinates, normals and
  relative indices.
- stl: the tray as binary STL (its header beginning `solid`, as CAD exporters write) and as
  ASCII.
- mesh_contact: each mesh behind the two bytes that pick its format and grid.
"""
import os
import re
import struct

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SEEDS = os.path.join(ROOT, "fuzz", "seeds")


def write(target, name, data):
    path = os.path.join(SEEDS, target, name)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def main():
    shipped = open(os.path.join(ROOT, "assets/models/tka_balancing.toml")).read()
    write("model_loader", "tka_balancing.toml", shipped)
    write("model_loader", "tka_sampled.toml",
          shipped.replace('geometry = "analytic"', 'geometry = "sampled"'))
    tests = open(os.path.join(ROOT, "crates/genu-core/tests/model_errors.rs")).read()
    small = re.search(r'const BASE: &str = r#"(.*?)"#;', tests, re.S).group(1)
    write("model_loader", "small.toml", small)

    tray = open(os.path.join(SEEDS, "obj", "tibial_tray.obj")).read()
    verts = [tuple(map(float, l.split()[1:4])) for l in tray.splitlines() if l.startswith("v ")]
    faces = [tuple(int(t.split("/")[0]) - 1 for t in l.split()[1:4])
             for l in tray.splitlines() if l.startswith("f ")]
    cube = """# a unit cube: texture coordinates, normals, quads, relative indices
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
vt 0 0
vt 1 0
vt 1 1
vn 0 0 -1
vn 0 0 1
f 1/1/1 4/2/1 3/3/1 2/1/1
f 5/1/2 6/2/2 7/3/2 8/1/2
f -8 -7 -3 -4
f 2 3 7 6
f 3 4 8 7
f 4 1 5 8
"""
    write("obj", "cube.obj", cube)

    header = b"solid tibial_tray, binary, as CAD exporters write it".ljust(80, b" ")
    binary = header + struct.pack("<I", len(faces))
    ascii_ = ["solid tibial_tray"]
    for a, b, c in faces:
        binary += struct.pack("<3f", 0, 0, 0)
        for i in (a, b, c):
            binary += struct.pack("<3f", *verts[i])
        binary += b"\0\0"
        ascii_ += ["facet normal 0 0 0", " outer loop"]
        ascii_ += ["  vertex %g %g %g" % verts[i] for i in (a, b, c)]
        ascii_ += [" endloop", "endfacet"]
    ascii_.append("endsolid tibial_tray")
    write("stl", "tray_binary.stl", binary)
    write("stl", "tray_ascii.stl", "\n".join(ascii_) + "\n")

    write("mesh_contact", "tray_binary", bytes([0, 5]) + binary)
    write("mesh_contact", "tray_obj", bytes([1, 40]) + tray.encode())
    write("mesh_contact", "cube_obj", bytes([3, 9]) + cube.encode())


if __name__ == "__main__":
    main()
