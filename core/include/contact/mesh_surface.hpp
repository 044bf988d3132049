#pragma once
/// \file mesh_surface.hpp
/// The link-surface adapter: per-link triangle meshes in the link frame and
/// the geometric queries the surface projection and the contact particle
/// filter need (closest point, signed distance, line intersections, uniform
/// surface sampling).  Backed by Bullet's BVH triangle mesh; no Bullet type
/// appears here.
///
/// Construction reads the mesh files and allocates; every query afterwards is
/// const and allocates nothing (tests/daemon/test_pipeline_malloc.cpp counts
/// every malloc over 100,000 mixed queries).  Queries keep no state of ours, but Bullet's ray traversal
/// (intersectLineBullet) updates one global statistics counter, `maxIterations`, so
/// concurrent intersectLineBullet calls from several threads are a benign data race
/// that a thread sanitizer will report.

#include <functional>
#include <memory>
#include <vector>

#include "contact/mesh_reader.hpp"
#include "contact/robot_model.hpp"
#include "contact/types.hpp"

namespace contact {

/// A point on a link's surface, link frame.
struct SurfacePoint {
  Vec3 point = Vec3::Zero();    ///< point on the surface, link frame, m
  Vec3 normal = Vec3::UnitZ();  ///< outward unit normal of the triangle it lies on
  int triangle = -1;            ///< triangle index 0..numTriangles(link)-1, -1 if none
  double distance = 0.0;        ///< distance from the query point, >= 0, m
};

/// One intersection of a line with a link's surface, link frame.
struct LineHit {
  double t = 0.0;               ///< line parameter: point = origin + t dir (dir's unit, not m)
  Vec3 point = Vec3::Zero();    ///< intersection point, link frame, m
  Vec3 normal = Vec3::UnitZ();  ///< outward unit normal of the triangle hit
  int triangle = -1;            ///< triangle index
  bool entering = false;        ///< dir . normal < 0: the line enters the solid here
};

/// Runs task(k) once for every k in [0, count) and returns when all have
/// ended; the tasks may run in any order and on other threads (they touch
/// disjoint data).  If tasks throw, the exception of the least such k reaches
/// the caller, after every task has ended: the error a loop in order gives.
using ForEachTask = std::function<void(int count, const std::function<void(int)>& task)>;

/// Options for building the surfaces.
struct SurfaceOptions {
  /// Hidden-face test: a face's centroid is moved this far outward along its
  /// normal before testing whether it lies inside a neighbouring link, m.
  double hidden_offset = 1e-3;
  /// Hidden-face test: number of joint angles, spread evenly over the limits
  /// (both ends included; over a full turn for a joint without limits).
  int hidden_angles = 9;
  /// How construction runs its per-link work (reading and building each
  /// mesh, its hidden faces, its near lists): empty, in order on the calling
  /// thread.  The library starts no thread itself; contactd passes one that
  /// spreads the links over the CPUs at start-up.  The surfaces, and so every
  /// query's answer, are the same whichever runs them.
  ForEachTask for_each;
};

/// Owns one BVH triangle mesh per link (and one for the root link) and
/// answers surface queries in the link's link frame.  Link indices are those
/// of RobotModel::links (0..n-1); triangle indices are per link, in the order
/// of the link's meshes and of the triangles in each file, with zero-area
/// triangles dropped.
///
/// Hidden faces: a face of link i is not touchable if its centroid, moved
/// SurfaceOptions::hidden_offset outward along its normal, lies inside the
/// parent's mesh (the root link's for link 0) for every one of
/// SurfaceOptions::hidden_angles angles of joint i, or inside the child's mesh
/// (link i+1) for every one of those angles of joint i+1.  Such faces are the
/// joint interfaces (link 1's bottom cap on the base, the half of a joint
/// housing that sits inside the neighbour's housing); they are never sampled
/// and closestTouchablePoint skips them.
class LinkSurfaces {
 public:
  /// Loads every link's geometry (Link::meshes: mesh files through assimp,
  /// primitives tessellated, LinkMesh::T_L_M and scale applied) into one mesh
  /// per link, in the link frame, and marks the hidden faces with the
  /// default SurfaceOptions.  Meshes should be wound counter-clockwise seen
  /// from outside (the file normals are ignored); open, non-manifold and
  /// overlapping pieces are accepted and counted (topology()).  Where a link
  /// is not one closed piece, inside/outside (signedDistance's sign, the
  /// hidden-face test) comes from the generalised winding number, and faces
  /// inside another piece of the same link are hidden too.  Throws
  /// ModelError naming the file, the link and the element and what is wrong
  /// (missing, unreadable, unknown format, no triangles, a vertex beyond
  /// 10 m, a non-positive scale).
  explicit LinkSurfaces(const RobotModel& model);
  /// Same, with explicit options.  Throws ModelError on invalid options.
  LinkSurfaces(const RobotModel& model, const SurfaceOptions& options);
  ~LinkSurfaces();
  LinkSurfaces(const LinkSurfaces&) = delete;
  LinkSurfaces& operator=(const LinkSurfaces&) = delete;

