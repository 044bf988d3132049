// Link surfaces: STL loading, closest point, signed distance, line hits,
// hidden faces and area-uniform sampling, each checked against a brute-force
// computation written independently of core/src/mesh_surface.cpp.
//
// Heap use: the query paths (closestPoint, closestTouchablePoint,
// signedDistance, intersectLine, samplePoint) are written not to allocate;
// the proof under a malloc counter belongs in the shared no-allocation test
// once tests/core/malloc_counter.hpp exists.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include "contact/mesh_reader.hpp"
#include "contact/mesh_surface.hpp"
#include "contact/robot_model.hpp"

namespace contact {
namespace {

namespace fs = std::filesystem;

const std::string kUrdf = std::string(CONTACT_SOURCE_DIR) + "/config/lwr4plus/lwr4plus.urdf";

// ---------------------------------------------------------------------------
// Independent brute-force geometry (plane projection and segment clamping, not
// Ericson's Voronoi-region walk; plane intersection and edge signs, not
// Moller-Trumbore).

double pointSegmentDistance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

double pointTriangleDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 n = (b - a).cross(c - a);
  const Vec3 q = p - ((p - a).dot(n) / n.squaredNorm()) * n;  // projection on the plane
  const bool in =
      (b - a).cross(q - a).dot(n) >= 0.0 && (c - b).cross(q - b).dot(n) >= 0.0 && (a - c).cross(q - c).dot(n) >= 0.0;
  if (in) return (p - q).norm();
  return std::min({pointSegmentDistance(p, a, b), pointSegmentDistance(p, b, c), pointSegmentDistance(p, c, a)});
}

double bruteDistance(const LinkSurfaces& s, int link, const Vec3& p, bool touchable_only = false) {
  double best = std::numeric_limits<double>::infinity();
  Vec3 a, b, c;
  for (int t = 0; t < s.numTriangles(link); ++t) {
    if (touchable_only && !s.touchable(link, t)) continue;
    s.triangle(link, t, &a, &b, &c);
    best = std::min(best, pointTriangleDistance(p, a, b, c));
  }
  return best;
}

/// Line parameters of every crossing of origin + t dir, sorted, shared-edge
/// duplicates (closer than 1e-9 m) merged.  t_min filters (for rays).
std::vector<double> bruteLine(const LinkSurfaces& s, int link, const Vec3& o, const Vec3& d,
                              double t_min = -std::numeric_limits<double>::infinity()) {
  std::vector<double> ts;
  Vec3 a, b, c;
  for (int t = 0; t < s.numTriangles(link); ++t) {
    s.triangle(link, t, &a, &b, &c);
    const Vec3 n = (b - a).cross(c - a);
    const double den = d.dot(n);
    if (den == 0.0) continue;
    const double tt = (a - o).dot(n) / den;
    const Vec3 x = o + tt * d;
    if ((b - a).cross(x - a).dot(n) >= 0.0 && (c - b).cross(x - b).dot(n) >= 0.0 &&
        (a - c).cross(x - c).dot(n) >= 0.0 && tt > t_min) {
      ts.push_back(tt);
    }
  }
  std::sort(ts.begin(), ts.end());
  std::vector<double> out;
  for (double t : ts) {
    if (out.empty() || (t - out.back()) * d.norm() >= 1e-9) out.push_back(t);
  }
  return out;
}

Vec3 randomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Vec3 v;
  do {
    v = Vec3(g(rng), g(rng), g(rng));
  } while (v.norm() < 1e-6);
  return v.normalized();
}

/// Ray parity, majority of three random rays.
bool bruteInside(const LinkSurfaces& s, int link, const Vec3& p, std::mt19937_64& rng) {
  int votes = 0;
  for (int k = 0; k < 3; ++k) votes += bruteLine(s, link, p, randomUnit(rng), 0.0).size() % 2;
  return votes >= 2;
}

void bounds(const LinkSurfaces& s, int link, Vec3* lo, Vec3* hi) {
  Vec3 a, b, c;
  *lo = Vec3::Constant(1e300);
  *hi = Vec3::Constant(-1e300);
  for (int t = 0; t < s.numTriangles(link); ++t) {
    s.triangle(link, t, &a, &b, &c);
    for (const Vec3* v : {&a, &b, &c}) {
      *lo = lo->cwiseMin(*v);
      *hi = hi->cwiseMax(*v);
    }
  }
}

/// Query points: uniform in the box grown by 3 cm, near the surface (+-2 cm
/// along the normal), exactly on it, and far away (0.5 to 5 m).
std::vector<Vec3> queryPoints(const LinkSurfaces& s, int link, int n, std::mt19937_64& rng, bool far = true) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  Vec3 lo, hi;
  bounds(s, link, &lo, &hi);
  lo.array() -= 0.03;
  hi.array() += 0.03;
  std::vector<Vec3> pts;
  std::uniform_int_distribution<int> tri(0, s.numTriangles(link) - 1);
  for (int i = 0; i < n; ++i) {
    const int kind = i % 10;
    if (kind < 4) {
      pts.push_back(lo + (hi - lo).cwiseProduct(Vec3(U(rng), U(rng), U(rng))));
    } else if (kind < 9 || !far) {
      Vec3 a, b, c;
      const int t = tri(rng);
      s.triangle(link, t, &a, &b, &c);
      double u = U(rng), v = U(rng);
      if (u + v > 1.0) {
        u = 1.0 - u;
        v = 1.0 - v;
      }
      const Vec3 x = a + u * (b - a) + v * (c - a);
      const double offset = kind == 8 ? 0.0 : 0.04 * (U(rng) - 0.5);
      pts.push_back(x + offset * s.triangleNormal(link, t));
    } else {
      pts.push_back(0.5 * (lo + hi) + (0.5 + 4.5 * U(rng)) * randomUnit(rng));
    }
  }
  return pts;
}

// ---------------------------------------------------------------------------
// STL files written by the tests.

