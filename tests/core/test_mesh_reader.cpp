// Mesh files through assimp (each format against the same shape in STL, with
// the format's unit and axis conventions), primitives, topology, refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>

#include "contact/mesh_reader.hpp"
#include "contact/mesh_surface.hpp"
#include "contact/robot_model.hpp"
#include "mesh_fixtures.hpp"

namespace contact {
namespace {

namespace fs = std::filesystem;
using testing::SoupMesh;

constexpr double kPi = 3.14159265358979323846;

class TempDir {
 public:
  TempDir() {
    dir_ =
        fs::temp_directory_path() / ("contact_mesh_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++));
    fs::create_directories(dir_);
  }
  ~TempDir() { fs::remove_all(dir_); }
  std::string operator/(const std::string& name) const { return (dir_ / name).string(); }

 private:
  static inline int counter_ = 0;
  fs::path dir_;
};

struct Stats {
  int triangles = 0;
  double area = 0.0;
  double volume = 0.0;  // signed: > 0 when wound outward
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
};

Stats stats(const TriangleMesh& m) {
  Stats s;
  for (const auto& t : m.triangles) {
    const Vec3 &a = m.vertices[t[0]], &b = m.vertices[t[1]], &c = m.vertices[t[2]];
    ++s.triangles;
    s.area += 0.5 * (b - a).cross(c - a).norm();
    s.volume += a.dot(b.cross(c)) / 6.0;
    for (const Vec3* x : {&a, &b, &c}) {
      s.lo = s.lo.cwiseMin(*x);
      s.hi = s.hi.cwiseMax(*x);
    }
  }
  return s;
}

// A box that is not symmetric about any axis of the frame: a swapped or
// mirrored axis moves its bounding box.
const Vec3 kSize(0.04, 0.07, 0.11);
const Vec3 kCentre(0.013, -0.021, 0.052);

void expectSameShape(const Stats& got, const Stats& want, double tol, const std::string& what) {
  EXPECT_EQ(got.triangles, want.triangles) << what;
  EXPECT_NEAR(got.area, want.area, tol * want.area) << what;
  EXPECT_NEAR(got.volume, want.volume, tol * want.volume) << what;
  EXPECT_GT(got.volume, 0.0) << what << ": winding not outward";
  EXPECT_LT((got.lo - want.lo).cwiseAbs().maxCoeff(), tol) << what << " lo " << got.lo.transpose();
  EXPECT_LT((got.hi - want.hi).cwiseAbs().maxCoeff(), tol) << what << " hi " << got.hi.transpose();
}

TEST(MeshReader, EveryFormatGivesTheSameBoxAsBinaryStl) {
  TempDir d;
  const SoupMesh box = testing::boxSoup(kSize, kCentre);
  testing::writeBinaryStl(d / "box.stl", box);
  const TriangleMesh ref = readMesh(d / "box.stl");
  EXPECT_EQ(ref.format, "STL");
  EXPECT_EQ(ref.vertices.size(), 8u);  // welded
  const Stats want = stats(ref);
  ASSERT_EQ(want.triangles, 12);
  EXPECT_NEAR(want.volume, kSize.prod(), 1e-9);
  EXPECT_NEAR(want.area, 2 * (kSize.x() * kSize.y() + kSize.y() * kSize.z() + kSize.x() * kSize.z()), 1e-8);

  // Y-up coordinates of a Z-up shape: what a glTF or a Y_UP COLLADA file holds.
  const auto toYup = [](const Vec3& x) { return Vec3(x.x(), x.z(), -x.y()); };
  testing::writeAsciiStl(d / "ascii.STL", box);  // upper-case extension too
  testing::writeObj(d / "box.obj", box);
  testing::writePly(d / "box.ply", box);
  testing::writeDae(d / "zup.dae", box, 1.0, "Z_UP");
  testing::writeDae(d / "mm.dae", testing::mapped(box, [](const Vec3& x) { return Vec3(1000.0 * x); }), 0.001, "Z_UP");
  testing::writeDae(d / "yup.dae", testing::mapped(box, toYup), 1.0, "Y_UP");
  testing::writeGltf(d / "box.gltf", testing::mapped(box, toYup), false);
  testing::writeGltf(d / "box.glb", testing::mapped(box, toYup), true);
  const std::vector<std::pair<std::string, std::string>> files = {
      {"ascii.STL", "STL"}, {"box.obj", "OBJ"}, {"box.ply", "PLY"},   {"zup.dae", "DAE"},
      {"mm.dae", "DAE"},    {"yup.dae", "DAE"}, {"box.gltf", "glTF"}, {"box.glb", "GLB"}};
  for (const auto& [name, format] : files) {
    TriangleMesh m;
    try {
      m = readMesh(d / name);
    } catch (const ModelError& e) {
      ADD_FAILURE() << name << ": " << e.what();
      continue;
    }
    EXPECT_EQ(m.format, format) << name;
    EXPECT_EQ(m.vertices.size(), 8u) << name;
    // Float32 storage in every format: 1e-6 relative.
    expectSameShape(stats(m), want, 1e-6, name);
  }
}

TEST(MeshReader, RefusedFilesSayTheFormatAndWhy) {
  TempDir d;
  auto err = [](const std::string& path) -> std::string {
    try {
      readMesh(path);
    } catch (const ModelError& e) {
      return e.what();
    }
    return "";
  };
  std::ofstream(d / "x.step") << "ISO-10303-21;";
  EXPECT_NE(err(d / "x.step").find("unknown mesh format '.step'"), std::string::npos) << err(d / "x.step");
  std::ofstream(d / "empty.obj");
  EXPECT_NE(err(d / "empty.obj").find("OBJ file '" + (d / "empty.obj") + "': empty file"), std::string::npos);
  std::ofstream(d / "bad.dae") << "<COLLADA><library_geometries><geometry";
  const std::string dae = err(d / "bad.dae");
  EXPECT_NE(dae.find("DAE file '" + (d / "bad.dae") + "': assimp cannot read it"), std::string::npos) << dae;
  std::ofstream(d / "lines.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\nl 2 3\n";
  EXPECT_NE(err(d / "lines.obj").find("OBJ file"), std::string::npos) << err(d / "lines.obj");
  std::string trunc(84, '\0');
  trunc[80] = 5;  // says 5 triangles, has none
  std::ofstream(d / "t.stl", std::ios::binary) << trunc;
  EXPECT_NE(err(d / "t.stl").find("STL file '" + (d / "t.stl") + "'"), std::string::npos) << err(d / "t.stl");
  EXPECT_NE(err(d / "missing.ply").find("PLY file"), std::string::npos);
}

TEST(MeshReader, PrimitivesAreClosedAndNearTheTrueShape) {
  const TriangleMesh box = boxMesh(Vec3(0.1, 0.2, 0.3));
  const Stats b = stats(box);
  EXPECT_EQ(b.triangles, 12);
  EXPECT_NEAR(b.volume, 0.006, 1e-15);
  EXPECT_NEAR(b.area, 2 * (0.02 + 0.06 + 0.03), 1e-15);
  EXPECT_TRUE(meshTopology(box.triangles).closed());

  const double r = 0.05, l = 0.2;
  const TriangleMesh cyl = cylinderMesh(r, l);
  const Stats c = stats(cyl);
  EXPECT_EQ(c.triangles, 4 * kCircleSegments);
  EXPECT_TRUE(meshTopology(cyl.triangles).closed());
  // Inscribed 32-gon: area ratio sin(2 pi / 32) 32 / (2 pi) = 0.99359.
  const double poly = 0.5 * kCircleSegments * std::sin(2 * kPi / kCircleSegments);
  EXPECT_NEAR(c.volume, poly * r * r * l, 1e-15);
  EXPECT_NEAR(c.volume / (kPi * r * r * l), 0.99359, 1e-5);
  EXPECT_NEAR(c.hi.z(), 0.1, 1e-15);
  EXPECT_NEAR(c.hi.x(), r, 1e-15);

  const TriangleMesh sph = sphereMesh(r);
  const Stats s = stats(sph);
  EXPECT_EQ(s.triangles, 2 * kCircleSegments * (kSphereStacks - 1));
  EXPECT_TRUE(meshTopology(sph.triangles).closed());
  EXPECT_GT(s.volume, 0.98 * 4.0 / 3.0 * kPi * r * r * r);
  EXPECT_LT(s.volume, 4.0 / 3.0 * kPi * r * r * r);
  for (const Vec3& x : sph.vertices) EXPECT_NEAR(x.norm(), r, 1e-15);
}

TEST(MeshReader, TopologyCountsOpenAndNonManifoldEdges) {
  std::vector<std::array<int, 3>> box = boxMesh(Vec3::Ones()).triangles;
  std::vector<std::array<int, 3>> open(box.begin(), box.end() - 2);  // one face removed
  const MeshTopology o = meshTopology(open);
  EXPECT_EQ(o.boundary_edges, 4);
  EXPECT_EQ(o.non_manifold_edges, 0);
  std::vector<std::array<int, 3>> fin = box;
  fin.push_back({0, 1, 7});  // a fin on edge 0-1, which two faces already share
  EXPECT_GE(meshTopology(fin).non_manifold_edges, 1);
  std::vector<std::array<int, 3>> flipped = box;
  std::swap(flipped[0][1], flipped[0][2]);
  EXPECT_EQ(meshTopology(flipped).misoriented_edges, 3);
}

RobotModel oneLink(const std::vector<LinkMesh>& pieces) {
  RobotModel m;
  m.name = "one";
  m.root_link = "base";
  Link b;
  b.link_name = "link";
  b.joint_name = "joint";
  b.lower = -1.0;
  b.upper = 1.0;
  b.meshes = pieces;
  m.links.push_back(b);
  return m;
}

LinkMesh boxPiece(const Vec3& size, const Vec3& centre) {
  LinkMesh lm;
  lm.kind = GeometryKind::kBox;
  lm.size = size;
  lm.T_L_M.p = centre;
  lm.link = "link";
  lm.element = "collision";
  return lm;
}

bool inBox(const Vec3& x, const Vec3& size, const Vec3& centre) {
  return ((x - centre).cwiseAbs() - 0.5 * size).maxCoeff() < 0.0;
}

TEST(Winding, OpenBoxInsideAndOutside) {
  TempDir d;
  SoupMesh open = testing::boxSoup(Vec3::Constant(0.1), Vec3::Zero());
  // Remove the two triangles of the +z face.
  std::vector<std::array<int, 3>> kept;
  for (const auto& t : open.f)
    if (!(open.v[t[0]].z() > 0 && open.v[t[1]].z() > 0 && open.v[t[2]].z() > 0)) kept.push_back(t);
  ASSERT_EQ(kept.size(), 10u);
  open.f = kept;
  testing::writeObj(d / "open.obj", open);
  LinkMesh lm;
  lm.path = d / "open.obj";
  lm.link = "link";
  lm.element = "collision 1";
  const LinkSurfaces s(oneLink({lm}));
  EXPECT_EQ(s.topology(0).boundary_edges, 4);
  // (float32 OBJ: 1e-8 m)
  EXPECT_NEAR(s.signedDistance(0, Vec3::Zero()), -0.05, 1e-8);           // centre: inside
  EXPECT_NEAR(s.signedDistance(0, Vec3(0.0, 0.0, -0.04)), -0.01, 1e-8);  // near the bottom: inside
  EXPECT_NEAR(s.signedDistance(0, Vec3(0.06, 0.0, 0.0)), 0.01, 1e-8);    // beside a wall: outside
  EXPECT_GT(s.signedDistance(0, Vec3(0.0, 0.0, 0.07)), 0.0);             // above the hole: outside
  EXPECT_GT(s.signedDistance(0, Vec3(0.0, 0.0, -0.2)), 0.0);             // far below: outside
  EXPECT_LT(s.signedDistance(0, Vec3(0.01, 0.02, 0.03)), 0.0);           // just under the hole: inside
  // The closest point is exact whatever the topology: from above the hole, the rim.
  SurfacePoint sp;
  ASSERT_TRUE(s.closestPoint(0, Vec3(0.0, 0.0, 0.07), &sp));
  EXPECT_NEAR(sp.distance, std::hypot(0.05, 0.02), 1e-8);
}

TEST(Winding, OverlappingPartsOfOneBody) {
  const Vec3 sa = Vec3::Constant(0.1), ca = Vec3::Zero();
  const Vec3 sb(0.06, 0.05, 0.07), cb(0.05, 0.011, -0.013);
  const LinkSurfaces s(oneLink({boxPiece(sa, ca), boxPiece(sb, cb)}));
  ASSERT_EQ(s.numTriangles(0), 24);
  EXPECT_TRUE(s.topology(0).closed());  // each piece is closed
  // A face is hidden where its centroid (1 mm outward) is inside the other box.
  int hidden = 0;
  for (int t = 0; t < 24; ++t) {
    Vec3 a, b, c;
    s.triangle(0, t, &a, &b, &c);
    const Vec3 x = (a + b + c) / 3.0 + 1e-3 * s.triangleNormal(0, t);
    const bool want = t < 12 ? inBox(x, sb, cb) : inBox(x, sa, ca);
    EXPECT_EQ(s.touchable(0, t), !want) << t;
    hidden += want;
  }
  EXPECT_GE(hidden, 2);  // box a's +x face lies inside b
  // Inside the union, outside it, and in the overlap: the sign is the union's.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.1, 0.12);
  int checked = 0;
  for (int k = 0; k < 2000; ++k) {
    const Vec3 x(u(rng), u(rng), u(rng));
    const bool in = inBox(x, sa, ca) || inBox(x, sb, cb);
    const double sd = s.signedDistance(0, x);
    if (std::abs(sd) < 1e-6) continue;  // on a face
    EXPECT_EQ(sd < 0.0, in) << x.transpose();
    ++checked;
  }
  EXPECT_GT(checked, 1900);
  // 1 mm under box a's +x face, which is inside b: the closest point is on
  // that face, the closest touchable point is not (hiding is per triangle).
  SurfacePoint sp;
  ASSERT_TRUE(s.closestPoint(0, Vec3(0.049, 0.01, -0.01), &sp));
  EXPECT_NEAR(sp.distance, 1e-3, 1e-12);
  EXPECT_FALSE(s.touchable(0, sp.triangle));
  ASSERT_TRUE(s.closestTouchablePoint(0, Vec3(0.049, 0.01, -0.01), &sp));
  EXPECT_TRUE(s.touchable(0, sp.triangle));
  EXPECT_GT(sp.distance, 5e-3);
}

}  // namespace
}  // namespace contact
