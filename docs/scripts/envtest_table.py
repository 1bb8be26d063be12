#!/usr/bin/env python3
"""envtest_table.py BOUNCE DIR W H: per-sphere relative MSE (bounce diff, eps 0.01) of DIR/glossy.exr,
DIR/lambert.exr and DIR/gltf1.exr (another seed: the noise floor) against DIR/gltf.exr for the Khronos sample
EnvironmentTest rendered W x H with its own camera. The 3 x 11 sphere masks (DIR/e<row>_<k>.exr) are discs of
0.8 x each sphere's projected radius around its projected centre, from the file's camera node and the spheres'
layout (ENV_Spheres: rows metallic, white dielectric, black dielectric at local y 1, -1, -2.986; x = -10 + 2k;
radius 0.647), so silhouettes, where neighbouring pixels mix sphere and background, are left out."""
import json, math, os, subprocess, sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from png_mask import write_exr  # noqa: E402

bounce, d, W, H = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
here = os.path.dirname(os.path.abspath(__file__))
g = json.load(open(os.path.join(here, "../../../shared/data/gltf-pbr/EnvironmentTest/glTF/EnvironmentTest.gltf")))
cam_node = next(n for n in g["nodes"] if "camera" in n)
M = cam_node["matrix"]  # column-major
R = [[M[0], M[4], M[8]], [M[1], M[5], M[9]], [M[2], M[6], M[10]]]
t = M[12:15]
yfov = g["cameras"][cam_node["camera"]]["perspective"]["yfov"]
T = next(n for n in g["nodes"] if n.get("name") == "ENV_Spheres")["matrix"][12:15]
ROWS = [("metallic", 1.0), ("dielectric", -1.0), ("black dielectric", -2.985867977142334)]
r = 0.647


def project(p):
    q = [p[i] - t[i] for i in range(3)]
    c = [sum(R[i][j] * q[i] for i in range(3)) for j in range(3)]  # R^T q: camera space, looking along -z
    f = 1 / math.tan(yfov / 2)
    return ((c[0] * f / (W / H) / -c[2] + 1) / 2 * W, (1 - c[1] * f / -c[2]) / 2 * H, -c[2], f)


def rel_mse(test, mask):
    cmd = [bounce, "diff", "%s/%s.exr" % (d, test), "%s/gltf.exr" % d, "--json", "--mask", mask]
    return json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)["rel_mse"]


for ri, (name, y) in enumerate(ROWS):
    for k in range(11):
        cx, cy, z, f = project([T[0] - 10 + 2 * k, T[1] + y, T[2]])
        rad = 0.8 * r / z * f * H / 2
        rows = [[255 if (x + 0.5 - cx) ** 2 + (yy + 0.5 - cy) ** 2 < rad * rad else 0 for x in range(W)] for yy in range(H)]
        write_exr("%s/e%d_%d.exr" % (d, ri, k), W, H, rows)
for test in ("glossy", "lambert", "gltf1"):
    print("\n%s against gltf, per sphere (left to right in the image):\n" % test)
    print("| row | " + " | ".join(str(k) for k in range(11)) + " |")
    print("|---" * 12 + "|")
    for ri, (name, y) in enumerate(ROWS):
        print("| %s | " % name + " | ".join("%.3f" % rel_mse(test, "%s/e%d_%d.exr" % (d, ri, k)) for k in range(11)) + " |")
