#pragma once
// Writers of one triangle mesh in every format the loader reads, for tests
// (no exporter library, no network): binary and ASCII STL, OBJ, PLY, COLLADA
// (with a unit and an up axis), glTF (embedded base64 buffer) and GLB.
#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "contact/types.hpp"

namespace contact::testing {

struct SoupMesh {
  std::vector<Vec3> v;
  std::vector<std::array<int, 3>> f;
};

/// An axis-aligned box of sizes s centred at c, wound outward.
inline SoupMesh boxSoup(const Vec3& s, const Vec3& c) {
  SoupMesh m;
  for (int i = 0; i < 8; ++i)
    m.v.push_back(c + Vec3((i & 1 ? 0.5 : -0.5) * s.x(), (i & 2 ? 0.5 : -0.5) * s.y(), (i & 4 ? 0.5 : -0.5) * s.z()));
  m.f = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
         {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  // Outward: flip any triangle whose normal points to the centre.
  for (auto& t : m.f) {
    const Vec3 n = (m.v[t[1]] - m.v[t[0]]).cross(m.v[t[2]] - m.v[t[0]]);
    if (n.dot(m.v[t[0]] + m.v[t[1]] + m.v[t[2]] - 3.0 * c) < 0.0) std::swap(t[1], t[2]);
  }
  return m;
}

/// The same mesh with every vertex mapped by f.
template <typename F>
SoupMesh mapped(SoupMesh m, F f) {
  for (Vec3& x : m.v) x = f(x);
  return m;
}

inline void putF32(std::string* out, float x) {
  char b[4];
  std::memcpy(b, &x, 4);
  out->append(b, 4);
}
inline void putU32(std::string* out, std::uint32_t x) {
  for (int k = 0; k < 4; ++k) out->push_back(static_cast<char>((x >> (8 * k)) & 0xff));
}

inline void writeBinaryStl(const std::string& path, const SoupMesh& m) {
  std::string d(80, ' ');
  putU32(&d, static_cast<std::uint32_t>(m.f.size()));
  for (const auto& t : m.f) {
    for (int k = 0; k < 3; ++k) putF32(&d, 0.0f);
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k) putF32(&d, static_cast<float>(m.v[t[c]][k]));
    d.append(2, '\0');
  }
  std::ofstream(path, std::ios::binary) << d;
}

inline void writeAsciiStl(const std::string& path, const SoupMesh& m) {
  std::ofstream o(path);
  o.precision(9);
  o << "solid fixture\n";
  for (const auto& t : m.f) {
    o << " facet normal 0 0 0\n  outer loop\n";
    for (int c = 0; c < 3; ++c)
      o << "   vertex " << m.v[t[c]].x() << " " << m.v[t[c]].y() << " " << m.v[t[c]].z() << "\n";
    o << "  endloop\n endfacet\n";
  }
  o << "endsolid fixture\n";
}

inline void writeObj(const std::string& path, const SoupMesh& m) {
  std::ofstream o(path);
  o.precision(9);
  o << "# fixture\no box\n";
  for (const Vec3& x : m.v) o << "v " << x.x() << " " << x.y() << " " << x.z() << "\n";
  for (const auto& t : m.f) o << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
}

inline void writePly(const std::string& path, const SoupMesh& m) {
  std::ofstream o(path);
  o.precision(9);
  o << "ply\nformat ascii 1.0\nelement vertex " << m.v.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << m.f.size()
    << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const Vec3& x : m.v) o << x.x() << " " << x.y() << " " << x.z() << "\n";
  for (const auto& t : m.f) o << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
}