struct TempDir {
  TempDir() {
    path = fs::temp_directory_path() / ("contact_mesh_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string file(const std::string& name) const { return (path / name).string(); }
  static inline int counter = 0;
  fs::path path;
};

using Triangle = std::array<Vec3, 3>;

/// Cube [0, side]^3, 12 triangles, counter-clockwise seen from outside.
std::vector<Triangle> cube(double side) {
  auto v = [side](int i) -> Vec3 { return side * Vec3(i & 1, (i >> 1) & 1, (i >> 2) & 1); };
  const int f[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                        {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  std::vector<Triangle> out;
  for (const auto& t : f) out.push_back({v(t[0]), v(t[1]), v(t[2])});
  return out;
}

void writeBinaryStl(const std::string& path, const std::vector<Triangle>& tris, const std::string& header) {
  std::ofstream f(path, std::ios::binary);
  char h[80] = {};
  std::memcpy(h, header.data(), std::min<std::size_t>(80, header.size()));
  f.write(h, 80);
  const std::uint32_t n = static_cast<std::uint32_t>(tris.size());
  f.write(reinterpret_cast<const char*>(&n), 4);  // the test host is little-endian
  for (const Triangle& t : tris) {
    const float zero[3] = {0.0f, 0.0f, 0.0f};  // a wrong normal: the reader must ignore it
    f.write(reinterpret_cast<const char*>(zero), 12);
    for (const Vec3& v : t) {
      const float xyz[3] = {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())};
      f.write(reinterpret_cast<const char*>(xyz), 12);
    }
    const std::uint16_t attr = 0;
    f.write(reinterpret_cast<const char*>(&attr), 2);
  }
}

void writeAsciiStl(const std::string& path, const std::vector<Triangle>& tris) {
  std::ofstream f(path);
  f << "solid test cube\n";
  for (const Triangle& t : tris) {
    f << "  facet normal 0 0 1\n    outer loop\n";
    for (const Vec3& v : t) f << "      vertex " << v.x() << " " << v.y() << " " << v.z() << "\n";
    f << "    endloop\n  endfacet\n";
  }
  f << "endsolid test cube\n";
}

RobotModel singleLink(const std::string& mesh, const Pose& T_L_M = Pose(), const Vec3& scale = Vec3::Ones()) {
  RobotModel m;
  m.name = "one";
  m.root_link = "base";
  Link b;
  b.link_name = "link";
  b.joint_name = "joint";
  b.lower = -1.0;
  b.upper = 1.0;
  LinkMesh lm;
  lm.path = mesh;
  lm.T_L_M = T_L_M;
  lm.scale = scale;
  lm.link = "link";
  lm.element = "collision 1";
  b.meshes.push_back(lm);
  m.links.push_back(b);
  return m;
}

std::string errorOf(const std::string& path) {
  try {
    LinkSurfaces s(singleLink(path));
  } catch (const ModelError& e) {
    return e.what();
  }
  return "";
}

// ---------------------------------------------------------------------------
// STL reading

TEST(StlThroughAssimp, AsciiAndBinaryCubeLoadIdentically) {
  TempDir dir;
  const std::string ascii = dir.file("cube_ascii.stl");
  const std::string binary = dir.file("cube_binary.stl");
  writeAsciiStl(ascii, cube(0.5));
  // A binary file whose header starts with "solid", as some exporters write:
  // only the size check can tell it is binary.
  writeBinaryStl(binary, cube(0.5), "solid cube exported as binary");
  const TriangleMesh ma = readMesh(ascii);
  const TriangleMesh mb = readMesh(binary);
  ASSERT_EQ(ma.vertices.size(), 8u);  // welded: 36 corners, 8 vertices
  ASSERT_EQ(ma.triangles.size(), 12u);
  ASSERT_EQ(mb.vertices.size(), ma.vertices.size());
  ASSERT_EQ(mb.triangles.size(), ma.triangles.size());
  for (std::size_t i = 0; i < ma.vertices.size(); ++i) EXPECT_EQ(ma.vertices[i], mb.vertices[i]) << i;
  for (std::size_t i = 0; i < ma.triangles.size(); ++i) EXPECT_EQ(ma.triangles[i], mb.triangles[i]) << i;

  LinkSurfaces sa(singleLink(ascii));
  LinkSurfaces sb(singleLink(binary));
  ASSERT_EQ(sa.numTriangles(0), 12);
  ASSERT_EQ(sb.numTriangles(0), 12);
  const Vec3 centre(0.25, 0.25, 0.25);
  for (int t = 0; t < 12; ++t) {
    Vec3 a1, b1, c1, a2, b2, c2;
    sa.triangle(0, t, &a1, &b1, &c1);
    sb.triangle(0, t, &a2, &b2, &c2);
    EXPECT_EQ(a1, a2);
    EXPECT_EQ(b1, b2);
    EXPECT_EQ(c1, c2);
    EXPECT_EQ(sa.triangleNormal(0, t), sb.triangleNormal(0, t));
    // Normals from the winding (the files store wrong ones): outward, unit.
    EXPECT_GT(sa.triangleNormal(0, t).dot((a1 + b1 + c1) / 3.0 - centre), 0.0);
    EXPECT_NEAR(sa.triangleNormal(0, t).norm(), 1.0, 1e-15);
    EXPECT_TRUE(sa.touchable(0, t));  // no neighbours: nothing is hidden
  }
  EXPECT_NEAR(sa.touchableArea(0), 6 * 0.25, 1e-15);
  EXPECT_NEAR(sa.signedDistance(0, centre), -0.25, 1e-15);
  EXPECT_NEAR(sb.signedDistance(0, Vec3(1.0, 0.25, 0.25)), 0.5, 1e-15);
}

TEST(StlThroughAssimp, BadFilesThrowModelErrorNamingTheFile) {
  TempDir dir;
  const std::string good = dir.file("good.stl");
  writeBinaryStl(good, cube(1.0), "binary");
  std::string bytes;
  {
    std::ifstream in(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  ASSERT_EQ(bytes.size(), 84u + 50u * 12u);

  const std::string missing = dir.file("missing_mesh.stl");
  const std::string truncated = dir.file("truncated_mesh.stl");
  std::ofstream(truncated, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size() - 10));
  const std::string garbage = dir.file("garbage_mesh.stl");
  {
    std::mt19937 rng(7);
    std::string junk(1000, '\0');
    for (char& ch : junk) ch = static_cast<char>(rng() & 0xff);
    junk[0] = 'x';  // not "solid"
    std::ofstream(garbage, std::ios::binary) << junk;
  }
  const std::string bad_ascii = dir.file("bad_ascii_mesh.stl");
  std::ofstream(bad_ascii) << "solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 zero\n";
  const std::string empty = dir.file("empty_mesh.stl");
  std::ofstream(empty).close();
  const std::string zero = dir.file("zero_mesh.stl");
  writeBinaryStl(zero, {}, "binary");
  const std::string no_facets = dir.file("no_facets_mesh.stl");
  std::ofstream(no_facets) << "solid nothing\nendsolid nothing\n";

  struct Case {
    std::string path, words;
  };
  for (const Case& c : {Case{missing, "cannot open"}, Case{truncated, "STL file"}, Case{garbage, "STL storage"},
                        Case{bad_ascii, "as a real number"}, Case{empty, "empty"}, Case{zero, "no facets"},
                        Case{no_facets, "no vertices"}}) {
    const std::string msg = errorOf(c.path);
    EXPECT_NE(msg.find(c.path), std::string::npos) << "message '" << msg << "' does not name " << c.path;
    EXPECT_NE(msg.find(c.words), std::string::npos) << "message '" << msg << "' does not say '" << c.words << "'";
    EXPECT_THROW(readMesh(c.path), ModelError) << c.path;
  }
  EXPECT_NO_THROW(readMesh(good));
}

TEST(LinkSurfaces, MeshPoseAndScaleAreAppliedAndAMirrorIsRefused) {
  TempDir dir;
  const std::string path = dir.file("cube.stl");
  writeBinaryStl(path, cube(1.0), "binary");
  Pose T;
  T.R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  T.p = Vec3(0.1, -0.2, 0.3);
  try {
    LinkSurfaces mirrored(singleLink(path, T, Vec3(0.2, 0.1, -0.05)));
    ADD_FAILURE() << "a mirroring scale was accepted";
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("link 'link' collision 1 (mesh '" + path + "'): scale"), std::string::npos)
        << e.what();
  }
  const Vec3 scale(0.2, 0.1, 0.05);
  LinkSurfaces s(singleLink(path, T, scale));
  const TriangleMesh raw = readMesh(path);
  ASSERT_EQ(s.numTriangles(0), 12);
  const Vec3 centre = T * Vec3(scale.cwiseProduct(Vec3(0.5, 0.5, 0.5)));
  for (int t = 0; t < 12; ++t) {
    Vec3 a, b, c;
    s.triangle(0, t, &a, &b, &c);
    for (const Vec3* v : {&a, &b, &c}) {  // every corner is a transformed file vertex
      double best = 1e9;
      for (const Vec3& r : raw.vertices) best = std::min(best, (T * Vec3(scale.cwiseProduct(r)) - *v).norm());
      EXPECT_LT(best, 1e-15);
    }
    EXPECT_GT(s.triangleNormal(0, t).dot((a + b + c) / 3.0 - centre), 0.0) << "triangle " << t << " faces inward";
  }
  EXPECT_NEAR(s.signedDistance(0, centre), -0.025, 1e-15);  // half the thinnest side
  EXPECT_NEAR(s.touchableArea(0), 2 * (0.2 * 0.1 + 0.1 * 0.05 + 0.2 * 0.05), 1e-15);
}

TEST(LinkSurfaces, BodyWithoutMeshesHasNoSurface) {
  RobotModel m;
  m.links.resize(2);
  LinkSurfaces s(m);
  EXPECT_EQ(s.numLinks(), 2);
  EXPECT_FALSE(s.hasSurface(1));
  EXPECT_EQ(s.numTriangles(1), 0);
  SurfacePoint sp;
  EXPECT_FALSE(s.closestPoint(1, Vec3::Zero(), &sp));
  EXPECT_FALSE(s.closestTouchablePoint(1, Vec3::Zero(), &sp));
  EXPECT_TRUE(std::isinf(s.signedDistance(1, Vec3::Zero())));
  LineHit hits[4];
  EXPECT_EQ(s.intersectLine(1, Vec3::Zero(), Vec3::UnitX(), hits, 4), 0);
  EXPECT_EQ(s.samplePoint(1, 0.5, 0.5, 0.5).triangle, -1);
  EXPECT_FALSE(s.hasSurface(5));  // out of range: no surface, no crash
}

TEST(LinkSurfaces, LineThroughCubeKnownAnswer) {
  TempDir dir;
  const std::string path = dir.file("cube.stl");
  writeBinaryStl(path, cube(1.0), "binary");
  LinkSurfaces s(singleLink(path));
  LineHit hits[8];
  // Through the face centres, which lie on the faces' diagonals: each crossing
  // is on an edge shared by two triangles and must count once.
  const Vec3 o(-1.0, 0.5, 0.5);
  const Vec3 d(0.5, 0.0, 0.0);
  ASSERT_EQ(s.intersectLine(0, o, d, hits, 8), 2);
  EXPECT_NEAR(hits[0].t, 2.0, 1e-15);
  EXPECT_NEAR(hits[1].t, 4.0, 1e-15);
  EXPECT_TRUE(hits[0].entering);
  EXPECT_FALSE(hits[1].entering);
  EXPECT_TRUE(hits[0].point.isApprox(Vec3(0.0, 0.5, 0.5), 1e-15));
  EXPECT_TRUE(hits[0].normal.isApprox(-Vec3::UnitX(), 1e-15));
  EXPECT_TRUE(hits[1].normal.isApprox(Vec3::UnitX(), 1e-15));
  // The line is infinite: an origin beyond the cube gives negative t.
  ASSERT_EQ(s.intersectLine(0, Vec3(30.0, 0.5, 0.5), d, hits, 8), 2);
  EXPECT_NEAR(hits[0].t, -60.0, 1e-12);
  EXPECT_NEAR(hits[1].t, -58.0, 1e-12);
  // max_hits keeps the nearest ones.
  ASSERT_EQ(s.intersectLine(0, o, d, hits, 1), 1);
  EXPECT_NEAR(hits[0].t, 2.0, 1e-15);
  // A miss.
  EXPECT_EQ(s.intersectLine(0, Vec3(-1.0, 1.5, 0.5), d, hits, 8), 0);
}

TEST(LinkSurfaces, OneTriangleTreeKnownAnswers) {
  // A tree whose root is its only leaf: both walks (closest point, line)
  // start from it.  The triangle (0,0,0) (1,0,0) (0,1,0), normal +z.
  TempDir dir;
  const std::string path = dir.file("one.stl");
  writeBinaryStl(path, {Triangle{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)}}, "binary");
  LinkSurfaces s(singleLink(path));
  ASSERT_EQ(s.numTriangles(0), 1);
  ASSERT_TRUE(s.touchable(0, 0));
  SurfacePoint sp;
  ASSERT_TRUE(s.closestPoint(0, Vec3(0.25, 0.25, 0.5), &sp));
  EXPECT_TRUE(sp.point.isApprox(Vec3(0.25, 0.25, 0.0), 1e-15));
  EXPECT_NEAR(sp.distance, 0.5, 1e-15);
  EXPECT_EQ(sp.triangle, 0);
  for (const int hint : {-1, 0, 7}) {  // none, the triangle, out of range
    ASSERT_TRUE(s.closestTouchablePoint(0, Vec3(2.0, 2.0, -1.0), hint, &sp)) << hint;
    EXPECT_TRUE(sp.point.isApprox(Vec3(0.5, 0.5, 0.0), 1e-15)) << hint << ": " << sp.point.transpose();
    EXPECT_NEAR(sp.distance, std::sqrt(2 * 1.5 * 1.5 + 1.0), 1e-15) << hint;
    EXPECT_TRUE(sp.normal.isApprox(Vec3::UnitZ(), 1e-15)) << hint;
  }
  LineHit hits[4];
  ASSERT_EQ(s.intersectLine(0, Vec3(0.2, 0.3, 1.0), Vec3(0.0, 0.0, -2.0), hits, 4), 1);
  EXPECT_NEAR(hits[0].t, 0.5, 1e-15);
  EXPECT_TRUE(hits[0].point.isApprox(Vec3(0.2, 0.3, 0.0), 1e-15));
  EXPECT_TRUE(hits[0].entering);
  // Slanted (every direction component non-zero, the slab walk), and a miss.
  ASSERT_EQ(s.intersectLine(0, Vec3(0.0, 0.0, 1.0), Vec3(0.1, 0.2, -1.0), hits, 4), 1);
  EXPECT_TRUE(hits[0].point.isApprox(Vec3(0.1, 0.2, 0.0), 1e-15));
  EXPECT_EQ(s.intersectLine(0, Vec3(0.9, 0.9, 1.0), Vec3(0.01, 0.01, -1.0), hits, 4), 0);
  EXPECT_EQ(s.intersectLineBullet(0, Vec3(0.0, 0.0, 1.0), Vec3(0.1, 0.2, -1.0), hits, 4), 1);
}

TEST(LinkSurfaces, SignedDistanceAtSharpEdgesAndVertices) {
  // A regular tetrahedron: its edges turn by more than 90 degrees (adjacent
  // normals have a negative dot product), so outside points near an edge or
  // vertex get the wrong sign from the normal of the one face that happens to
  // be picked.  The exact reference is the four half-space tests.
  TempDir dir;
  const std::string path = dir.file("tet.stl");
  const double k = 0.05;
  const Vec3 v[4] = {k * Vec3(1, 1, 1), k * Vec3(1, -1, -1), k * Vec3(-1, 1, -1), k * Vec3(-1, -1, 1)};
  std::vector<Triangle> tris;
  for (int skip = 0; skip < 4; ++skip) {
    Triangle t;
    int j = 0;
    for (int i = 0; i < 4; ++i) {
      if (i != skip) t[j++] = v[i];
    }
    if ((t[1] - t[0]).cross(t[2] - t[0]).dot(v[skip] - t[0]) > 0.0) std::swap(t[1], t[2]);  // outward
    tris.push_back(t);
  }
  writeBinaryStl(path, tris, "binary");
  LinkSurfaces s(singleLink(path));
  ASSERT_EQ(s.numTriangles(0), 4);
  auto inside = [&](const Vec3& p) {
    for (int t = 0; t < 4; ++t) {
      Vec3 a, b, c;
      s.triangle(0, t, &a, &b, &c);
      if ((p - a).dot(s.triangleNormal(0, t)) >= 0.0) return false;
    }
    return true;
  };
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int checked = 0, inside_count = 0;
  for (int i = 0; i < 20000; ++i) {
    // Around a random vertex or edge point, within 2 cm.
    const Vec3 a = v[i % 4];
    const Vec3 b = v[(i / 4 + 1 + i % 4) % 4];
    const Vec3 x = i % 3 == 0 ? a : Vec3(a + U(rng) * (b - a));
    const Vec3 p = x + 0.02 * U(rng) * randomUnit(rng);
    const double sd = s.signedDistance(0, p);
    if (std::abs(sd) < 1e-9) continue;
    ASSERT_EQ(sd < 0.0, inside(p)) << "p " << p.transpose() << " sd " << sd;
    ASSERT_NEAR(std::abs(sd), bruteDistance(s, 0, p), 1e-15);
    ++checked;
    inside_count += sd < 0.0;
  }
  EXPECT_GT(checked, 19000);
  EXPECT_GT(inside_count, 1000);
}

TEST(LinkSurfaces, SampleWithinATriangleIsUniform) {
  // One right triangle (an open mesh is allowed): the mean of the samples is
  // the centroid and the corner region nearer a than the midlines holds 1/4.
  TempDir dir;
  const std::string path = dir.file("tri.stl");
  writeBinaryStl(path, {Triangle{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)}}, "binary");
  LinkSurfaces s(singleLink(path));
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int n = 100000;
  Vec3 sum = Vec3::Zero();
  int corner = 0;
  for (int i = 0; i < n; ++i) {
    const SurfacePoint p = s.samplePoint(0, U(rng), U(rng), U(rng));
    sum += p.point;
    if (p.point.x() + p.point.y() < 0.5) ++corner;
  }
  const Vec3 mean = sum / n;
  const double se_xy = std::sqrt(1.0 / 18.0 / n);  // var of x on this triangle is 1/18
  EXPECT_NEAR(mean.x(), 1.0 / 3.0, 3 * se_xy);
  EXPECT_NEAR(mean.y(), 1.0 / 3.0, 3 * se_xy);
  EXPECT_EQ(mean.z(), 0.0);
  EXPECT_NEAR(static_cast<double>(corner) / n, 0.25, 3 * std::sqrt(0.25 * 0.75 / n));
}

// ---------------------------------------------------------------------------
// The LWR4+ meshes

class LwrSurfaces : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = std::make_unique<RobotModel>(loadUrdf(kUrdf));
    const auto t0 = std::chrono::steady_clock::now();
    surfaces_ = std::make_unique<LinkSurfaces>(*model_);
    const auto t1 = std::chrono::steady_clock::now();
    std::printf("LinkSurfaces(lwr4plus) built in %.0f ms\n",
                std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  static void TearDownTestSuite() {
    surfaces_.reset();
    model_.reset();
  }
  static std::unique_ptr<RobotModel> model_;
  static std::unique_ptr<LinkSurfaces> surfaces_;
};
std::unique_ptr<RobotModel> LwrSurfaces::model_;
std::unique_ptr<LinkSurfaces> LwrSurfaces::surfaces_;

TEST_F(LwrSurfaces, LoadsEveryLink) {
  const LinkSurfaces& s = *surfaces_;
  ASSERT_EQ(s.numLinks(), 7);
  const int expected[7] = {1724, 1724, 1724, 1724, 1724, 3680, 380};  // the URDF's comments
  for (int b = 0; b < 7; ++b) {
    EXPECT_TRUE(s.hasSurface(b));
    EXPECT_EQ(s.numTriangles(b), expected[b]) << "link " << b;
  }
}

TEST_F(LwrSurfaces, ClosestPointMatchesBruteForce) {
  const LinkSurfaces& s = *surfaces_;
  std::mt19937_64 rng(1);
  for (int b = 0; b < s.numLinks(); ++b) {
    int inside = 0;
    const std::vector<Vec3> pts = queryPoints(s, b, 2000, rng);
    for (const Vec3& p : pts) {
      SurfacePoint sp;
      ASSERT_TRUE(s.closestPoint(b, p, &sp));
      const double ref = bruteDistance(s, b, p);
      ASSERT_NEAR(sp.distance, ref, 1e-12) << "link " << b << " p " << p.transpose();
      ASSERT_GE(sp.triangle, 0);
      ASSERT_LT(sp.triangle, s.numTriangles(b));
      Vec3 a, bb, c;
      s.triangle(b, sp.triangle, &a, &bb, &c);
      EXPECT_LT(pointTriangleDistance(sp.point, a, bb, c), 1e-12);  // on the triangle it names
      EXPECT_NEAR((p - sp.point).norm(), sp.distance, 1e-12);
      EXPECT_EQ(sp.normal, s.triangleNormal(b, sp.triangle));
      EXPECT_NEAR(sp.normal.norm(), 1.0, 1e-14);
      if (s.signedDistance(b, p) < 0.0) ++inside;
    }
    // The set covers both sides of the surface.
    EXPECT_GT(inside, 200) << "link " << b;
    EXPECT_LT(inside, 1800) << "link " << b;
  }
}

TEST_F(LwrSurfaces, ClosestTouchablePointMatchesBruteForce) {
  const LinkSurfaces& s = *surfaces_;
  std::mt19937_64 rng(2);
  for (int b = 0; b < s.numLinks(); ++b) {
    for (const Vec3& p : queryPoints(s, b, 500, rng)) {
      SurfacePoint sp;
      ASSERT_TRUE(s.closestTouchablePoint(b, p, &sp));
      ASSERT_NEAR(sp.distance, bruteDistance(s, b, p, true), 1e-12) << "link " << b << " p " << p.transpose();
      EXPECT_TRUE(s.touchable(b, sp.triangle));
      EXPECT_NEAR((p - sp.point).norm(), sp.distance, 1e-12);
    }
  }
}

TEST(StartUpOrder, TheFirstBadLinkIsNamedWhicheverMeshIsBuiltFirst) {
  // The meshes are built largest file first, but the error is the first
  // bad link's, as a loop in link order gives it: link 1's file is missing
  // (built last), link 2's is a large file that is no mesh (built first).
  TempDir dir;
  const std::string missing = dir.file("missing_link1.stl");
  const std::string garbage = dir.file("garbage_link2.stl");
  {
    std::ofstream f(garbage);
    for (int i = 0; i < 20000; ++i) f << "this is not a mesh\n";
  }
  RobotModel model = singleLink(missing);
  Link second = model.links[0];
  second.link_name = "link2";
  second.joint_name = "joint2";
  second.meshes[0].path = garbage;
  second.meshes[0].link = "link2";
  model.links.push_back(second);
  auto errorWith = [&model](const ForEachTask& runner) {
    SurfaceOptions options;
    options.for_each = runner;
    try {
      LinkSurfaces s(model, options);
    } catch (const ModelError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  std::vector<std::string> errors;
  errors.push_back(errorWith(ForEachTask()));  // in order, on this thread
  // First to last, stopping at the first task that throws.
  errors.push_back(errorWith([](int count, const std::function<void(int)>& task) {
    for (int k = 0; k < count; ++k) task(k);
  }));
  errors.push_back(errorWith([](int count, const std::function<void(int)>& task) {
    for (int k = count - 1; k >= 0; --k) task(k);
  }));
  for (const std::string& e : errors) {
    EXPECT_NE(e.find("missing_link1.stl"), std::string::npos) << e;
    EXPECT_EQ(e.find("garbage_link2.stl"), std::string::npos) << e;
  }
}

TEST_F(LwrSurfaces, AnyOrderOfTheStartUpTasksGivesTheSameSurfaces) {
  // SurfaceOptions::for_each may run the per-link tasks in any order (contactd
  // runs them on threads).  A runner that runs them last first, and records
  // how many it was given, builds surfaces that answer as the default's do,
  // bit for bit: the touchable flags, the areas, the hinted closest-point
  // queries (which read the near lists) and the line queries.
  std::vector<int> counts;
  SurfaceOptions options;
  options.for_each = [&counts](int count, const std::function<void(int)>& task) {
    counts.push_back(count);
    for (int k = count - 1; k >= 0; --k) task(k);
  };
  const LinkSurfaces reversed(*model_, options);
  const LinkSurfaces& s = *surfaces_;
  // Reading and building the meshes (root and 7 links), then the hidden
  // faces and, in the same task, the near lists of the 7 links with a mesh.
  EXPECT_EQ(counts, (std::vector<int>{8, 7}));
  std::mt19937_64 rng(21);
  int hinted = 0, lines = 0;
  for (int b = 0; b < s.numLinks(); ++b) {
    ASSERT_EQ(reversed.numTriangles(b), s.numTriangles(b));
    int hidden = 0;
    for (int t = 0; t < s.numTriangles(b); ++t) {
      ASSERT_EQ(reversed.touchable(b, t), s.touchable(b, t)) << "link " << b << " triangle " << t;
      hidden += s.touchable(b, t) ? 0 : 1;
    }
    EXPECT_EQ(reversed.touchableArea(b), s.touchableArea(b));
    if (b < 6) {
      EXPECT_GT(hidden, 0) << "link " << b;  // each has a joint interface
    }
    SurfacePoint prev;
    for (const Vec3& p : queryPoints(s, b, 400, rng, false)) {
      SurfacePoint x, y;
      const bool ok_x = s.closestTouchablePoint(b, p, prev.triangle, &x);
      const bool ok_y = reversed.closestTouchablePoint(b, p, prev.triangle, &y);
      ASSERT_EQ(ok_x, ok_y);
      if (!ok_x) continue;
      ASSERT_EQ(x.triangle, y.triangle);
      ASSERT_EQ(x.point, y.point);
      ASSERT_EQ(x.distance, y.distance);
      hinted += prev.triangle >= 0 ? 1 : 0;
      prev = x;
      const Vec3 dir = randomUnit(rng);
      LineHit hx[16], hy[16];
      const int nx = s.intersectLine(b, p, dir, hx, 16);
      ASSERT_EQ(reversed.intersectLine(b, p, dir, hy, 16), nx);
      for (int k = 0; k < nx; ++k) {
        ASSERT_EQ(hx[k].triangle, hy[k].triangle);
        ASSERT_EQ(hx[k].t, hy[k].t);
      }
      lines += nx;
    }
  }
  EXPECT_GT(hinted, 2500);
  EXPECT_GT(lines, 2000);
}

TEST_F(LwrSurfaces, HintedClosestTouchablePointIsTheUnhintedQuery) {
  // The warm-started query (a triangle's distance as the walk's first
  // bound) against the unhinted tree walk on every link: the same point,
  // triangle and normal, bit for bit, ties included.  Points: a touchable
  // surface point moved by a random-walk step (2 mm per axis, the filter's
  // motion_std), by 2 cm, and exactly on the surface (every tie of a shared
  // edge or vertex is on the table there); hints: the start's triangle, a
  // random one (hidden ones too), -1 and out of range.
  const LinkSurfaces& s = *surfaces_;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int queries = 0, hinted_by_start = 0, vertex_or_edge = 0;
  for (int b = 0; b < s.numLinks(); ++b) {
    const int nt = s.numTriangles(b);
    std::uniform_int_distribution<int> anyTri(0, nt - 1);
    for (double step : {0.0, 0.002, 0.02}) {
      std::normal_distribution<double> g(0.0, step > 0.0 ? step : 1.0);
      for (int k = 0; k < 1500; ++k) {
        SurfacePoint start = s.samplePoint(b, U(rng), U(rng), U(rng));
        if (step == 0.0 && k % 3 == 0) {  // a corner of the triangle: a tie of every face around it
          Vec3 a, bb, c;
          s.triangle(b, start.triangle, &a, &bb, &c);
          start.point = k % 2 == 0 ? a : Vec3(0.5 * (a + bb));
          ++vertex_or_edge;
        }
        const Vec3 p = step > 0.0 ? Vec3(start.point + Vec3(g(rng), g(rng), g(rng))) : start.point;
        SurfacePoint ref;
        ASSERT_TRUE(s.closestTouchablePoint(b, p, &ref));
        const int hints[4] = {start.triangle, anyTri(rng), -1, nt + 5};
        for (int h : hints) {
          SurfacePoint got;
          ASSERT_TRUE(s.closestTouchablePoint(b, p, h, &got));
          ASSERT_EQ(got.triangle, ref.triangle) << "link " << b << " hint " << h << " p " << p.transpose();
          ASSERT_EQ((got.point - ref.point).norm(), 0.0) << "link " << b << " hint " << h;
          ASSERT_EQ(got.normal, ref.normal);
          ASSERT_EQ(got.distance, ref.distance);
          ++queries;
        }
        hinted_by_start += ref.triangle == start.triangle;
      }
    }
  }
  EXPECT_EQ(queries, 7 * 3 * 1500 * 4);
  EXPECT_GT(vertex_or_edge, 3000);
  EXPECT_GT(hinted_by_start, 7 * 1500);  // the start's triangle is often the answer: the hint is a good bound
}

TEST_F(LwrSurfaces, LocalCandidatesHoldEveryTriangleThatCanBeNearest) {
  // What the hinted query's shortcut rests on: for a query point p at
  // distance d < 2 r from a touchable triangle t (r its list's reach), every
  // touchable triangle nearer to p than 2 r - d is in t's list.  Checked by
  // brute force over the whole link for random-walk steps (2 mm per axis,
  // the filter's motion_std) from random touchable points; the steps the
  // shortcut can take are most of them.
  const LinkSurfaces& s = *surfaces_;
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 0.002);
  std::vector<int> list;
  for (int b = 0; b < s.numLinks(); ++b) {
    int with_list = 0, within = 0, checked = 0;
    const int n = 300;
    for (int k = 0; k < n; ++k) {
      const SurfacePoint start = s.samplePoint(b, U(rng), U(rng), U(rng));
      double reach = 0.0;
      const int count = s.localCandidates(b, start.triangle, &reach, &list);
      ASSERT_EQ(count, static_cast<int>(list.size()));
      if (count == 0) continue;
      ++with_list;
      ASSERT_EQ(list.front(), start.triangle);
      EXPECT_LE(count, LinkSurfaces::kNearCandidates);
      EXPECT_GE(reach, 1.5e-3);
      const Vec3 p = start.point + Vec3(g(rng), g(rng), g(rng));
      Vec3 a, bb, c;
      s.triangle(b, start.triangle, &a, &bb, &c);
      const double d = pointTriangleDistance(p, a, bb, c);
      if (!(d < 2.0 * reach)) continue;
      ++within;
      for (int t = 0; t < s.numTriangles(b); ++t) {
        if (!s.touchable(b, t)) continue;
        s.triangle(b, t, &a, &bb, &c);
        if (pointTriangleDistance(p, a, bb, c) < 2.0 * reach - d) {
          ++checked;
          ASSERT_NE(std::find(list.begin(), list.end(), t), list.end())
              << "link " << b << " list of " << start.triangle << " misses " << t;
        }
      }
    }
    EXPECT_GE(with_list, 0.98 * n) << "link " << b;  // nearly all the touchable area has lists on these meshes
    EXPECT_GT(within, 0.9 * n) << "link " << b;      // and most steps stay within their reach
    EXPECT_GT(checked, within) << "link " << b;
  }
}

TEST(LinkSurfaces, HiddenFacesOfOverlappingFinePartsAreTheOtherPartsWinding) {
  // Two spheres of 2 cm radius in about 2,200 triangles each, 2.5 cm apart,
  // as two parts of one link: a face is hidden where its centroid, 1 mm out,
  // has the other part's winding number above 1/2.  The construction takes
  // a large part's own winding from a tree with a bound (and the exact sum
  // only where the bound does not decide); here the other part's winding is
  // summed triangle by triangle (solid angle as the sum of the fan's
  // spherical triangles' excess, l'Huilier's theorem, written apart from
  // the library's Van Oosterom-Strackee form).
  TempDir dir;
  const int nu = 24, nv = 48;
  const double r = 0.02;
  std::vector<Triangle> parts[2];
  const Vec3 centres[2] = {Vec3::Zero(), Vec3(0.025, 0.003, -0.002)};
  std::vector<LinkMesh> meshes;
  for (int k = 0; k < 2; ++k) {
    auto P = [&](int i, int j) -> Vec3 {
      const double pi = 3.14159265358979323846, th = pi * i / nu, ph = 2.0 * pi * j / nv;
      return centres[k] + Vec3(r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph), r * std::cos(th));
    };
    for (int i = 0; i < nu; ++i) {
      for (int j = 0; j < nv; ++j) {
        if (i > 0) parts[k].push_back(Triangle{P(i, j), P(i + 1, j), P(i + 1, j + 1)});
        if (i < nu - 1) parts[k].push_back(Triangle{P(i, j), P(i + 1, j + 1), P(i, j + 1)});
      }
    }
    const std::string path = dir.file("part" + std::to_string(k) + ".stl");
    writeBinaryStl(path, parts[k], "binary");
    LinkMesh lm;
    lm.path = path;
    lm.link = "link";
    lm.element = "collision " + std::to_string(k + 1);
    meshes.push_back(lm);
  }
  RobotModel model = singleLink(meshes[0].path);
  model.links[0].meshes = meshes;
  const LinkSurfaces s(model);
  const int n0 = s.numTriangles(0) / 2;
  ASSERT_EQ(s.numTriangles(0), 2 * n0);
  ASSERT_GT(n0, 2000);
  // Solid angle of triangle abc at p by l'Huilier: tan(E/4) from the sides'
  // arc lengths; signed positive where p sees the back (as an inner point of
  // a counter-clockwise outward face does).
  auto solid = [](const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 u = (a - p).normalized(), v = (b - p).normalized(), w = (c - p).normalized();
    const double ab = std::acos(std::clamp(u.dot(v), -1.0, 1.0)), bc = std::acos(std::clamp(v.dot(w), -1.0, 1.0)),
                 ca = std::acos(std::clamp(w.dot(u), -1.0, 1.0));
    const double sp = 0.5 * (ab + bc + ca);
    const double t =
        std::tan(0.5 * sp) * std::tan(0.5 * (sp - ab)) * std::tan(0.5 * (sp - bc)) * std::tan(0.5 * (sp - ca));
    const double e = 4.0 * std::atan(std::sqrt(std::max(0.0, t)));
    return u.dot(v.cross(w)) > 0.0 ? e : -e;
  };
  int hidden = 0, checked = 0;
  for (int t = 0; t < s.numTriangles(0); t += 3) {  // every third face (the sums are slow)
    Vec3 a, b, c;
    s.triangle(0, t, &a, &b, &c);
    const Vec3 x = (a + b + c) / 3.0 + 1e-3 * s.triangleNormal(0, t);
    const int other = t < n0 ? 1 : 0;
    double w = 0.0;
    for (int u = other * n0; u < (other + 1) * n0; ++u) {
      Vec3 ua, ub, uc;
      s.triangle(0, u, &ua, &ub, &uc);
      w += solid(x, ua, ub, uc);
    }
    w /= 4.0 * 3.14159265358979323846;
    if (std::abs(w - 0.5) < 1e-6) continue;
    EXPECT_EQ(s.touchable(0, t), !(w > 0.5)) << "triangle " << t << " winding " << w;
    hidden += w > 0.5;
    ++checked;
  }
  EXPECT_GT(checked, 2 * n0 / 3 - 10);
  EXPECT_GT(hidden, 100);
  EXPECT_LT(hidden, n0 / 3);
}

TEST(LinkSurfaces, AFineMeshGetsNoLocalListsAndTheSameAnswers) {
  // A sphere of 2 cm radius in about 20,000 triangles (0.5 mm apart): 64
  // candidates would reach about 1.1 mm, where the filter's 2 mm steps mostly
  // leave a list, so start-up builds none and the walk answers: every hinted
  // query the unhinted one, bit for bit.
  TempDir dir;
  const std::string path = dir.file("fine_sphere.stl");
  const int nu = 100, nv = 100;
  const double r = 0.02;
  auto P = [&](int i, int j) {
    const double pi = 3.14159265358979323846, th = pi * i / nu, ph = 2.0 * pi * j / nv;
    return Vec3(r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph), r * std::cos(th));
  };
  std::vector<Triangle> tris;
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {  // counter-clockwise seen from outside
      if (i > 0) tris.push_back(Triangle{P(i, j), P(i + 1, j), P(i + 1, j + 1)});
      if (i < nu - 1) tris.push_back(Triangle{P(i, j), P(i + 1, j + 1), P(i, j + 1)});
    }
  }
  writeBinaryStl(path, tris, "binary");
  LinkSurfaces s(singleLink(path));
  ASSERT_GT(s.numTriangles(0), 19000);
  ASSERT_EQ(s.numTouchable(0), s.numTriangles(0));
  for (int t = 0; t < s.numTriangles(0); ++t) {
    double reach = -1.0;
    ASSERT_EQ(s.localCandidates(0, t, &reach), 0) << "triangle " << t;
    ASSERT_EQ(reach, 0.0);
  }
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 0.002);
  for (int k = 0; k < 2000; ++k) {
    const SurfacePoint start = s.samplePoint(0, U(rng), U(rng), U(rng));
    const Vec3 p = start.point + Vec3(g(rng), g(rng), g(rng));
    SurfacePoint ref, got;
    ASSERT_TRUE(s.closestTouchablePoint(0, p, &ref));
    ASSERT_TRUE(s.closestTouchablePoint(0, p, start.triangle, &got));
    ASSERT_EQ(got.triangle, ref.triangle);
    ASSERT_EQ((got.point - ref.point).norm(), 0.0);
    EXPECT_NEAR(ref.distance, std::abs(p.norm() - r), 2e-5);  // the facets lie within 2e-5 m of the sphere
  }
}

