#!/usr/bin/env python3
"""Generate the bundled CAD parts (binary STL, millimetres) under programs/parts/.

    python3 tools/make_parts.py    # programs/parts/{housing,casting}.stl, tests/new_user/parts/dome.stl

The geometry is written out here so that it can be reviewed; the STLs are committed so
that a fresh clone runs the bundled programs without Python. Each part's origin is the
centre of its bottom face, z up: the part stands on the fixture frame it is placed at.

housing.stl — a cast housing 120 x 80 x 40 mm:
  * sharp outer edges, except the top edge at y = +40, which has a 4 mm x 45 deg chamfer;
  * a pocket 60 x 40 x 15 mm in the top, centred at (-10, -4), with 6 mm fillets in its
    four corners (15 deg facets, so the fillets are smooth at the 30 deg edge threshold).
casting.stl — a cast bracket: a foot flange 130 x 100 x 10 mm under a body 100 x 80 mm
  whose top is a convex cylinder of radius 150 mm about the y axis (40 mm high at
  x = +-50, 48.6 mm at x = 0; 19.5 deg from level at its sides), finely tessellated
  (2.5 x 10 mm) like a CAD export of a curved face: the face `grind_casting.tact` rasters.
"""
import math
import os
import struct
import sys


def write_stl(path, tris, name):
    with open(path, "wb") as f:
        header = ("tactus " + name).encode().ljust(80, b" ")
        f.write(header)
        f.write(struct.pack("<I", len(tris)))
        for a, b, c in tris:
            f.write(struct.pack("<3f", 0.0, 0.0, 0.0))
            for p in (a, b, c):
                f.write(struct.pack("<3f", *p))
            f.write(b"\0\0")


def quad(tris, a, b, c, d):
    """Two triangles of the quad a-b-c-d (counter-clockwise seen from outside)."""
    tris.append((a, b, c))
    tris.append((a, c, d))


def rounded_rect(cx, cy, sx, sy, r, m):
    """Counter-clockwise outline of a rounded rectangle: 4 arcs of m segments."""
    pts = []
    corners = [(cx + sx / 2 - r, cy - sy / 2 + r, -90), (cx + sx / 2 - r, cy + sy / 2 - r, 0),
               (cx - sx / 2 + r, cy + sy / 2 - r, 90), (cx - sx / 2 + r, cy - sy / 2 + r, 180)]
    arcs = []
    for (ox, oy, a0) in corners:
        arc = []
        for k in range(m + 1):
            a = math.radians(a0 + 90.0 * k / m)
            arc.append((ox + r * math.cos(a), oy + r * math.sin(a)))
        arcs.append(arc)
    return arcs


def housing():
    L, W, H = 120.0, 80.0, 40.0
    ch = 4.0  # chamfer leg
    x0, x1 = -L / 2, L / 2
    # The end profile in (y, z), counter-clockwise seen from +x: the chamfer cuts the corner
    # at y = +W/2, z = H.
    profile = [(-W / 2, 0.0), (W / 2, 0.0), (W / 2, H - ch), (W / 2 - ch, H), (-W / 2, H)]
    tris = []
    n = len(profile)
    for j in range(n):
        (ya, za), (yb, zb) = profile[j], profile[(j + 1) % n]
        if za == H and zb == H:
            continue  # the top: built below, with the pocket
        quad(tris, (x0, ya, za), (x0, yb, zb), (x1, yb, zb), (x1, ya, za))
    for j in range(1, n - 1):
        (ya, za), (yb, zb), (yc, zc) = profile[0], profile[j], profile[j + 1]
        tris.append(((x1, ya, za), (x1, yb, zb), (x1, yc, zc)))
        tris.append(((x0, ya, za), (x0, yc, zc), (x0, yb, zb)))
    # The top face is the ring between its outer rectangle (y up to W/2 - ch) and the
    # pocket's outline: each pocket corner arc fans to the nearest outer corner.
    outer = [(x1, -W / 2), (x1, W / 2 - ch), (x0, W / 2 - ch), (x0, -W / 2)]
    depth, r, m = 15.0, 6.0, 6
    arcs = rounded_rect(-10.0, -4.0, 60.0, 40.0, r, m)
    ring_a, ring_b = [], []
    for k in range(4):
        for p in arcs[k]:
            ring_a.append(outer[k])
            ring_b.append(p)
    N = len(ring_b)
    for i in range(N):
        a0, a1 = ring_a[i], ring_a[(i + 1) % N]
        b0, b1 = ring_b[i], ring_b[(i + 1) % N]
        A0, A1 = (a0[0], a0[1], H), (a1[0], a1[1], H)
        B0, B1 = (b0[0], b0[1], H), (b1[0], b1[1], H)
        if a0 != a1:
            tris.append((A0, A1, B1))
        tris.append((A0, B1, B0))
        # The pocket's wall below this piece of its rim, facing into the pocket.
        F0, F1 = (b0[0], b0[1], H - depth), (b1[0], b1[1], H - depth)
        tris.append((B0, B1, F1))
        tris.append((B0, F1, F0))
    # The pocket's floor, fanned from its centre.
    c = (-10.0, -4.0, H - depth)
    for i in range(N):
        b0, b1 = ring_b[i], ring_b[(i + 1) % N]
        if b0 != b1:
            tris.append((c, (b0[0], b0[1], H - depth), (b1[0], b1[1], H - depth)))
    return tris