/// COLLADA 1.4.1 with <unit meter="unit"> and <up_axis>up</up_axis>.
inline void writeDae(const std::string& path, const SoupMesh& m, double unit, const std::string& up) {
  std::ostringstream pos, idx;
  pos.precision(9);
  for (const Vec3& x : m.v) pos << x.x() << " " << x.y() << " " << x.z() << " ";
  for (const auto& t : m.f) idx << t[0] << " " << t[1] << " " << t[2] << " ";
  std::ofstream o(path);
  o << R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="u" meter=")"
    << unit << R"("/><up_axis>)" << up << R"(</up_axis></asset>
  <library_geometries>
    <geometry id="g" name="g"><mesh>
      <source id="g-pos"><float_array id="g-pos-array" count=")"
    << 3 * m.v.size() << "\">" << pos.str() << R"(</float_array>
        <technique_common><accessor source="#g-pos-array" count=")"
    << m.v.size()
    << R"(" stride="3"><param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common>
      </source>
      <vertices id="g-vtx"><input semantic="POSITION" source="#g-pos"/></vertices>
      <triangles count=")"
    << m.f.size() << R"("><input semantic="VERTEX" source="#g-vtx" offset="0"/><p>)" << idx.str() << R"(</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="s" name="s"><node id="n" name="n"><instance_geometry url="#g"/></node></visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
)";
}

inline std::string base64(const std::string& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const std::uint32_t n = (std::uint8_t(in[i]) << 16) | (std::uint8_t(in[i + 1]) << 8) | std::uint8_t(in[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out += k[(n >> s) & 63];
  }
  if (i + 1 == in.size()) {
    const std::uint32_t n = std::uint8_t(in[i]) << 16;
    out += k[(n >> 18) & 63];
    out += k[(n >> 12) & 63];
    out += "==";
  } else if (i + 2 == in.size()) {
    const std::uint32_t n = (std::uint8_t(in[i]) << 16) | (std::uint8_t(in[i + 1]) << 8);
    out += k[(n >> 18) & 63];
    out += k[(n >> 12) & 63];
    out += k[(n >> 6) & 63];
    out += '=';
  }
  return out;
}

/// glTF 2.0 (JSON with an embedded buffer) or GLB; vertices as given (the
/// caller writes them Y-up).
inline void writeGltf(const std::string& path, const SoupMesh& m, bool glb) {
  std::string buf;
  Vec3 lo = m.v[0], hi = m.v[0];
  for (const Vec3& x : m.v) {
    for (int k = 0; k < 3; ++k) putF32(&buf, static_cast<float>(x[k]));
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  const std::size_t vbytes = buf.size();
  for (const auto& t : m.f)
    for (int k = 0; k < 3; ++k) putU32(&buf, static_cast<std::uint32_t>(t[k]));
  std::ostringstream j;
  j.precision(9);
  j << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],)"
    << R"("meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"mode":4}]}],)"
    << R"("accessors":[{"bufferView":0,"componentType":5126,"count":)" << m.v.size() << R"(,"type":"VEC3","min":[)"
    << float(lo.x()) << "," << float(lo.y()) << "," << float(lo.z()) << R"(],"max":[)" << float(hi.x()) << ","
    << float(hi.y()) << "," << float(hi.z()) << R"(]},)"
    << R"({"bufferView":1,"componentType":5125,"count":)" << 3 * m.f.size() << R"(,"type":"SCALAR"}],)"
    << R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":)" << vbytes << R"(},)"
    << R"({"buffer":0,"byteOffset":)" << vbytes << R"(,"byteLength":)" << buf.size() - vbytes << R"(}],)"
    << R"("buffers":[{"byteLength":)" << buf.size();
  if (!glb) {
    j << R"(,"uri":"data:application/octet-stream;base64,)" << base64(buf) << R"("}]})";
    std::ofstream(path) << j.str();
    return;
  }
  j << "}]}";
  std::string json = j.str();
  while (json.size() % 4) json += ' ';
  while (buf.size() % 4) buf += '\0';
  std::string out = "glTF";
  putU32(&out, 2);
  putU32(&out, static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + buf.size()));
  putU32(&out, static_cast<std::uint32_t>(json.size()));
  putU32(&out, 0x4E4F534A);  // JSON
  out += json;
  putU32(&out, static_cast<std::uint32_t>(buf.size()));
  putU32(&out, 0x004E4942);  // BIN
  out += buf;
  std::ofstream(path, std::ios::binary) << out;
}

}  // namespace contact::testing