TEST(LinkSurfaces, HugeTrianglesKeepTheirListsAndTheSameAnswers) {
  // A plate of 1 m x 0.6 m x 2 cm in 12 triangles, each up to 1.2 m across:
  // its lists' lanes hold boxes far beyond their 16-bit range (0.25 m from
  // the triangle's centroid), clamped, and most query points lie beyond the
  // prefilter's reach (0.23 m), where a list is read without it.  Either
  // way the hinted answer is the walk's, bit for bit.
  TempDir dir;
  const std::string path = dir.file("plate.stl");
  writeBinaryStl(path, cube(1.0), "binary");
  LinkSurfaces s(singleLink(path, Pose(), Vec3(1.0, 0.6, 0.02)));
  ASSERT_EQ(s.numTriangles(0), 12);
  for (int t = 0; t < 12; ++t) {
    double reach = 0.0;
    ASSERT_GT(s.localCandidates(0, t, &reach), 1) << "triangle " << t;
    ASSERT_EQ(reach, LinkSurfaces::kNearReachMax);
  }
  std::mt19937_64 rng(14);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int near_centroid = 0, beyond = 0;
  for (double step : {0.0, 0.002, 0.004}) {
    std::normal_distribution<double> g(0.0, step > 0.0 ? step : 1.0);
    for (int k = 0; k < 3000; ++k) {
      const SurfacePoint start = s.samplePoint(0, U(rng), U(rng), U(rng));
      const Vec3 p = step > 0.0 ? Vec3(start.point + Vec3(g(rng), g(rng), g(rng))) : start.point;
      Vec3 a, b, c;
      s.triangle(0, start.triangle, &a, &b, &c);
      const double from_centroid = (p - (a + b + c) / 3.0).cwiseAbs().maxCoeff();
      near_centroid += from_centroid < 0.2;
      beyond += from_centroid > 0.24;
      SurfacePoint ref, got;
      ASSERT_TRUE(s.closestTouchablePoint(0, p, &ref));
      ASSERT_TRUE(s.closestTouchablePoint(0, p, start.triangle, &got));
      ASSERT_EQ(got.triangle, ref.triangle) << "p " << p.transpose();
      ASSERT_EQ((got.point - ref.point).norm(), 0.0);
      ASSERT_EQ(got.distance, ref.distance);
    }
  }
  EXPECT_GT(near_centroid, 1000);
  EXPECT_GT(beyond, 1000);
}

