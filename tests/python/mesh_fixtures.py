# ruff: noqa: E501  (the COLLADA template keeps its lines)
"""Writers of one triangle mesh in every format the loaders read (the twin
of tests/core/mesh_fixtures.hpp): binary STL, OBJ, PLY, COLLADA with a unit
and an up axis, glTF with an embedded buffer, GLB. No exporter library."""

import base64
import json
import struct

import numpy as np


def box(size, centre):
    """(vertices (8, 3), faces (12, 3)) of an axis-aligned box, wound outward."""
    size, centre = np.asarray(size, float), np.asarray(centre, float)
    v = np.array(
        [
            [(0.5 if i & 1 else -0.5), (0.5 if i & 2 else -0.5), (0.5 if i & 4 else -0.5)]
            for i in range(8)
        ]
    )
    v = v * size + centre
    f = np.array(
        [[0, 2, 3], [0, 3, 1], [4, 5, 7], [4, 7, 6], [0, 1, 5], [0, 5, 4],
         [2, 6, 7], [2, 7, 3], [0, 4, 6], [0, 6, 2], [1, 3, 7], [1, 7, 5]]
    )  # fmt: skip
    for t in f:
        n = np.cross(v[t[1]] - v[t[0]], v[t[2]] - v[t[0]])
        if n @ (v[t].sum(axis=0) - 3 * centre) < 0:
            t[1], t[2] = t[2], t[1]
    return v, f


def to_y_up(v):
    """Z-up coordinates as a Y-up file holds them."""
    return np.stack([v[:, 0], v[:, 2], -v[:, 1]], axis=1)


def write_stl(path, v, f):
    out = bytearray(b" " * 80) + struct.pack("<I", len(f))
    for t in f:
        out += struct.pack("<3f", 0, 0, 0) + struct.pack("<9f", *v[t].ravel()) + b"\0\0"
    open(path, "wb").write(out)


def write_obj(path, v, f):
    lines = ["o box"] + [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in v]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f]
    open(path, "w").write("\n".join(lines) + "\n")


def write_ply(path, v, f):
    head = (
        f"ply\nformat ascii 1.0\nelement vertex {len(v)}\nproperty float x\nproperty float y\n"
        f"property float z\nelement face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    body = "".join(f"{x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in v)
    body += "".join(f"3 {a} {b} {c}\n" for a, b, c in f)
    open(path, "w").write(head + body)


def write_dae(path, v, f, unit=1.0, up="Z_UP"):
    pos = " ".join(f"{x:.9g}" for x in v.ravel())
    idx = " ".join(str(i) for i in f.ravel())
    open(path, "w").write(f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="u" meter="{unit}"/><up_axis>{up}</up_axis></asset>
  <library_geometries><geometry id="g" name="g"><mesh>
    <source id="g-pos"><float_array id="g-pos-array" count="{v.size}">{pos}</float_array>
      <technique_common><accessor source="#g-pos-array" count="{len(v)}" stride="3"><param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common>
    </source>
    <vertices id="g-vtx"><input semantic="POSITION" source="#g-pos"/></vertices>
    <triangles count="{len(f)}"><input semantic="VERTEX" source="#g-vtx" offset="0"/><p>{idx}</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s" name="s"><node id="n" name="n"><instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
""")


def write_gltf(path, v, f, glb=False):
    """glTF 2.0; the vertices as given (write them Y-up)."""
    vb = np.asarray(v, "<f4").tobytes()
    ib = np.asarray(f, "<u4").tobytes()
    buf = vb + ib
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(v), "type": "VEC3",
             "min": np.asarray(v, "<f4").min(axis=0).tolist(), "max": np.asarray(v, "<f4").max(axis=0).tolist()},
            {"bufferView": 1, "componentType": 5125, "count": f.size, "type": "SCALAR"},
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(vb)},
            {"buffer": 0, "byteOffset": len(vb), "byteLength": len(ib)},
        ],
        "buffers": [{"byteLength": len(buf)}],
    }  # fmt: skip
    if not glb:
        doc["buffers"][0]["uri"] = (
            "data:application/octet-stream;base64," + base64.b64encode(buf).decode()
        )
        open(path, "w").write(json.dumps(doc))
        return
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    buf += b"\0" * (-len(buf) % 4)
    out = b"glTF" + struct.pack("<II", 2, 12 + 8 + len(js) + 8 + len(buf))
    out += struct.pack("<I", len(js)) + b"JSON" + js + struct.pack("<I", len(buf)) + b"BIN\0" + buf
    open(path, "wb").write(out)