def casting():
    """A cast bracket: a foot flange 130 x 100 x 10 mm and on it a body 100 x 80 mm whose top
    is a convex cylinder of radius 150 mm about the y axis (40 mm high at x = +-50,
    48.6 mm at x = 0: the face turns 19.5 deg from level at its sides), tessellated
    2.5 x 10 mm like a CAD export of a curved face. Every edge where two faces meet is
    sharp (90 deg, or 90 -+ 19.5 deg along the curved face's long sides); the curved face
    itself has 1.9 deg between neighbouring facets, below any sharp-edge threshold."""
    L, W = 100.0, 80.0  # the body
    FL, FW, FH = 130.0, 100.0, 10.0  # the foot
    R, h_edge = 150.0, 40.0
    nx, ny = 40, 8
    xs = [-L / 2 + L * i / nx for i in range(nx + 1)]
    ys = [-W / 2 + W * j / ny for j in range(ny + 1)]

    def z(x):
        return h_edge + math.sqrt(R * R - x * x) - math.sqrt(R * R - (L / 2) ** 2)

    tris = []
    # The curved top.
    for i in range(nx):
        for j in range(ny):
            xa, xb, ya, yb = xs[i], xs[i + 1], ys[j], ys[j + 1]
            quad(tris, (xa, ya, z(xa)), (xb, ya, z(xb)), (xb, yb, z(xb)), (xa, yb, z(xa)))
    # The body's four walls, from the foot's top up to the curved face.
    for i in range(nx):
        xa, xb = xs[i], xs[i + 1]
        quad(tris, (xa, -W / 2, FH), (xb, -W / 2, FH), (xb, -W / 2, z(xb)), (xa, -W / 2, z(xa)))
        quad(tris, (xb, W / 2, FH), (xa, W / 2, FH), (xa, W / 2, z(xa)), (xb, W / 2, z(xb)))
    for j in range(ny):
        ya, yb = ys[j], ys[j + 1]
        quad(tris, (L / 2, ya, FH), (L / 2, yb, FH), (L / 2, yb, z(L / 2)), (L / 2, ya, z(L / 2)))
        quad(tris, (-L / 2, yb, FH), (-L / 2, ya, FH), (-L / 2, ya, z(-L / 2)), (-L / 2, yb, z(-L / 2)))
    # The foot's top: the ring between its outline and the body's, each side of the body's
    # outline (with the walls' vertices on it, so the mesh stays closed) fanned to the
    # foot's corner before it.
    inner = [[(x, -W / 2) for x in xs], [(L / 2, y) for y in ys],
             [(x, W / 2) for x in reversed(xs)], [(-L / 2, y) for y in reversed(ys)]]
    outer = [(-FL / 2, -FW / 2), (FL / 2, -FW / 2), (FL / 2, FW / 2), (-FL / 2, FW / 2)]
    for k in range(4):
        o0, o1 = outer[k], outer[(k + 1) % 4]
        side = inner[k]
        for j in range(len(side) - 1):
            tris.append(((o0[0], o0[1], FH), (side[j + 1][0], side[j + 1][1], FH), (side[j][0], side[j][1], FH)))
        end = side[-1]
        tris.append(((o0[0], o0[1], FH), (o1[0], o1[1], FH), (end[0], end[1], FH)))
        # ... and the corner triangle between this side's start and the previous outer corner
        # is the previous side's last triangle.
    # The foot's walls and bottom.
    for k in range(4):
        (xa, ya), (xb, yb) = outer[k], outer[(k + 1) % 4]
        quad(tris, (xa, ya, 0.0), (xb, yb, 0.0), (xb, yb, FH), (xa, ya, FH))
    quad(tris, (-FL / 2, -FW / 2, 0.0), (-FL / 2, FW / 2, 0.0), (FL / 2, FW / 2, 0.0), (FL / 2, -FW / 2, 0.0))
    return tris


def dome():
    """A domed cover (tests/new_user/parts/dome.stl, the new-user surface job): a cylinder of
    radius 60 mm, 20 mm high, capped by a sphere of radius 80 mm (the cap 27.1 mm high,
    47.1 mm at its top; 48.6 deg from level at its rim, a sharp edge), 10 rings of 48
    facets in the cap."""
    Rs, rb, hb = 80.0, 60.0, 20.0
    zc = hb - math.sqrt(Rs * Rs - rb * rb)  # the sphere's centre
    top = zc + Rs
    m, rings = 48, 10
    lat0 = math.asin(rb / Rs)  # the rim's angle from the pole
    ring = []
    for k in range(1, rings + 1):
        a = lat0 * k / rings
        ring.append([(Rs * math.sin(a) * math.cos(2 * math.pi * j / m),
                      Rs * math.sin(a) * math.sin(2 * math.pi * j / m),
                      zc + Rs * math.cos(a)) for j in range(m)])
    pole = (0.0, 0.0, top)
    tris = []
    for j in range(m):
        tris.append((pole, ring[0][j], ring[0][(j + 1) % m]))
    for k in range(rings - 1):
        for j in range(m):
            a, b = ring[k][j], ring[k][(j + 1) % m]
            c, d = ring[k + 1][(j + 1) % m], ring[k + 1][j]
            quad(tris, a, d, c, b)
    rim = ring[-1]
    foot = [(p[0], p[1], 0.0) for p in rim]
    for j in range(m):
        quad(tris, foot[j], foot[(j + 1) % m], rim[(j + 1) % m], rim[j])
    centre = (0.0, 0.0, 0.0)
    for j in range(m):
        tris.append((centre, foot[(j + 1) % m], foot[j]))
    return tris


def main():
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "programs", "parts")
    os.makedirs(root, exist_ok=True)
    new_user = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "new_user", "parts")
    os.makedirs(new_user, exist_ok=True)
    for folder, name, tris in ((root, "housing", housing()), (root, "casting", casting()), (new_user, "dome", dome())):
        path = os.path.join(folder, name + ".stl")
        write_stl(path, tris, name)
        print(f"{os.path.relpath(path)}: {len(tris)} triangles", file=sys.stderr)


if __name__ == "__main__":
    main()