TEST_F(LwrSurfaces, SignedDistanceSignMatchesRayParity) {
  const LinkSurfaces& s = *surfaces_;
  std::mt19937_64 rng(3);
  for (int b = 0; b < s.numLinks(); ++b) {
    int checked = 0, inside = 0;
    for (const Vec3& p : queryPoints(s, b, 2000, rng, /*far=*/false)) {
      const double sd = s.signedDistance(b, p);
      SurfacePoint sp;
      ASSERT_TRUE(s.closestPoint(b, p, &sp));
      ASSERT_NEAR(std::abs(sd), sp.distance, 1e-15);
      if (sp.distance < 1e-6) continue;  // on the surface: either sign is right
      const bool in = bruteInside(s, b, p, rng);
      ASSERT_EQ(sd < 0.0, in) << "link " << b << " p " << p.transpose() << " sd " << sd;
      ++checked;
      inside += in;
    }
    EXPECT_GT(checked, 1500);
    EXPECT_GT(inside, 300) << "link " << b;
  }
}

TEST_F(LwrSurfaces, SignedDistanceNearEdgesAndVertices) {
  // Points just off every vertex and edge midpoint, outward along the normal
  // of an adjacent face plus a little along the feature's own direction: the
  // closest feature is the edge or vertex, where the sign of a single face
  // normal can be wrong on concave features.  Parity decides.
  const LinkSurfaces& s = *surfaces_;
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int b = 0; b < s.numLinks(); ++b) {
    for (int t = 0; t < s.numTriangles(b); t += 7) {
      Vec3 a, bb, c;
      s.triangle(b, t, &a, &bb, &c);
      for (const Vec3& x : {a, Vec3(0.5 * (a + bb))}) {
        const Vec3 p = x + 2e-4 * (U(rng) * s.triangleNormal(b, t) + 0.5 * randomUnit(rng));
        const double sd = s.signedDistance(b, p);
        if (std::abs(sd) < 1e-6) continue;
        ASSERT_EQ(sd < 0.0, bruteInside(s, b, p, rng)) << "link " << b << " p " << p.transpose();
      }
    }
  }
}

