#!/usr/bin/env python3
"""material_table.py BOUNCE DIR: the relative MSE (bounce diff, eps 0.01) of DIR/glossy.exr, DIR/lambert.exr and
DIR/gltf1.exr (the same BRDF, another seed: the noise floor) against DIR/gltf.exr, over the whole image and over
each sphere of gltf_spheres.py (masks DIR/m0.exr .. m14.exr from png_mask.py), as Markdown tables."""
import json, subprocess, sys

bounce, d = sys.argv[1], sys.argv[2]
ROWS, COLS = [0.0, 0.5, 1.0], [0.0, 0.25, 0.5, 0.75, 1.0]


def rel_mse(test, mask=None):
    cmd = [bounce, "diff", "%s/%s.exr" % (d, test), "%s/gltf.exr" % d, "--json"] + (["--mask", mask] if mask else [])
    return json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)["rel_mse"]


print("| test against `--brdf gltf` | whole image |")
print("|---|---|")
for t in ("glossy", "lambert", "gltf1"):
    print("| %s | %.4f |" % (t, rel_mse(t)))
for t in ("glossy", "lambert", "gltf1"):
    print("\n%s against gltf, per sphere:\n" % t)
    print("| metallic \\ roughness | " + " | ".join("%.2f" % c for c in COLS) + " |")
    print("|---" * (len(COLS) + 1) + "|")
    for r, m in enumerate(ROWS):
        vals = [rel_mse(t, "%s/m%d.exr" % (d, r * len(COLS) + c)) for c in range(len(COLS))]
        print("| %.1f | " % m + " | ".join("%.4f" % v for v in vals) + " |")
