/// \file mesh_reader.cpp
/// Mesh files through assimp, URDF primitives as triangle meshes, edge
/// topology.  See mesh_reader.hpp for the conventions.

#include "contact/mesh_reader.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <map>
#include <numeric>
#include <utility>

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Importer.hpp>

#include "contact/robot_model.hpp"

namespace contact {
namespace {

constexpr double kPi = 3.14159265358979323846;

[[noreturn]] void fail(const std::string& path, const std::string& format, const std::string& what) {
  throw ModelError((format.empty() ? std::string("mesh") : format) + " file '" + path + "': " + what);
}

/// A message as it may appear on a terminal: bytes outside printable ASCII
/// as \xNN, at most 300 characters (assimp quotes what it could not parse,
/// and a garbage file holds any bytes).
std::string printable(const std::string& t) {
  static const char* kHex = "0123456789abcdef";
  std::string out;
  for (const char ch : t) {
    if (out.size() >= 300) return out + "...";
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c < 0x7f) {
      out += ch;
    } else {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

/// Merges exactly-equal corners of a triangle soup (3 corners a triangle).
void weld(const std::vector<Vec3>& soup, TriangleMesh* mesh) {
  const std::size_t n = soup.size();
  std::vector<Vec3> pts(n);
  for (std::size_t i = 0; i < n; ++i) pts[i] = (soup[i].array() + 0.0).matrix();  // -0 -> +0
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  auto less = [&pts](int a, int b) {
    const Vec3& p = pts[a];
    const Vec3& q = pts[b];
    if (p.x() != q.x()) return p.x() < q.x();
    if (p.y() != q.y()) return p.y() < q.y();
    return p.z() < q.z();
  };
  std::sort(order.begin(), order.end(), less);
  std::vector<int> id(n, -1);
  mesh->vertices.clear();
  for (std::size_t i = 0; i < n; ++i) {
    if (i == 0 || pts[order[i]] != pts[order[i - 1]]) mesh->vertices.push_back(pts[order[i]]);
    id[order[i]] = static_cast<int>(mesh->vertices.size()) - 1;
  }
  mesh->triangles.resize(n / 3);
  for (std::size_t t = 0; t < n / 3; ++t) mesh->triangles[t] = {id[3 * t], id[3 * t + 1], id[3 * t + 2]};
}

/// Winds every triangle of a convex shape around the origin outward.
void windOutward(TriangleMesh* m) {
  for (auto& t : m->triangles) {
    const Vec3& a = m->vertices[t[0]];
    const Vec3& b = m->vertices[t[1]];
    const Vec3& c = m->vertices[t[2]];
    if ((b - a).cross(c - a).dot(a + b + c) < 0.0) std::swap(t[1], t[2]);
  }
}

}  // namespace

std::string meshFormat(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  static const std::map<std::string, std::string> kFormats = {{".stl", "STL"},   {".obj", "OBJ"}, {".dae", "DAE"},
                                                              {".gltf", "glTF"}, {".glb", "GLB"}, {".ply", "PLY"}};
  const auto it = kFormats.find(ext);
  return it == kFormats.end() ? "" : it->second;
}

TriangleMesh readMesh(const std::string& path) {
  const std::string format = meshFormat(path);
  if (format.empty()) {
    const std::string ext = std::filesystem::path(path).extension().string();
    fail(path, "",
         "unknown mesh format '" + (ext.empty() ? std::string("(no extension)") : ext) +
             "' (read: .stl, .obj, .dae, .gltf, .glb, .ply)");
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) fail(path, format, "cannot open (missing or not a file)");
  if (std::filesystem::file_size(path, ec) == 0) fail(path, format, "empty file (0 bytes)");
  Assimp::Importer importer;
  // Points and lines are dropped at import; only triangles stay.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(path, aiProcess_Triangulate | aiProcess_PreTransformVertices |
                                                     aiProcess_SortByPType | aiProcess_ValidateDataStructure);
  if (scene == nullptr) fail(path, format, "assimp cannot read it: " + printable(importer.GetErrorString()));
  // assimp turns a DAE's up axis into its own Y up; glTF is Y up already.
  const bool y_up = format == "DAE" || format == "glTF" || format == "GLB";
  std::vector<Vec3> soup;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (int k = 0; k < 3; ++k) {
        const aiVector3D& v = mesh->mVertices[face.mIndices[k]];
        const Vec3 x = y_up ? Vec3(v.x, -v.z, v.y) : Vec3(v.x, v.y, v.z);
        if (!x.allFinite()) {
          fail(path, format, "mesh " + std::to_string(m) + " face " + std::to_string(f) + " has a non-finite vertex");
        }
        soup.push_back(x);
      }
    }
  }
  if (soup.empty()) fail(path, format, "no triangles in the file");
  TriangleMesh out;
  weld(soup, &out);
  out.format = format;
  return out;
}