TEST_F(LwrSurfaces, LineIntersectionsAreBulletsRaycastOnes) {
  // intersectLine walks the tree itself; Bullet's performRaycast of the same
  // tree (intersectLineBullet) is the reference: the same hits, bit for bit,
  // in the same order, with the same triangle kept where two triangles share
  // the hit (lines through vertices and edge midpoints) and the same hits
  // kept when max_hits cuts them (1, 2, 64).
  const LinkSurfaces& s = *surfaces_;
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int lines = 0, hits_total = 0, shared = 0;
  for (int b = 0; b < s.numLinks(); ++b) {
    for (int i = 0; i < 1500; ++i) {
      const SurfacePoint sp = s.samplePoint(b, U(rng), U(rng), U(rng));
      Vec3 a, bb, c;
      s.triangle(b, sp.triangle, &a, &bb, &c);
      const int kind = i % 3;  // through a vertex, an edge midpoint, or near the surface
      const Vec3 o = kind == 0 ? a : kind == 1 ? Vec3(0.5 * (a + bb)) : Vec3(sp.point + 0.02 * randomUnit(rng));
      shared += kind < 2;
      const Vec3 d = randomUnit(rng) * (0.1 + 10.0 * U(rng));
      for (int max_hits : {1, 2, 64}) {
        LineHit got[64], ref[64];
        const int n = s.intersectLine(b, o, d, got, max_hits);
        const int nr = s.intersectLineBullet(b, o, d, ref, max_hits);
        ASSERT_EQ(n, nr) << "link " << b << " o " << o.transpose() << " d " << d.transpose();
        for (int k = 0; k < n; ++k) {
          ASSERT_EQ(got[k].t, ref[k].t) << "link " << b << " hit " << k;
          ASSERT_EQ(got[k].triangle, ref[k].triangle) << "link " << b << " hit " << k;
          ASSERT_EQ(got[k].point, ref[k].point);
          ASSERT_EQ(got[k].normal, ref[k].normal);
          ASSERT_EQ(got[k].entering, ref[k].entering);
        }
        hits_total += n;
        ++lines;
      }
    }
  }
  EXPECT_EQ(lines, 7 * 1500 * 3);
  EXPECT_GT(shared, 7 * 900);
  EXPECT_GT(hits_total, lines);  // most lines hit, often more than once
}