  /// Number of links, = model.n().
  int numLinks() const;
  /// True if the link has at least one triangle.  link in 0..numLinks()-1.
  bool hasSurface(int link) const;
  /// Number of triangles of the link (0 without a surface).
  int numTriangles(int link) const;
  /// Corners of a triangle, link frame, m, counter-clockwise seen from outside.
  void triangle(int link, int tri, Vec3* a, Vec3* b, Vec3* c) const;
  /// Outward unit normal of a triangle, link frame.
  const Vec3& triangleNormal(int link, int tri) const;
  /// Area of a triangle, m^2.
  double triangleArea(int link, int tri) const;
  /// Total area of the link's touchable faces, m^2.
  double touchableArea(int link) const;
  /// Number of touchable faces of the link.
  int numTouchable(int link) const;
  /// Total area of the link's triangles, m^2 (0 without a surface).
  double totalArea(int link) const;
  /// Bounding box of the link's triangles, link frame, m; false without a surface.
  bool bounds(int link, Vec3* lo, Vec3* hi) const;
  /// Edge topology of the link's geometry, summed over its pieces (each file
  /// or primitive on its own): open and non-manifold edges are counted.
  MeshTopology topology(int link) const;
  /// False if the face is hidden inside a neighbouring link (see class comment).
  bool touchable(int link, int tri) const;

  /// Closest point on the link's surface to p_L (link frame, m), exact up to
  /// rounding, with the outward normal of the triangle it lies on and its
  /// distance from p_L.  Returns false (out untouched) if the link has no
  /// surface.  No heap allocation.
  bool closestPoint(int link, const Vec3& p_L, SurfacePoint* out) const;
  /// Same, over the touchable faces only; false if there are none.
  bool closestTouchablePoint(int link, const Vec3& p_L, SurfacePoint* out) const;
  /// The same answer (the same point, triangle and normal, ties included),
  /// faster when `hint` is a triangle near p_L (a particle's last one before
  /// a small step): its distance bounds the tree walk from the start.  Any
  /// hint is accepted (-1, out of range or hidden: none).
  bool closestTouchablePoint(int link, const Vec3& p_L, int hint, SurfacePoint* out) const;
  /// The hinted query's local candidates of a touchable triangle t: every
  /// touchable triangle that may lie within 2 *reach of t (m; *reach 0: no
  /// list).  A query hinted with t, at distance d from t, whose nearest
  /// candidate is at d' with d + d' < 2 *reach and nearer than every other
  /// candidate by a relative 1e-8, is answered from the list alone: the same
  /// answer as the tree walk.  A link whose touchable faces are so fine that
  /// 64 of them cover a disc of 4 mm radius on average gets no lists, nor
  /// does one of 65,535 triangles or more (a list names its triangles in 16
  /// bits); the walk answers them.  Returns the number of candidates (0 for
  /// a hidden or out-of-range triangle, or without a list) and, if
  /// `candidates` is given, writes them (t first, then by their distance
  /// bound in 32 steps of 2 kNearReachMax: 0.3125 mm).  For tests and benchmarks;
  /// allocates.
  int localCandidates(int link, int tri, double* reach, std::vector<int>* candidates = nullptr) const;
  /// The lists' bounds: at most this many candidates (t included) ...
  static constexpr int kNearCandidates = 64;
  /// ... and a reach of at most this, m (48 and 4 mm until stop 27).
  static constexpr double kNearReachMax = 5e-3;
  /// Signed distance from p_L to the link's surface, m: negative inside.  On
  /// a single closed piece the sign comes from the angle-weighted
  /// pseudo-normal of the closest feature (face, edge or vertex), so it is
  /// right at edges and vertices too; otherwise from the generalised winding
  /// number (> 1/2 inside: the union of overlapping pieces, the inside of an
  /// open box).  +infinity if the link has no surface.  No heap allocation.
  double signedDistance(int link, const Vec3& p_L) const;

  /// All intersections of the infinite line origin_L + t dir_L (link frame;
  /// dir_L need not be unit, must be non-zero) with the link's surface, sorted
  /// by t ascending; hits closer than 1e-9 m along the line (a shared edge or
  /// vertex) count once.  Writes at most max_hits (the ones with the smallest
  /// t) and returns how many it wrote.  No heap allocation.
  int intersectLine(int link, const Vec3& origin_L, const Vec3& dir_L, LineHit* hits, int max_hits) const;
  /// The same through Bullet's ray traversal (performRaycast) of the same
  /// tree: the reference intersectLine is checked against in the tests.
  int intersectLineBullet(int link, const Vec3& origin_L, const Vec3& dir_L, LineHit* hits, int max_hits) const;

  /// Area-uniform random point on the link's touchable surface from three
  /// variates u0, u1, u2 uniform in [0, 1) that the caller draws (the caller
  /// owns the seeded generator): u0 picks the face in O(log T) through a
  /// cumulative-area table, u1 and u2 the point in it.  distance is 0.  A link
  /// without touchable faces gives a default SurfacePoint (triangle -1).
  SurfacePoint samplePoint(int link, double u0, double u1, double u2) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace contact
