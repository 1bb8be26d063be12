#!/usr/bin/env python3
"""Writes a glTF 2.0 scene of spheres that sweep the metallic-roughness material by its factors (the glTF sample
EnvironmentTest does the same through a metallicRoughnessTexture): rows metallic 0, 0.5, 1 (top to bottom),
columns roughness 0, 0.25, 0.5, 0.75, 1, base colour (0.9, 0.6, 0.3), no light (an environment lights it), one
camera. docs/path.md "How much the material matters" renders it with every --brdf of the path tracer.

  gltf_spheres.py OUT.gltf            the scene
  gltf_spheres.py OUT.gltf --mask K   sphere K (row-major, 0..14) unlit white, every other one unlit black: a mask
"""
import base64, json, math, struct, sys

ROWS, COLS = [0.0, 0.5, 1.0], [0.0, 0.25, 0.5, 0.75, 1.0]
SEG, RINGS, RADIUS, SPACING = 64, 32, 0.42, 1.0


def sphere():
    pos, nrm, idx = [], [], []
    for r in range(RINGS + 1):
        th = math.pi * r / RINGS
        for s in range(SEG + 1):
            ph = 2 * math.pi * s / SEG
            n = (math.sin(th) * math.cos(ph), math.cos(th), -math.sin(th) * math.sin(ph))
            nrm += n
            pos += [RADIUS * c for c in n]
    for r in range(RINGS):
        for s in range(SEG):
            a, b = r * (SEG + 1) + s, (r + 1) * (SEG + 1) + s
            idx += [a, b, a + 1, a + 1, b, b + 1]
    return pos, nrm, idx


def main():
    out = sys.argv[1]
    mask = int(sys.argv[sys.argv.index("--mask") + 1]) if "--mask" in sys.argv else None
    pos, nrm, idx = sphere()
    nv = len(pos) // 3
    data = struct.pack("<%df" % len(pos), *pos) + struct.pack("<%df" % len(nrm), *nrm) + struct.pack("<%dI" % len(idx), *idx)
    lo = [min(pos[i::3]) for i in range(3)]
    hi = [max(pos[i::3]) for i in range(3)]
    g = {
        "asset": {"version": "2.0", "generator": "bounce docs/scripts/gltf_spheres.py"},
        "buffers": [{"byteLength": len(data), "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 12 * nv, "target": 34962},
                        {"buffer": 0, "byteOffset": 12 * nv, "byteLength": 12 * nv, "target": 34962},
                        {"buffer": 0, "byteOffset": 24 * nv, "byteLength": 4 * len(idx), "target": 34963}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": nv, "type": "VEC3", "min": lo, "max": hi},
                      {"bufferView": 1, "componentType": 5126, "count": nv, "type": "VEC3"},
                      {"bufferView": 2, "componentType": 5125, "count": len(idx), "type": "SCALAR"}],
        "materials": [], "meshes": [], "nodes": [],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.5, "aspectRatio": 16 / 9, "znear": 0.1, "zfar": 100}}],
    }
    if mask is not None:
        g["extensionsUsed"] = ["KHR_materials_unlit"]
    k = 0
    for r, metal in enumerate(ROWS):
        for c, rough in enumerate(COLS):
            name = "metallic %.2f roughness %.2f" % (metal, rough)
            if mask is None:
                m = {"name": name, "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.6, 0.3, 1], "metallicFactor": metal, "roughnessFactor": rough}}
            else:
                v = 1.0 if k == mask else 0.0
                m = {"name": name, "pbrMetallicRoughness": {"baseColorFactor": [v, v, v, 1]}, "extensions": {"KHR_materials_unlit": {}}}
            g["materials"].append(m)
            g["meshes"].append({"name": name, "primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "material": k}]})
            x, y = (c - (len(COLS) - 1) / 2) * SPACING, (1 - r) * SPACING + 1.0
            g["nodes"].append({"name": name, "mesh": k, "translation": [x, y, 0]})
            k += 1
    g["nodes"].append({"name": "camera", "camera": 0, "translation": [0, 1.0, 7.5]})
    g["scenes"] = [{"nodes": list(range(len(g["nodes"])))}]
    g["scene"] = 0
    with open(out, "w") as f:
        json.dump(g, f)


main()