TEST_F(LwrSurfaces, LineIntersectionsMatchBruteForce) {
  const LinkSurfaces& s = *surfaces_;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int b = 0; b < s.numLinks(); ++b) {
    Vec3 lo, hi;
    bounds(s, b, &lo, &hi);
    lo.array() -= 0.05;
    hi.array() += 0.05;
    int total = 0;
    // Half the lines pass within 2 cm of a surface point, half anywhere in the
    // box grown by 5 cm.
    const std::vector<Vec3> near = queryPoints(s, b, 500, rng, /*far=*/false);
    for (int i = 0; i < 1000; ++i) {
      const Vec3 o = i % 2 == 0 ? near[i / 2] : Vec3(lo + (hi - lo).cwiseProduct(Vec3(U(rng), U(rng), U(rng))));
      const Vec3 d = randomUnit(rng) * (0.1 + 10.0 * U(rng));
      LineHit hits[64];
      const int n = s.intersectLine(b, o, d, hits, 64);
      const std::vector<double> ref = bruteLine(s, b, o, d);
      ASSERT_EQ(n, static_cast<int>(ref.size())) << "link " << b << " o " << o.transpose() << " d " << d.transpose();
      for (int k = 0; k < n; ++k) {
        EXPECT_NEAR(hits[k].t * d.norm(), ref[k] * d.norm(), 1e-9);
        if (k > 0) {
          EXPECT_LT(hits[k - 1].t, hits[k].t);
        }
        EXPECT_LT((hits[k].point - (o + hits[k].t * d)).norm(), 1e-15 * (1.0 + std::abs(hits[k].t) * d.norm()) + 1e-15);
        Vec3 a, bb, c;
        s.triangle(b, hits[k].triangle, &a, &bb, &c);
        EXPECT_LT(pointTriangleDistance(hits[k].point, a, bb, c), 1e-12);
        EXPECT_EQ(hits[k].normal, s.triangleNormal(b, hits[k].triangle));
        EXPECT_EQ(hits[k].entering, d.dot(hits[k].normal) < 0.0);
      }
      // A closed surface: a line alternately enters and leaves.
      if (n % 2 == 0) {
        for (int k = 0; k < n; ++k) EXPECT_EQ(hits[k].entering, k % 2 == 0) << "link " << b << " hit " << k;
      }
      total += n;
    }
    EXPECT_GT(total, 500) << "link " << b;  // most lines hit
  }
}