TriangleMesh boxMesh(const Vec3& size) {
  TriangleMesh m;
  m.format = "box";
  const Vec3 h = 0.5 * size;
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back((i & 1 ? 1 : -1) * h.x(), (i & 2 ? 1 : -1) * h.y(), (i & 4 ? 1 : -1) * h.z());
  // Two triangles per face: -x, +x, -y, +y, -z, +z.
  m.triangles = {{0, 2, 6}, {0, 6, 4}, {1, 5, 7}, {1, 7, 3}, {0, 4, 5}, {0, 5, 1},
                 {2, 3, 7}, {2, 7, 6}, {0, 1, 3}, {0, 3, 2}, {4, 6, 7}, {4, 7, 5}};
  windOutward(&m);
  return m;
}

TriangleMesh cylinderMesh(double radius, double length) {
  TriangleMesh m;
  m.format = "cylinder";
  const int n = kCircleSegments;
  const double h = 0.5 * length;
  m.vertices.emplace_back(0.0, 0.0, -h);
  m.vertices.emplace_back(0.0, 0.0, h);
  for (int s = 0; s < 2; ++s)
    for (int k = 0; k < n; ++k) {
      const double a = 2.0 * kPi * k / n;
      m.vertices.emplace_back(radius * std::cos(a), radius * std::sin(a), s == 0 ? -h : h);
    }
  for (int k = 0; k < n; ++k) {
    const int b0 = 2 + k, b1 = 2 + (k + 1) % n, t0 = 2 + n + k, t1 = 2 + n + (k + 1) % n;
    m.triangles.push_back({0, b1, b0});
    m.triangles.push_back({1, t0, t1});
    m.triangles.push_back({b0, b1, t1});
    m.triangles.push_back({b0, t1, t0});
  }
  windOutward(&m);
  return m;
}

TriangleMesh sphereMesh(double radius) {
  TriangleMesh m;
  m.format = "sphere";
  const int n = kCircleSegments, s = kSphereStacks;
  m.vertices.emplace_back(0.0, 0.0, radius);
  m.vertices.emplace_back(0.0, 0.0, -radius);
  for (int j = 1; j < s; ++j) {
    const double th = kPi * j / s;
    for (int k = 0; k < n; ++k) {
      const double a = 2.0 * kPi * k / n;
      m.vertices.emplace_back(radius * std::sin(th) * std::cos(a), radius * std::sin(th) * std::sin(a),
                              radius * std::cos(th));
    }
  }
  auto ring = [n](int j, int k) { return 2 + (j - 1) * n + (k % n); };
  for (int k = 0; k < n; ++k) {
    m.triangles.push_back({0, ring(1, k), ring(1, k + 1)});
    m.triangles.push_back({1, ring(s - 1, k + 1), ring(s - 1, k)});
    for (int j = 1; j + 1 < s; ++j) {
      m.triangles.push_back({ring(j, k), ring(j + 1, k), ring(j + 1, k + 1)});
      m.triangles.push_back({ring(j, k), ring(j + 1, k + 1), ring(j, k + 1)});
    }
  }
  windOutward(&m);
  return m;
}

MeshTopology meshTopology(const std::vector<std::array<int, 3>>& triangles) {
  // Per undirected edge: the number of triangles and the sum of directions (+1 lo->hi, -1 hi->lo).
  std::vector<std::pair<std::pair<int, int>, int>> edges;
  edges.reserve(3 * triangles.size());
  for (const auto& t : triangles)
    for (int k = 0; k < 3; ++k) {
      const int i = t[k], j = t[(k + 1) % 3];
      if (i == j) continue;
      edges.push_back({{std::min(i, j), std::max(i, j)}, i < j ? 1 : -1});
    }
  std::sort(edges.begin(), edges.end());
  MeshTopology topo;
  for (std::size_t g = 0; g < edges.size();) {
    std::size_t e = g;
    int dir = 0;
    while (e < edges.size() && edges[e].first == edges[g].first) dir += edges[e++].second;
    const std::size_t count = e - g;
    if (count == 1)
      ++topo.boundary_edges;
    else if (count >= 3)
      ++topo.non_manifold_edges;
    else if (dir != 0)
      ++topo.misoriented_edges;
    g = e;
  }
  return topo;
}

}  // namespace contact
