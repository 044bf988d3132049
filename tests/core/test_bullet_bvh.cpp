/// \file test_bullet_bvh.cpp
/// What LinkSurfaces' mesh build rests on when it hands Bullet the shape's
/// box (setPremadeAabb) instead of letting btTriangleMeshShape find it: the
/// box is the triangles' vertex coordinate range, so Bullet quantizes its
/// BVH over the same box and builds the same tree, node for node.

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include <BulletCollision/CollisionShapes/btBvhTriangleMeshShape.h>
#include <BulletCollision/CollisionShapes/btTriangleIndexVertexArray.h>

#include "contact/mesh_reader.hpp"

namespace contact {
namespace {

/// The quantized node arrays and local boxes of the shapes built over tm
/// with and without the premade box are bytewise equal.
void expectSameTree(const TriangleMesh& tm, const std::string& what) {
  std::vector<double> v;
  for (const Vec3& x : tm.vertices) v.insert(v.end(), {x.x(), x.y(), x.z()});
  std::vector<int> idx;
  Vec3 lo = tm.vertices[tm.triangles[0][0]], hi = lo;
  for (const auto& t : tm.triangles) {
    for (int k : t) {
      idx.push_back(k);
      lo = lo.cwiseMin(tm.vertices[k]);
      hi = hi.cwiseMax(tm.vertices[k]);
    }
  }
  btIndexedMesh im;
  im.m_numTriangles = static_cast<int>(tm.triangles.size());
  im.m_triangleIndexBase = reinterpret_cast<const unsigned char*>(idx.data());
  im.m_triangleIndexStride = 3 * static_cast<int>(sizeof(int));
  im.m_numVertices = static_cast<int>(tm.vertices.size());
  im.m_vertexBase = reinterpret_cast<const unsigned char*>(v.data());
  im.m_vertexStride = 3 * static_cast<int>(sizeof(double));
  im.m_vertexType = PHY_DOUBLE;
  btTriangleIndexVertexArray own, premade;
  own.addIndexedMesh(im, PHY_INTEGER);
  premade.addIndexedMesh(im, PHY_INTEGER);
  premade.setPremadeAabb(btVector3(lo.x(), lo.y(), lo.z()), btVector3(hi.x(), hi.y(), hi.z()));
  btBvhTriangleMeshShape a(&own, true), b(&premade, true);
  // x, y, z (not the vectors' padding)
  EXPECT_EQ(std::memcmp(&a.getLocalAabbMin(), &b.getLocalAabbMin(), 3 * sizeof(btScalar)), 0) << what;
  EXPECT_EQ(std::memcmp(&a.getLocalAabbMax(), &b.getLocalAabbMax(), 3 * sizeof(btScalar)), 0) << what;
  const auto& qa = a.getOptimizedBvh()->getQuantizedNodeArray();
  const auto& qb = b.getOptimizedBvh()->getQuantizedNodeArray();
  ASSERT_EQ(qa.size(), qb.size()) << what;
  ASSERT_GT(qa.size(), 0) << what;
  EXPECT_EQ(std::memcmp(&qa[0], &qb[0], sizeof(qa[0]) * qa.size()), 0) << what;
}

TEST(BulletBvh, APremadeBoxOfTheVertexRangeGivesBulletsOwnTree) {
  const std::string dir = std::string(CONTACT_SOURCE_DIR) + "/config/lwr4plus/meshes/";
  for (const char* f : {"lwr_base.stl", "lwr_link_1.stl", "lwr_link_2.stl", "lwr_link_3.stl", "lwr_link_4.stl",
                        "lwr_link_5.stl", "lwr_link_6.stl", "lwr_link_7.stl"}) {
    expectSameTree(readMesh(dir + f), f);
  }
  // Primitives centred on the origin: negative coordinates, faces
  // parallel to the axes (ties for the farthest vertex).
  expectSameTree(boxMesh(Vec3(0.3, 0.2, 0.1)), "box");
  expectSameTree(sphereMesh(0.05), "sphere");
}

}  // namespace
}  // namespace contact