TEST_F(LwrSurfaces, HiddenFlagsAreTheSignedDistanceQueriesAtEveryTestAngle) {
  // Links 2-6 (a link for parent and child): a triangle is hidden where its
  // centroid, 1 mm out along its normal, is inside the parent at all 9
  // angles of its joint or inside the child at all 9 angles of the next
  // joint, asked of signedDistance directly (no query saved).  The
  // construction answers part of these from the last query's ball on one
  // side of the surface (1-Lipschitz signed distance); it must agree.
  const LinkSurfaces& s = *surfaces_;
  auto angles = [](const Link& j) {
    std::vector<double> q(9);
    for (int k = 0; k < 9; ++k) q[k] = j.lower + (j.upper - j.lower) * k / 8.0;
    return q;
  };
  auto jointPose = [](const Link& j, double q) {
    return j.T_parent_joint * Pose{Eigen::AngleAxisd(q, j.axis.normalized()).toRotationMatrix(), Vec3::Zero()};
  };
  int checked = 0, hidden = 0;
  for (int b = 1; b + 1 < s.numLinks(); ++b) {
    const Link& jb = model_->links[b];
    const Link& jc = model_->links[b + 1];
    ASSERT_TRUE(std::isfinite(jb.lower) && std::isfinite(jb.upper) && jb.upper > jb.lower);
    ASSERT_TRUE(std::isfinite(jc.lower) && std::isfinite(jc.upper) && jc.upper > jc.lower);
    for (int t = 0; t < s.numTriangles(b); ++t) {
      Vec3 a, bb, c;
      s.triangle(b, t, &a, &bb, &c);
      const Vec3 x = (a + bb + c) / 3.0 + 1e-3 * s.triangleNormal(b, t);
      bool in_parent = true, in_child = true;
      for (double q : angles(jb)) in_parent = in_parent && s.signedDistance(b - 1, jointPose(jb, q) * x) < 0.0;
      for (double q : angles(jc)) in_child = in_child && s.signedDistance(b + 1, jointPose(jc, q).inverse() * x) < 0.0;
      const bool want = in_parent || in_child;
      EXPECT_EQ(s.touchable(b, t), !want) << "link " << b << " triangle " << t;
      ++checked;
      hidden += want;
    }
  }
  EXPECT_GT(checked, 5000);
  EXPECT_GT(hidden, 1000);
}

