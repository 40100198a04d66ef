#!/usr/bin/env python3
"""Reproduction, not a test: receivers at the crease where scanned statues stand in a floor,
probed analytic against Embree-sampled at N = 256, 1024, 4096, listing the receiver-light
pairs whose difference does not fall with N.

The scene: Lucy, the Armadillo and the Stanford bunny (269,397 triangles, read from
../shared/meshes beside the repository, never committed), scaled to 3, 2.5 and 1.5 units
tall and sunk SINK units (default 0.02) into a 20 x 20 two-triangle floor at y = 0, under
three tube lights. The points, for up to PER statue triangles crossing the floor (default
150): on the floor just outside the crease line (outward distance 0, +-1e-8, +-1e-7,
+-3e-7, -1e-6, -1e-4, -1e-2; normal +y) and on the statue's own plane just above the floor
(0, 1e-8, 1e-7, 1e-6 up the plane; the triangle's normal as given by the winding).

Prints, per pair whose |E_sampled - E_analytic| exceeds 3e-4 at every N and at N = 4096 is
at least half what it is at N = 256: the point, the light, the three differences, the
analytic E and the point. Usage (after cargo build --release):
    scripts/statue-crease.py [OUT_DIR] [SINK] [PER]      (default out/statue-crease)
"""
import csv, math, os, random, subprocess, sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MESHES = os.path.join(os.path.dirname(ROOT), "shared", "meshes")
BIN = os.path.join(ROOT, "target", "release", "penumbra")
out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "out", "statue-crease")
sink = float(sys.argv[2]) if len(sys.argv) > 2 else 0.02
per = int(sys.argv[3]) if len(sys.argv) > 3 else 150
os.makedirs(out, exist_ok=True)

# name: file, (x range, y range, z range) of the OBJ, height in the scene, x position.
STATUES = [
    ("lucy-100k.obj", ((-1156.029907, -225.905930), (-605.889954, 991.332031), (-388.421021, 145.348053)), 3.0, -3.0),
    ("armadillo-100k.obj", ((-63.497261, 63.517410), (-54.220013, 97.087029), (-57.714516, 57.696472)), 2.5, 0.0),
    ("stanford-bunny.obj", ((-0.094690, 0.061009), (0.032987, 0.187321), (-0.061874, 0.058800)), 1.5, 3.0),
]

scene = ["""[camera]
eye = [0.0, 4.0, 9.0]
look_at = [0.0, 0.6, 0.0]
up = [0, 1, 0]
fov_deg = 50
width = 160
height = 120

[[light]]
a = [-5.0, 5.0, -2.0]
b = [-5.0, 5.0, 2.0]
intensity = 10.0
emission = "tube"

[[light]]
a = [-2.0, 6.0, 3.0]
b = [2.0, 6.0, 3.0]
intensity = 10.0
emission = "tube"

[[light]]
a = [4.0, 4.0, -3.0]
b = [5.0, 5.0, 1.0]
intensity = 10.0
emission = "tube"
"""]
transforms = []
for fn, (x, y, z), h, cx in STATUES:
    s = h / (y[1] - y[0])
    t = [cx - (x[0] + x[1]) / 2 * s, -y[0] * s - sink, -(z[0] + z[1]) / 2 * s]
    transforms.append((fn, s, t))
    scene.append(f"""[[mesh]]
obj = "{os.path.join(MESHES, fn)}"
transform = {{ scale = {s!r}, translate = [{t[0]!r}, {t[1]!r}, {t[2]!r}] }}
""")
scene.append("""[[mesh]]
generator = "plane"
params = { size = [20, 20] }
transform = { rotate_deg = [-90, 0, 0] }
""")
scene_path = os.path.join(out, "statues.toml")
with open(scene_path, "w") as f:
    f.write("\n".join(scene))