TEST_F(LwrSurfaces, HiddenFacesAtTheJointInterfaces) {
  const LinkSurfaces& s = *surfaces_;
  std::printf("hidden faces per link (1 mm offset, 9 joint angles):\n");
  for (int b = 0; b < s.numLinks(); ++b) {
    const int n = s.numTriangles(b);
    int hidden = 0;
    double area = 0.0, hidden_area = 0.0, touchable_area = 0.0;
    for (int t = 0; t < n; ++t) {
      area += s.triangleArea(b, t);
      if (!s.touchable(b, t)) {
        ++hidden;
        hidden_area += s.triangleArea(b, t);
      } else {
        touchable_area += s.triangleArea(b, t);
      }
    }
    std::printf("  %-11s %4d of %4d triangles hidden (%4.1f %%), %4.1f %% of the area\n",
                model_->links[b].link_name.c_str(), hidden, n, 100.0 * hidden / n, 100.0 * hidden_area / area);
    RecordProperty("hidden_" + model_->links[b].link_name, hidden);
    EXPECT_EQ(s.numTouchable(b), n - hidden);
    EXPECT_NEAR(s.touchableArea(b), touchable_area, 1e-12);
    if (b <= 5) {  // links 1-6
      // Counted in area: the joint housings' spheres are tessellated far
      // finer than the walls, so over half of links 1-4's triangles but only
      // ~16 % of their area sit at the interfaces.
      EXPECT_GT(hidden, 0) << model_->links[b].link_name;
      EXPECT_LT(hidden_area, 0.5 * area) << model_->links[b].link_name;
      EXPECT_GT(hidden_area, 0.05 * area) << model_->links[b].link_name;
    }
  }

  // Link 1's bottom cap (z = -0.008, normal -z) sits on the base.
  int cap = 0;
  for (int t = 0; t < s.numTriangles(0); ++t) {
    Vec3 a, b, c;
    s.triangle(0, t, &a, &b, &c);
    if (s.triangleNormal(0, t).z() < -0.999 && std::abs(a.z() + 0.008) < 1e-6 && std::abs(b.z() + 0.008) < 1e-6 &&
        std::abs(c.z() + 0.008) < 1e-6) {
      ++cap;
      EXPECT_FALSE(s.touchable(0, t)) << "bottom-cap triangle " << t;
    }
  }
  EXPECT_GT(cap, 10);
  // Link 1's side wall is touchable.
  SurfacePoint sp;
  ASSERT_TRUE(s.closestPoint(0, Vec3(0.07, 0.0, 0.1), &sp));
  EXPECT_NEAR(sp.point.x(), 0.06, 1e-4);
  EXPECT_GT(sp.normal.x(), 0.99);
  EXPECT_TRUE(s.touchable(0, sp.triangle));
  // Link 2's joint-2 housing: the quarter sphere at +y, -z sits inside link 1's
  // housing around joint 2 whatever the angle; the -y housing is outside.
  ASSERT_TRUE(s.closestPoint(1, Vec3(0.0, 0.05, -0.05), &sp));
  EXPECT_NEAR(sp.distance, std::sqrt(2.0) * 0.05 - 0.06, 1e-3);
  EXPECT_FALSE(s.touchable(1, sp.triangle));
  ASSERT_TRUE(s.closestPoint(1, Vec3(0.0, -0.05, -0.07), &sp));
  EXPECT_TRUE(s.touchable(1, sp.triangle));
  // ... and link 1's dome at -y sits inside link 2's -y housing.
  ASSERT_TRUE(s.closestPoint(0, Vec3(0.0, -0.05, 0.2005 + 0.05), &sp));
  EXPECT_FALSE(s.touchable(0, sp.triangle));
}

TEST_F(LwrSurfaces, SamplesLieOnTouchableSurface) {
  const LinkSurfaces& s = *surfaces_;
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int b = 0; b < s.numLinks(); ++b) {
    for (int i = 0; i < 5000; ++i) {
      const SurfacePoint p = s.samplePoint(b, U(rng), U(rng), U(rng));
      ASSERT_GE(p.triangle, 0);
      ASSERT_TRUE(s.touchable(b, p.triangle)) << "link " << b << " triangle " << p.triangle;
      Vec3 a, bb, c;
      s.triangle(b, p.triangle, &a, &bb, &c);
      EXPECT_LT(pointTriangleDistance(p.point, a, bb, c), 1e-12);
      SurfacePoint q;
      ASSERT_TRUE(s.closestPoint(b, p.point, &q));
      EXPECT_LT(q.distance, 1e-12);
      EXPECT_EQ(p.normal, s.triangleNormal(b, p.triangle));
      EXPECT_EQ(p.distance, 0.0);
    }
    // The ends of the variates' range stay on touchable faces.
    EXPECT_TRUE(s.touchable(b, s.samplePoint(b, 0.0, 0.0, 0.0).triangle));
    EXPECT_TRUE(s.touchable(b, s.samplePoint(b, std::nextafter(1.0, 0.0), 0.999, 0.999).triangle));
  }
}

TEST_F(LwrSurfaces, SampleFacesAreAreaUniformOnLink7) {
  // Chi-square of per-face counts against area-proportional expectations;
  // faces expecting fewer than 5 samples are pooled into one bucket.
  const LinkSurfaces& s = *surfaces_;
  const int b = 6;
  const int n = 100000;
  std::vector<int> count(s.numTriangles(b), 0);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int i = 0; i < n; ++i) ++count[s.samplePoint(b, U(rng), U(rng), U(rng)).triangle];
  double chi2 = 0.0, pooled_obs = 0.0, pooled_exp = 0.0;
  int buckets = 0;
  double min_area = 1e9, max_area = 0.0;
  for (int t = 0; t < s.numTriangles(b); ++t) {
    if (!s.touchable(b, t)) {
      EXPECT_EQ(count[t], 0);
      continue;
    }
    min_area = std::min(min_area, s.triangleArea(b, t));
    max_area = std::max(max_area, s.triangleArea(b, t));
    const double expect = n * s.triangleArea(b, t) / s.touchableArea(b);
    if (expect < 5.0) {
      pooled_obs += count[t];
      pooled_exp += expect;
      continue;
    }
    chi2 += (count[t] - expect) * (count[t] - expect) / expect;
    ++buckets;
  }
  if (pooled_exp > 0.0) {
    chi2 += (pooled_obs - pooled_exp) * (pooled_obs - pooled_exp) / pooled_exp;
    ++buckets;
  }
  const double dof = buckets - 1;
  std::printf("link 7: chi2 %.1f, %d dof, face areas %.2g..%.2g m^2\n", chi2, buckets - 1, min_area, max_area);
  EXPECT_GT(max_area / min_area, 10.0);  // a face-by-index sampler would fail
  EXPECT_GT(dof, 50);
  EXPECT_LT(chi2, dof + 4.0 * std::sqrt(2.0 * dof));  // ~ p < 1e-4 one-sided
}

TEST_F(LwrSurfaces, SampleMeanIsTheTouchableAreaCentroid) {
  const LinkSurfaces& s = *surfaces_;
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int b : {2, 5}) {  // links 3 and 6
    Vec3 centroid = Vec3::Zero();
    for (int t = 0; t < s.numTriangles(b); ++t) {
      if (!s.touchable(b, t)) continue;
      Vec3 a, bb, c;
      s.triangle(b, t, &a, &bb, &c);
      centroid += s.triangleArea(b, t) * (a + bb + c) / 3.0;
    }
    centroid /= s.touchableArea(b);
    const int n = 100000;
    Vec3 sum = Vec3::Zero(), sum2 = Vec3::Zero();
    for (int i = 0; i < n; ++i) {
      const Vec3 p = s.samplePoint(b, U(rng), U(rng), U(rng)).point;
      sum += p;
      sum2 += p.cwiseProduct(p);
    }
    const Vec3 mean = sum / n;
    const Vec3 se = ((sum2 / n - mean.cwiseProduct(mean)) / n).cwiseSqrt();
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(mean[k], centroid[k], 3.0 * se[k] + 1e-15) << "link " << b << " axis " << k;
    }
  }
}

}  // namespace
}  // namespace contact