random.seed(1)
rows = []
for fn, s, t in transforms:
    vs, segs = [], []
    with open(os.path.join(MESHES, fn)) as f:
        for line in f:
            if line.startswith("v "):
                p = [float(v) for v in line.split()[1:4]]
                vs.append([p[i] * s + t[i] for i in range(3)])
            elif line.startswith("f "):
                idx = [int(w.split("/")[0]) - 1 for w in line.split()[1:]]
                for k in range(1, len(idx) - 1):
                    tri = [vs[idx[0]], vs[idx[k]], vs[idx[k + 1]]]
                    if not min(p[1] for p in tri) < 0 < max(p[1] for p in tri):
                        continue
                    e1 = [tri[1][i] - tri[0][i] for i in range(3)]
                    e2 = [tri[2][i] - tri[0][i] for i in range(3)]
                    n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]]
                    ln = math.sqrt(sum(c * c for c in n))
                    n = [c / ln for c in n]
                    pts = []
                    for a in range(3):
                        p, q = tri[a], tri[(a + 1) % 3]
                        if (p[1] < 0) != (q[1] < 0):
                            u = p[1] / (p[1] - q[1])
                            pts.append([p[i] + u * (q[i] - p[i]) for i in range(3)])
                    if len(pts) == 2:
                        segs.append((pts[0], pts[1], n))
    for a, b, n in random.sample(segs, min(per, len(segs))):
        u = random.random()
        c = [a[i] + u * (b[i] - a[i]) for i in range(3)]
        h = math.hypot(n[0], n[2])
        if h < 1e-9:
            continue
        o = [n[0] / h, 0.0, n[2] / h]
        for d in (0.0, 1e-8, 1e-7, 3e-7, -1e-8, -1e-7, -3e-7, -1e-6, -1e-4, -1e-2):
            rows.append((c[0] + d * o[0], 0.0, c[2] + d * o[2], 0.0, 1.0, 0.0))
        up = [-n[1] * n[0], 1 - n[1] * n[1], -n[1] * n[2]]
        lu = math.sqrt(sum(x * x for x in up))
        if lu > 1e-9:
            up = [x / lu for x in up]
            for d in (0.0, 1e-8, 1e-7, 1e-6):
                rows.append(tuple(c[i] + d * up[i] for i in range(3)) + tuple(n))
points = os.path.join(out, "points.csv")
with open(points, "w") as f:
    f.write("x,y,z,nx,ny,nz\n")
    for r in rows:
        f.write(",".join(repr(v) for v in r) + "\n")
print(f"{len(rows)} points in {points}", file=sys.stderr)


def probe(name, *args):
    path = os.path.join(out, name)
    with open(path, "w") as f:
        subprocess.run([BIN, "probe", scene_path, "--points", points, "-q", *args], stdout=f, check=True)
    return {(int(r["point"]), int(r["light"])): float(r["irradiance"]) for r in csv.DictReader(open(path))}


an = probe("analytic.csv")
ns = (256, 1024, 4096)
sm = [probe(f"sampled-{n}.csv", "--shadows", "sampled", "--samples", str(n), "--sampling", "stratified") for n in ns]
bad = []
for k, e in an.items():
    d = [s[k] - e for s in sm]
    if min(abs(x) for x in d) > 3e-4 and abs(d[-1]) >= 0.5 * abs(d[0]):
        bad.append((min(abs(x) for x in d), k, d, e))
bad.sort(reverse=True)
print(f"{len(bad)} receiver-light pairs do not converge (of {len(an)})")
for _, (p, l), d, e in bad:
    print(f"point {p} light {l} dE(256,1024,4096) = " + ", ".join(f"{x:.3e}" for x in d) + f"  E_analytic = {e:.4e}  {rows[p]}")

# Points 1e-7 to 1e-3 under the floor, away from the statues, normal +y, tested exactly
# there (--offset 0): nothing reaches them (the analytic side answers 0), yet Embree's
# shadow rays (the scene is not RTC_SCENE_FLAG_ROBUST) pass the floor for some of them.
under = os.path.join(out, "under.csv")
spots = [(-0.8, -0.1), (-5.0, -5.0), (5.0, 3.0), (1.7, 0.2), (-3.0, 0.5)]
depths = (1e-7, 1e-6, 1e-5, 1e-4, 1e-3)
with open(under, "w") as f:
    f.write("x,y,z,nx,ny,nz\n")
    for x, z in spots:
        for d in depths:
            f.write(f"{x},{-d},{z},0,1,0\n")
res = subprocess.run([BIN, "probe", scene_path, "--points", under, "-q", "--offset", "0", "--shadows", "sampled",
                      "--samples", "1024"], capture_output=True, text=True, check=True).stdout
vf = {(int(r["point"]), int(r["light"])): float(r["visible_fraction"]) for r in csv.DictReader(res.splitlines())}
print("sampled visible fraction (N = 1024) under the floor, light 0 / 1 / 2:")
for i, (x, z) in enumerate(spots):
    for j, d in enumerate(depths):
        k = i * len(depths) + j
        print(f"  ({x}, -{d:g}, {z}): " + " / ".join(f"{vf[(k, l)]:.4f}" for l in range(3)))
