/// \file mesh_surface.cpp
/// LinkSurfaces on Bullet's btBvhTriangleMeshShape (double precision).
///
/// Closest point: a nearest-first walk of the BVH Bullet builds for the shape
/// (its node hierarchy, with each node's box recomputed exactly from its
/// triangles), pruning every subtree whose box is farther than the best point
/// so far, with Ericson's exact point-triangle routine at the leaves.  The
/// recursion is as deep as the tree (about 2 log2 T), on the call stack.
/// processAllTriangles over a box grown around the point is exact too but
/// measured 6-35 us for points 3-5 cm from a link's surface: a box of
/// half-size d reports every triangle in it, the walk only the nodes nearer
/// than the best point so far.
/// Line hits: the chord of the mesh's bounding sphere walked down the same
/// tree in Bullet's order (preorder, left first; Bullet's performRaycast is
/// kept as intersectLineBullet, the tests' reference), every triangle whose
/// box the chord meets re-intersected exactly (Moller-Trumbore) with our own
/// double data.

#include "contact/mesh_surface.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <limits>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <BulletCollision/CollisionShapes/btBvhTriangleMeshShape.h>
#include <BulletCollision/CollisionShapes/btTriangleIndexVertexArray.h>
#include <BulletCollision/NarrowPhaseCollision/btRaycastCallback.h>

#include "contact/mesh_reader.hpp"

#ifndef BT_USE_DOUBLE_PRECISION
#error "mesh_surface.cpp needs Bullet's double-precision build (pkg-config bullet-float64)"
#endif

namespace contact {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;
/// Hits closer than this along the line (m) are one hit (shared edge/vertex).
constexpr double kDedupDistance = 1e-9;
/// Barycentric slack of the exact line-triangle test, so that a line through
/// a shared edge or vertex is caught by at least one of its triangles.
constexpr double kBaryEps = 1e-12;

/// Which feature of a triangle the closest point lies on.
enum Feature : int { kFace = 0, kVertexA, kVertexB, kVertexC, kEdgeAB, kEdgeBC, kEdgeCA };

inline btVector3 toBt(const Vec3& v) { return btVector3(v.x(), v.y(), v.z()); }

/// Closest point to p on triangle abc and the feature it lies on (Ericson,
/// Real-Time Collision Detection, 5.1.5).
[[gnu::always_inline]] inline Vec3 closestOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c,
                                                     int* feature) {
  const Vec3 ab = b - a;
  const Vec3 ac = c - a;
  const Vec3 ap = p - a;
  const double d1 = ab.dot(ap);
  const double d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) {
    *feature = kVertexA;
    return a;
  }
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp);
  const double d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) {
    *feature = kVertexB;
    return b;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    *feature = kEdgeAB;
    return a + (d1 / (d1 - d3)) * ab;
  }
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp);
  const double d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) {
    *feature = kVertexC;
    return c;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    *feature = kEdgeCA;
    return a + (d2 / (d2 - d6)) * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    *feature = kEdgeBC;
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  *feature = kFace;
  return a + ab * (vb * denom) + ac * (vc * denom);
}

/// A triangle's corners and outward unit normal, stored together for the
/// query loops.
struct Tri {
  Vec3 a, b, c;
  Vec3 n;
};

/// A triangle's centroid: one expression wherever it is taken (a leaf's
/// winding centre, a near list's lane origin), so every copy has its bits.
inline Vec3 centroidOf(const Tri& t) { return (t.a + t.b + t.c) / 3.0; }

/// A node of the BVH: an internal node has two children, a leaf one triangle.
struct Node {
  Vec3 lo, hi;            // exact box of the triangles below, m
  int left = -1;          // left child, -1 for a leaf
  int second = -1;        // right child, or the leaf's triangle
  bool touchable = true;  // some triangle below is touchable
};

inline double boxDistance2(const Node& n, const Vec3& p) {
  return (n.lo - p).cwiseMax(p - n.hi).cwiseMax(0.0).squaredNorm();
}

/// What the winding-number walk needs of a BVH node (kept apart from Node so
/// that the closest-point walk's nodes stay small).
struct WindingNode {
  Vec3 normal_area = Vec3::Zero();  // sum of area * outward normal below
  Vec3 centre = Vec3::Zero();       // area-weighted centroid of the triangles below
  double area = 0.0;
  double radius = 0.0;  // every triangle below lies within this of centre
};

/// Solid angle of triangle abc seen from p, signed (positive when p sees its
/// back, i.e. p is on the inner side of a counter-clockwise outward face);
/// Van Oosterom and Strackee 1983.
inline double solidAngle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 A = a - p, B = b - p, C = c - p;
  const double la = A.norm(), lb = B.norm(), lc = C.norm();
  const double num = A.dot(B.cross(C));
  const double den = la * lb * lc + A.dot(B) * lc + A.dot(C) * lb + B.dot(C) * la;
  return 2.0 * std::atan2(num, den);
}

/// Result of a closest-feature search.
struct Closest {
  Vec3 point = Vec3::Zero();
  double d2 = kInf;
  int tri = -1;
  int feature = kFace;
};

/// A near list's lane coordinates: offsets from the list's origin (its
/// triangle's centroid) in units of 1 / kLaneScale m (7.6 um), in int16:
/// within +-kLaneRange units (0.25 m).
constexpr double kLaneScale = 131072.0;  // 2^17: exact in either direction
constexpr int kLaneRange = 32767;
/// A query farther from the origin than this, in units, in any coordinate,
/// skips the prefilter (a box clamped to the range is only conservative for
/// points within it).
constexpr double kLaneReach = 30000.0;
/// Distance bounds in units of 1 / kGapScale m (0.24 um), in uint16: up to
/// 15.6 mm, above the lists' 2 kReachMax.
constexpr double kGapScale = 4194304.0;  // 2^22
constexpr std::uint16_t kNoLane = 0xffff;

/// Four of a near list's candidates, one cache line: their boxes in lane
/// units, lo moved down and hi up by one to two units and clamped to the
/// range (which leaves the gap to a point within the range as it is),
/// axis-major (lo[axis][lane]); their distance bounds, rounded down to the
/// gap unit; their triangles.  An unused lane has the empty box (lo
/// +kLaneRange, hi -kLaneRange), which every point within kLaneReach is
/// more than 2767 units (21 mm) from, and gap and triangle kNoLane.
struct alignas(64) NearBlock {
  std::int16_t lo[3][4];
  std::int16_t hi[3][4];
  std::uint16_t gap[4];
  std::uint16_t tri[4];
};
static_assert(sizeof(NearBlock) == 64, "a near block is one cache line");

/// Per triangle: its near list's origin, reach, length and first block.
/// The origin is the triangle's centroid (centroidOf), kept so that the
/// query does not pay its division.
struct NearHead {
  Vec3 origin = Vec3::Zero();  // the triangle's centroid, m
  double reach = 0.0;          // r_t, m (0: no list)
  int count = 0;               // the list's length, t included (0: no list)
  int block_begin = 0;         // its first block in near_blocks
};

/// Per-axis gaps above this many lane units are taken as this (kept
/// beyond any bound: 2^14 units squared exceeds (2 kReachMax)^2), so that
/// three squares sum within 32 bits.
constexpr int kLaneGapCap = 16383;

/// Bit j set: lane j's box may lie within sqrt(thr) of pq (the query in
/// lane units, truncated, within kLaneReach of the origin; thr in units
/// squared, rounded up); clear only where the box is certainly farther.
/// Exact integer arithmetic: the boxes are grown by at least a unit, more
/// than pq is off, so the gap it computes per axis is below the query's, and
/// a box it clears has its triangle farther than sqrt(thr).
inline int nearBlockMask(const NearBlock& b, const std::int16_t pq[3], std::int32_t thr) {
#if defined(__SSE2__)
  __m128i sum = _mm_setzero_si128();
  const __m128i zero = _mm_setzero_si128();
  const __m128i cap = _mm_set1_epi16(kLaneGapCap);
  for (int k = 0; k < 3; ++k) {
    const __m128i pk = _mm_set1_epi16(pq[k]);
    const __m128i lo = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(b.lo[k]));
    const __m128i hi = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(b.hi[k]));
    // Saturating: a difference beyond 16 bits is at the cap anyway.
    __m128i g = _mm_max_epi16(_mm_max_epi16(_mm_subs_epi16(lo, pk), _mm_subs_epi16(pk, hi)), zero);
    g = _mm_min_epi16(g, cap);
    const __m128i g32 = _mm_unpacklo_epi16(g, zero);  // four lanes, 32 bits each
    sum = _mm_add_epi32(sum, _mm_madd_epi16(g32, g32));
  }
  return _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpgt_epi32(sum, _mm_set1_epi32(thr)))) ^ 0xf;
#else
  int mask = 0;
  for (int j = 0; j < 4; ++j) {
    std::int32_t sum = 0;
    for (int k = 0; k < 3; ++k) {
      int g = std::max(std::max(b.lo[k][j] - pq[k], pq[k] - b.hi[k][j]), 0);
      g = std::min(g, kLaneGapCap);
      sum += g * g;
    }
    if (sum <= thr) mask |= 1 << j;
  }
  return mask;
#endif
}

/// One closed (or not) triangle mesh in a link frame, with its BVH.
struct Mesh {
  std::vector<Vec3> vertices;  // Bullet reads these in place (3 doubles each)
  std::vector<int> indices;    // 3 per triangle, Bullet reads these in place
  std::vector<Tri> tris;
  std::vector<double> area;
  std::vector<char> touchable;
  std::vector<Vec3> edge_pn;     // 3 per triangle: edges AB, BC, CA
  std::vector<Vec3> vertex_pn;   // angle-weighted, per vertex
  std::vector<double> cum_area;  // cumulative touchable area, per triangle
  double touchable_area = 0.0;
  int num_touchable = 0;
  int last_touchable = -1;
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
  std::vector<Node> nodes;          // Bullet's BVH, root first, exact boxes
  MeshTopology topology;            // summed over the pieces
  std::vector<int> piece_start;     // first triangle of each piece (file or primitive), then size()
  bool watertight = true;           // one piece, closed: the pseudo-normal sign is exact
  std::vector<WindingNode> wnodes;  // per node, for the winding number
  // Per node, for the line walk: its box grown by kSegmentBoxSlack,
  // slab[0] = lo - slack, slab[1] = hi + slack (the values segmentMeetsBox computes).
  struct SlabBox {
    double slab[2][3];
  };
  std::vector<SlabBox> slab_boxes;
  // Per internal node, its children's boxes side by side (lane 0 the left
  // child, lane 1 the right), axis-major, for the closest-point walk: both
  // box distances at once.  Leaves' entries are unused.
  struct ChildBoxes {
    double lo[3][2];
    double hi[3][2];
    bool touchable[2];  // the children's Node::touchable
  };
  std::vector<ChildBoxes> child_boxes;
  // Local candidates of the hinted touchable query (closestNear): per
  // touchable triangle t, every touchable triangle that may lie within 2 r_t
  // of t (by a lower bound of their distance: the larger of their boxes'
  // gap and their gap along the line through the centroids), t first and
  // the rest by that bound.  The rest are stored four to a block, from
  // near_heads[t].block_begin (blocks of one list are adjacent; the lists
  // are in the order they are built).  A mesh of kNoLane triangles or more
  // has no lists.
  std::vector<NearHead> near_heads;  // per triangle
  std::vector<NearBlock> near_blocks;
  // Declared in this order so the shape goes before the array it reads.
  std::unique_ptr<btTriangleIndexVertexArray> iva;
  std::unique_ptr<btBvhTriangleMeshShape> shape;

  int size() const { return static_cast<int>(tris.size()); }
  /// hint: a triangle near p (-1: none); its distance bounds the walk.
  bool closest(const Vec3& p, bool touchable_only, Closest* out, int hint = -1) const;
  void nearest(int node, const Vec3& p, bool touchable_only, Closest* best) const;
  /// A leaf's triangle against the best so far (both walks).
  void visitLeaf(int tri, const Vec3& p, bool touchable_only, Closest* best) const;
  /// The same walk with an explicit stack (no calls per node): the same
  /// nodes and triangles in the same order, so the same result.
  void nearestIterative(const Vec3& p, bool touchable_only, Closest* best) const;
  /// The touchable answer from the hint's candidates alone, when they
  /// certify it: d2h (p's squared distance to the hint, computed) within the
  /// hint's reach and one candidate nearer than every other by a relative
  /// 1e-8.  Then it is the walk's answer (same triangle, point and feature).
  /// False (out untouched) otherwise.
  bool closestNear(const Vec3& p, int hint, const Vec3& qh, double d2h, int feature_h, Closest* out) const;
  /// Builds near_heads and near_blocks (touchable known).
  void buildNearLists();
  int depth = 0;  ///< longest root-to-leaf path of nodes, in nodes
  /// *hint (if given): a triangle near p, -1 for none; set to the closest
  /// triangle found (the same answer with or without it, sooner).
  double signedDistance(const Vec3& p, int* hint = nullptr) const;
  bool inBox(const Vec3& p) const { return !(p.array() < lo.array()).any() && !(p.array() > hi.array()).any(); }
  bool inside(const Vec3& p, int* hint = nullptr) const {
    if (!inBox(p)) return false;
    return watertight ? signedDistance(p, hint) < 0.0 : winding(p) > 0.5;
  }
  /// Generalised winding number of the whole surface at p (Jacobson et al.
  /// 2013): 1 inside a closed surface, 0 outside, the sum over overlapping
  /// parts, and a graceful fraction near the hole of an open one.  Far
  /// subtrees are taken as one dipole (Barill et al. 2018, first order),
  /// the near ones triangle by triangle.
  double winding(const Vec3& p) const { return nodes.empty() ? 0.0 : windingBelow(0, p) / (4.0 * kPi); }
  double windingBelow(int node, const Vec3& p) const;
  /// Winding number of the triangles [begin, end) at p, exact (every triangle).
  double windingOf(int begin, int end, const Vec3& p) const {
    double w = 0.0;
    for (int t = begin; t < end; ++t) w += solidAngle(p, tris[t].a, tris[t].b, tris[t].c);
    return w / (4.0 * kPi);
  }
  const Vec3& pseudoNormal(int tri, int feature) const {
    switch (feature) {
      case kVertexA:
        return vertex_pn[indices[3 * tri]];
      case kVertexB:
        return vertex_pn[indices[3 * tri + 1]];
      case kVertexC:
        return vertex_pn[indices[3 * tri + 2]];
      case kEdgeAB:
        return edge_pn[3 * tri];
      case kEdgeBC:
        return edge_pn[3 * tri + 1];
      case kEdgeCA:
        return edge_pn[3 * tri + 2];
      default:
        return tris[tri].n;
    }
  }
};

void Mesh::visitLeaf(int tri, const Vec3& p, bool touchable_only, Closest* best) const {
  if (touchable_only && !touchable[tri]) return;
  const Tri& t = tris[tri];
  const double plane = (p - t.a).dot(t.n);
  if (plane * plane >= best->d2) return;  // its plane is already farther than the best
  int feature = kFace;
  const Vec3 q = closestOnTriangle(p, t.a, t.b, t.c, &feature);
  const double d2 = (p - q).squaredNorm();
  if (d2 < best->d2) {
    best->point = q;
    best->d2 = d2;
    best->tri = tri;
    best->feature = feature;
  }
}

void Mesh::nearest(int i, const Vec3& p, bool touchable_only, Closest* best) const {
  const Node& n = nodes[i];
  if (n.left < 0) {
    visitLeaf(n.second, p, touchable_only, best);
    return;
  }
  const Node& l = nodes[n.left];
  const Node& r = nodes[n.second];
  const double dl = touchable_only && !l.touchable ? kInf : boxDistance2(l, p);
  const double dr = touchable_only && !r.touchable ? kInf : boxDistance2(r, p);
  // Nearer child first, so the best distance shrinks early and prunes more.
  if (dl <= dr) {
    if (dl < best->d2) nearest(n.left, p, touchable_only, best);
    if (dr < best->d2) nearest(n.second, p, touchable_only, best);
  } else {
    if (dr < best->d2) nearest(n.second, p, touchable_only, best);
    if (dl < best->d2) nearest(n.left, p, touchable_only, best);
  }
}

/// Longest path the iterative walk's stack holds (deeper trees use the recursion).
constexpr int kMaxWalkDepth = 96;

/// boxDistance2 of both children of internal node n (ChildBoxes c) at p:
/// the same operations per lane ((lo - p) max (p - hi) max 0, squared,
/// (x + y) + z), so the same values.
inline void childDistances2(const Mesh::ChildBoxes& c, const Node& n, const Node* nodes, const Vec3& p, double* dl,
                            double* dr) {
#if defined(__SSE2__)
  (void)n;
  (void)nodes;
  __m128d sum = _mm_setzero_pd();
  for (int k = 0; k < 3; ++k) {
    const __m128d pk = _mm_set1_pd(p[k]);
    const __m128d g = _mm_max_pd(
        _mm_max_pd(_mm_sub_pd(_mm_loadu_pd(c.lo[k]), pk), _mm_sub_pd(pk, _mm_loadu_pd(c.hi[k]))), _mm_setzero_pd());
    const __m128d g2 = _mm_mul_pd(g, g);
    sum = k == 0 ? g2 : _mm_add_pd(sum, g2);
  }
  *dl = _mm_cvtsd_f64(sum);
  *dr = _mm_cvtsd_f64(_mm_unpackhi_pd(sum, sum));
#else
  (void)c;
  *dl = boxDistance2(nodes[n.left], p);
  *dr = boxDistance2(nodes[n.second], p);
#endif
}

void Mesh::nearestIterative(const Vec3& p, bool touchable_only, Closest* best) const {
  // The recursion, unrolled: at an internal node the nearer child is entered
  // at once when nearer than the best, the farther one pushed with its box
  // distance and tested again when popped, after the nearer subtree is done
  // (exactly when the recursion tests it).
  struct Pending {
    int node;
    double d2;
  };
  Pending stack[kMaxWalkDepth];
  int top = 0;
  int i = 0;
  for (;;) {
    const Node& n = nodes[i];
    if (n.left < 0) {
      visitLeaf(n.second, p, touchable_only, best);
    } else {
      double dl, dr;
      childDistances2(child_boxes[i], n, nodes.data(), p, &dl, &dr);
      if (touchable_only) {
        if (!child_boxes[i].touchable[0]) dl = kInf;
        if (!child_boxes[i].touchable[1]) dr = kInf;
      }
      const bool left_first = dl <= dr;
      const int first = left_first ? n.left : n.second;
      const double d_first = left_first ? dl : dr;
      // A farther child not nearer than the best now never will be (the
      // best only shrinks): the pop would skip it, so it is not pushed.
      const double d_second = left_first ? dr : dl;
      if (d_second < best->d2) stack[top++] = Pending{left_first ? n.second : n.left, d_second};
      if (d_first < best->d2) {
        i = first;
        continue;
      }
    }
    // Next: the most recent pending child still nearer than the best.
    for (;;) {
      if (top == 0) return;
      const Pending& pd = stack[--top];
      if (pd.d2 < best->d2) {
        i = pd.node;
        break;
      }
    }
  }
}

bool Mesh::closest(const Vec3& p, bool touchable_only, Closest* out, int hint) const {
  if (nodes.empty() || (touchable_only && num_touchable == 0) || !p.allFinite()) return false;
  Closest best;
  if (hint >= 0 && hint < size() && (!touchable_only || touchable[hint])) {
    // Warm start: the walk begins with the hint's distance d2h (slightly
    // enlarged) as its bound, but with no triangle.  It then visits, in the
    // same order, a subset of the nodes and triangles the unbounded walk
    // visits: only those that are nearer than the bound, which include every
    // triangle at the minimum (<= d2h).  Its result is the first triangle at
    // the minimum in that order, the same triangle as the unbounded walk
    // (ties included).  The slack, relative 1e-9 and 1e-20 m^2, exceeds the
    // rounding of the plane and box distances against d2, so the hint itself
    // (or a tie) is never pruned by its own bound.
    int feature = kFace;
    const Tri& t = tris[hint];
    const Vec3 qh = closestOnTriangle(p, t.a, t.b, t.c, &feature);
    const double d2h = (p - qh).squaredNorm();
    if (touchable_only && closestNear(p, hint, qh, d2h, feature, out)) return true;
    best.d2 = d2h + 1e-9 * d2h + 1e-20;
  }
  auto walk = [&](Closest* b) {
    if (depth <= kMaxWalkDepth)
      nearestIterative(p, touchable_only, b);
    else
      nearest(0, p, touchable_only, b);
  };
  walk(&best);
  if (best.tri < 0 && hint >= 0) {  // never seen; the unbounded walk is the definition
    best = Closest();
    walk(&best);
  }
  if (best.tri < 0) return false;
  *out = best;
  return true;
}

bool Mesh::closestNear(const Vec3& p, int hint, const Vec3& qh, double d2h, int feature_h, Closest* out) const {
  // Why this is the walk's answer.  Every touchable triangle s outside t's
  // list lies farther than 2 r from t (a lower bound of dist(s, t) says so),
  // so dist(p, s) > 2 r - dist(p, t), which the last test below puts beyond
  // the best distance found by more than the margin.  A candidate skipped
  // (past the stop, its box or its plane beyond margin(best)) is farther
  // than the margin too, and so is every other one the test at the end
  // sees.  The best is then unique by the margin: the walk (with or without
  // the hint's bound, which it passes) visits it, keeps it, and computes the
  // same point and feature with the same closestOnTriangle.
  const NearHead& head = near_heads[hint];
  const double r = head.reach;
  if (!(d2h < 4.0 * r * r)) return false;
  auto margin = [](double d2) { return d2 + 1e-8 * d2 + 1e-20; };
  Closest best;  // the hint, first in its list
  best.point = qh;
  best.d2 = d2h;
  best.tri = hint;
  best.feature = feature_h;
  double second = kInf;
  // The list is sorted by g, a lower bound of dist(s, t): a candidate past
  // dist(p, t) + sqrt(margin(best)) is farther than margin(best), as is every
  // later one (dist(p, s) >= g - dist(p, t)).  The stop is kept in gap units.
  const double dt = std::sqrt(d2h) + 1e-12;
  double stop = kGapScale * (dt + std::sqrt(margin(best.d2)));
  // The prefilter's bound for the best so far, in lane units squared,
  // rounded up (kept with it); best.d2 < 4 r^2 bounds it within 32 bits.
  auto prefilterBound = [&margin](double d2) {
    return static_cast<std::int32_t>(std::min(margin(d2) * kLaneScale * kLaneScale + 1.0, 1073741824.0));
  };
  std::int32_t thr = prefilterBound(best.d2);
  // Lane j of blk: past the stop, the end (every later one is past it too,
  // and the stop only shrinks); else tested against the best.  Inlined in
  // both loops below (called out of line, it kept best, second, stop and
  // thr in memory: 1 % more instructions, 3.5 % more time over the replay).
  auto visit = [&](const NearBlock& blk, int j) __attribute__((always_inline)) {
    if (blk.gap[j] > stop) return false;
    const int s = blk.tri[j];
    const Tri& t = tris[s];
    const double plane = (p - t.a).dot(t.n);
    if (plane * plane > margin(best.d2)) return true;
    int feature = kFace;
    const Vec3 q = closestOnTriangle(p, t.a, t.b, t.c, &feature);
    const double d2 = (p - q).squaredNorm();
    if (d2 < best.d2) {
      second = best.d2;
      best.point = q;
      best.d2 = d2;
      best.tri = s;
      best.feature = feature;
      stop = kGapScale * (dt + std::sqrt(margin(best.d2)));
      thr = prefilterBound(best.d2);
    } else if (d2 < second) {
      second = d2;
    }
    return true;
  };
  // A stored bound is rounded down: a candidate it no longer stops at is
  // farther than margin(best) (by the exact bound).  A candidate whose box
  // is farther than margin(best), which the prefilter may pass, has its
  // triangle farther too.  Either changes neither the best nor the stop, nor
  // whether second passes the test at the end.
  const NearBlock* blocks = near_blocks.data() + head.block_begin;
  const int num_blocks = (head.count + 2) / 4;  // the entries after t, four to a block
  const Vec3 pl = kLaneScale * (p - head.origin);
  if (pl.cwiseAbs().maxCoeff() < kLaneReach) {
    // Four candidates at a time through the prefilter: those it clears
    // change neither the best nor the stop, so the others meet the same
    // tests in the same order as one by one.
    // Truncated: less than a unit off, which the boxes' growth covers.
    const std::int16_t pq[3] = {static_cast<std::int16_t>(pl.x()), static_cast<std::int16_t>(pl.y()),
                                static_cast<std::int16_t>(pl.z())};
    for (int b = 0; b < num_blocks; ++b) {
      const NearBlock& blk = blocks[b];
      if (blk.gap[0] > stop) break;
      int mask = nearBlockMask(blk, pq, thr);
      for (int j = 0; mask != 0; ++j, mask >>= 1)
        if ((mask & 1) != 0 && !visit(blk, j)) goto done;
    }
  } else {
    for (int b = 0; b < num_blocks; ++b)
      for (int j = 0; j < 4 && blocks[b].tri[j] != kNoLane; ++j)
        if (!visit(blocks[b], j)) goto done;
  }
done:
  if (best.tri < 0 || !(second > margin(best.d2))) return false;
  if (!(std::sqrt(d2h) + std::sqrt(best.d2) * (1.0 + 1e-6) + 1e-12 < 2.0 * r)) return false;
  *out = best;
  return true;
}

/// A lower bound of the distance between triangles x and y, squared: their
/// gap along the axis a (of any length; len2 = |a|^2: a projection shortens
/// every distance), less a rounding allowance (1e-12 m, times |a|_1 >= |a|).
/// No square root: the gap in a's units, squared, over len2.
double axisGap2(const Tri& x, const Tri& y, const Vec3& a, double len2) {
  const double xa = a.dot(x.a), xb = a.dot(x.b), xc = a.dot(x.c);
  const double ya = a.dot(y.a), yb = a.dot(y.b), yc = a.dot(y.c);
  const double gap =
      std::max(std::min({ya, yb, yc}) - std::max({xa, xb, xc}), std::min({xa, xb, xc}) - std::max({ya, yb, yc})) -
      1e-12 * a.cwiseAbs().sum();
  return gap > 0.0 ? gap * gap / len2 : 0.0;
}

void Mesh::buildNearLists() {
  // Candidates per triangle at most, and r_t at most (m; the random walk's
  // steps are 2 mm per axis).  48 and 4 mm until stop 27: 64 and 5 mm answer
  // more of the steps from the list (the filter's loop 2.4 % fewer
  // instructions) for 1 MB more and a longer start-up, which runs on the
  // CPUs' threads since (SurfaceOptions::for_each).
  constexpr int kCap = LinkSurfaces::kNearCandidates;
  constexpr double kReachMax = LinkSurfaces::kNearReachMax;
  constexpr double kReachMin = 1.5e-3;  // m: below this a list is not kept (the 2 mm steps mostly leave it)
  // A mesh so fine that kCap triangles cover a disc of radius 2 x 2 mm on
  // average (2 mm: the reach below which the filter's steps mostly leave
  // it) gets no lists: the walk answers every query, and start-up does not
  // pay for lists it would seldom use (10-20 us per triangle here).
  constexpr double kReachWorth = 2e-3;  // m
  const int nt = size();
  near_heads.assign(nt, NearHead());
  near_blocks.clear();
  // Lanes name their triangle in 16 bits (kNoLane for none).
  if (num_touchable == 0 || nodes.empty() || nt >= kNoLane ||
      kCap * touchable_area < kPi * num_touchable * (2.0 * kReachWorth) * (2.0 * kReachWorth)) {
    return;  // none
  }
  // The list of t is the kCap + 1 least (d2, tri) over the touchable
  // triangles s with d2 = max(gap2, axis gap2) <= limit2 (gap2: of their
  // boxes; t itself first, d2 -1), less those beyond 2 r_t: a function of t
  // alone.  It is computed per cluster (a subtree of at most kCluster
  // triangles): one walk gathers every touchable leaf whose box gap to the
  // cluster's box is within limit (a superset of each member's: a member's
  // box lies in the cluster's, so its gaps are no smaller, rounding being
  // monotone, and an ancestor's gap is no larger than its leaves'); each
  // member then computes d2 for the gathered leaves, exactly as the
  // member's own walk of the tree would, and keeps the least.
  struct Cand {
    double d2;
    int tri, node;
  };
  auto before = [](const Cand& x, const Cand& y) { return x.d2 != y.d2 ? x.d2 < y.d2 : x.tri < y.tri; };
  constexpr int kCluster = 16;
  const double limit2 = 4.0 * kReachMax * kReachMax;
  const int nn = static_cast<int>(nodes.size());
  std::vector<int> leaves_below(nn, 1);  // children come after their parent
  for (int k = nn - 1; k >= 0; --k)
    if (nodes[k].left >= 0) leaves_below[k] = leaves_below[nodes[k].left] + leaves_below[nodes[k].second];
  // Box gap squared of box [lo, hi] to node n: per axis the larger of the
  // two differences, the positive ones squared and summed x, y, z.
  auto gap2 = [](const Vec3& blo, const Vec3& bhi, const Node& n) {
    double g2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double g = std::max(n.lo[k] - bhi[k], blo[k] - n.hi[k]);
      if (g > 0.0) g2 += g * g;
    }
    return g2;
  };
  // Every list fits (at most kCap entries, t's own outside the blocks), so
  // the blocks are written where they stay, in the order the lists are made.
  near_blocks.reserve(static_cast<std::size_t>(num_touchable) * ((kCap + 2) / 4));
  std::vector<int> members, gathered, todo;
  std::vector<Cand> cands, ordered(kCap);
  constexpr int kBuckets = 32;
  std::vector<int> bucket_start(kBuckets + 1), bucket_of(kCap);
  std::vector<double> root(kCap), ordered_root(kCap);  // the bounds, m (sqrt of d2)
  std::vector<std::uint16_t> stored_gap(kCap);
  todo.push_back(0);
  while (!todo.empty()) {
    const int c = todo.back();
    todo.pop_back();
    if (!nodes[c].touchable) continue;
    if (leaves_below[c] > kCluster) {
      todo.push_back(nodes[c].second);
      todo.push_back(nodes[c].left);
      continue;
    }
    // The cluster's members and the leaves near its box.
    members.clear();
    gathered.clear();
    const Vec3 clo = nodes[c].lo, chi = nodes[c].hi;
    std::vector<int>& walk = todo;  // reused below the pending clusters
    const std::size_t base = walk.size();
    walk.push_back(c);
    while (walk.size() > base) {
      const int i = walk.back();
      walk.pop_back();
      if (nodes[i].left < 0) {
        if (touchable[nodes[i].second]) members.push_back(i);
      } else {
        walk.push_back(nodes[i].second);
        walk.push_back(nodes[i].left);
      }
    }
    walk.push_back(0);
    while (walk.size() > base) {
      const int i = walk.back();
      walk.pop_back();
      const Node& n = nodes[i];
      if (!n.touchable || gap2(clo, chi, n) > limit2) continue;
      if (n.left < 0) {
        gathered.push_back(i);
      } else {
        walk.push_back(n.second);
        walk.push_back(n.left);
      }
    }
    for (const int mi : members) {
      const int t = nodes[mi].second;
      const Tri& tr = tris[t];
      const Vec3 tlo = tr.a.cwiseMin(tr.b).cwiseMin(tr.c), thi = tr.a.cwiseMax(tr.b).cwiseMax(tr.c);
      const Vec3 centre = centroidOf(tr);  // as a leaf's WindingNode::centre
      cands.clear();
      for (const int li : gathered) {
        const Node& n = nodes[li];
        const double g2 = gap2(tlo, thi, n);
        if (g2 > limit2) continue;
        const int s = n.second;
        double d2 = -1.0;  // the list's own triangle goes first
        if (s != t) {
          const Vec3 axis = wnodes[li].centre - centre;  // the leaf's triangle centroid
          const double len2 = axis.squaredNorm();
          d2 = len2 > 0.0 ? std::max(g2, axisGap2(tr, tris[s], axis, len2)) : g2;
          if (d2 > limit2) continue;
        }
        cands.push_back(Cand{d2, s, li});
      }
      int size = static_cast<int>(cands.size());
      // r_t: the cap's worth of candidates, and every triangle beyond them
      // farther than 2 r_t.  The (kCap + 1)-th least bound is one value
      // whatever the order of ties.
      double reach = kReachMax;
      if (size > kCap) {
        std::nth_element(cands.begin(), cands.begin() + kCap, cands.end(), before);
        reach = std::min(reach, 0.5 * std::sqrt(cands[kCap].d2) * (1.0 - 1e-9));
        size = kCap;  // the rest lie beyond 2 r_t
      }
      if (reach < kReachMin) continue;
      // The list: t first, then the candidates within 2 r_t by their bound,
      // in kBuckets steps of 2 kReachMax / kBuckets (a counting sort, stable:
      // one result).  Their stored bounds are made non-decreasing (each the
      // least of its own and the later ones), so that a stop at one is a
      // stop at every later one.
      // Each candidate's bound and bucket once (bucket -1: own, or beyond 2 r_t).
      int own = -1;
      std::fill(bucket_start.begin(), bucket_start.end(), 0);
      for (int k = 0; k < size; ++k) {
        const Cand& cd = cands[k];
        bucket_of[k] = -1;
        if (cd.tri == t) {
          own = k;
        } else if (cd.d2 <= 4.0 * reach * reach) {
          root[k] = std::sqrt(std::max(cd.d2, 0.0));
          bucket_of[k] = std::min(static_cast<int>(root[k] * (kBuckets / (2.0 * kReachMax))), kBuckets - 1);
          ++bucket_start[bucket_of[k] + 1];
        }
      }
      if (own < 0) continue;
      for (int b = 0; b < kBuckets; ++b) bucket_start[b + 1] += bucket_start[b];
      const int count = 1 + bucket_start[kBuckets];
      ordered[0] = cands[own];
      for (int k = 0; k < size; ++k) {
        if (bucket_of[k] < 0) continue;
        const int at = 1 + bucket_start[bucket_of[k]]++;
        ordered[at] = cands[k];
        ordered_root[at] = root[k];
      }
      // Rounded down (a lower bound still); at most 2 kReachMax, within 16 bits.
      std::uint16_t later = kNoLane - 1;
      for (int k = count - 1; k >= 1; --k) {
        const double gap = std::min(kGapScale * ordered_root[k], kNoLane - 1.0);
        later = std::min(later, static_cast<std::uint16_t>(gap));  // truncated: rounded down
        stored_gap[k] = later;
      }
      NearHead& head = near_heads[t];
      head.origin = centre;
      head.reach = reach;
      head.count = count;
      head.block_begin = static_cast<int>(near_blocks.size());
      // A coordinate in lane units, moved outward by one to two units
      // (truncated, then two) and clamped to the range.
      auto lane = [&centre](double x, int axis, int outward) {
        const double u = std::min(std::max(kLaneScale * (x - centre[axis]), -4e4), 4e4);
        return static_cast<std::int16_t>(std::min(std::max(static_cast<int>(u) + outward, -kLaneRange), kLaneRange));
      };
      for (int k0 = 1; k0 < count; k0 += 4) {
        NearBlock blk;
        for (int j = 0; j < 4; ++j) {
          const int k = k0 + j;
          if (k >= count) {
            for (int ax = 0; ax < 3; ++ax) {
              blk.lo[ax][j] = kLaneRange;
              blk.hi[ax][j] = -kLaneRange;
            }
            blk.gap[j] = kNoLane;
            blk.tri[j] = kNoLane;
            continue;
          }
          const Node& n = nodes[ordered[k].node];
          for (int ax = 0; ax < 3; ++ax) {
            blk.lo[ax][j] = lane(n.lo[ax], ax, -2);
            blk.hi[ax][j] = lane(n.hi[ax], ax, 2);
          }
          blk.gap[j] = stored_gap[k];
          blk.tri[j] = static_cast<std::uint16_t>(ordered[k].tri);
        }
        near_blocks.push_back(blk);
      }
    }
  }
}

double Mesh::signedDistance(const Vec3& p, int* hint) const {
  Closest c;
  if (!closest(p, false, &c, hint != nullptr ? *hint : -1)) return kInf;
  if (hint != nullptr) *hint = c.tri;
  const double d = std::sqrt(c.d2);
  if (!watertight) return winding(p) > 0.5 ? -d : d;
  const Vec3 r = p - c.point;
  return r.dot(pseudoNormal(c.tri, c.feature)) < 0.0 ? -d : d;
}

/// A subtree farther than this many of its radii is one dipole.
constexpr double kWindingFar = 3.0;

double Mesh::windingBelow(int i, const Vec3& p) const {
  const Node& n = nodes[i];
  if (n.left < 0) {
    const Tri& t = tris[n.second];
    return solidAngle(p, t.a, t.b, t.c);
  }
  const WindingNode& w = wnodes[i];
  const Vec3 r = w.centre - p;
  const double d = r.norm();
  if (d > kWindingFar * w.radius) return w.normal_area.dot(r) / (d * d * d);  // solid angle of the dipole
  return windingBelow(n.left, p) + windingBelow(n.second, p);
}

/// Re-intersects every triangle it is given exactly with the caller's line
/// (Moller-Trumbore on our own double data) and keeps the hits sorted,
/// without allocating.  Which of two hits within kDedupDistance is kept, and
/// which hits survive max_hits, depends on the order triangles come in.
class LineCollector {
 public:
  LineCollector(const Mesh& mesh, const Vec3& origin, const Vec3& dir, LineHit* hits, int max_hits)
      : mesh_(mesh), o_(origin), d_(dir), dn_(dir.norm()), hits_(hits), max_(max_hits) {}

  void triangle(int tri) {
    const Tri& t = mesh_.tris[tri];
    const Vec3 e1 = t.b - t.a;
    const Vec3 e2 = t.c - t.a;
    const Vec3 pv = d_.cross(e2);
    const double det = e1.dot(pv);
    if (det == 0.0) return;
    const double inv = 1.0 / det;
    const Vec3 tv = o_ - t.a;
    const double u = tv.dot(pv) * inv;
    if (u < -kBaryEps || u > 1.0 + kBaryEps) return;
    const Vec3 qv = tv.cross(e1);
    const double v = d_.dot(qv) * inv;
    if (v < -kBaryEps || u + v > 1.0 + kBaryEps) return;
    insert(e2.dot(qv) * inv, tri);
  }
  int count() const { return count_; }

 private:
  void insert(double t, int tri) {
    for (int i = 0; i < count_; ++i) {
      if (std::abs(hits_[i].t - t) * dn_ < kDedupDistance) return;
    }
    if (count_ == max_) {
      if (t >= hits_[count_ - 1].t) return;
      --count_;  // drop the farthest
    }
    int i = count_;
    while (i > 0 && hits_[i - 1].t > t) {
      hits_[i] = hits_[i - 1];
      --i;
    }
    LineHit& h = hits_[i];
    h.t = t;
    h.point = o_ + t * d_;
    h.normal = mesh_.tris[tri].n;
    h.triangle = tri;
    h.entering = d_.dot(h.normal) < 0.0;
    ++count_;
  }

  const Mesh& mesh_;
  const Vec3 o_, d_;
  const double dn_;
  LineHit* hits_;
  const int max_;
  int count_ = 0;
};

/// performRaycast callback (the reference path, LinkSurfaces::intersectLineBullet):
/// every triangle Bullet reports goes to the collector.  Returning
/// m_hitFraction unchanged (1) keeps Bullet reporting the hits beyond it.
class LineCallback : public btTriangleRaycastCallback {
 public:
  LineCallback(const btVector3& from, const btVector3& to, LineCollector* collector)
      : btTriangleRaycastCallback(from, to), collector_(collector) {}
  btScalar reportHit(const btVector3& /*normal*/, btScalar /*fraction*/, int /*part*/, int tri) override {
    // Bullet accepts points up to 1e-4 (relative) outside a triangle; the
    // collector decides with our own data.
    collector_->triangle(tri);
    return m_hitFraction;
  }

 private:
  LineCollector* collector_;
};

/// Boxes are grown by this for the segment walk, m: far above the rounding
/// of the slab test and of the collector's barycentric slack (kBaryEps).
constexpr double kSegmentBoxSlack = 1e-9;

/// Does segment s + t (e - s), t in [0, 1], meet box [lo, hi] grown by kSegmentBoxSlack?
inline bool segmentMeetsBox(const Vec3& s, const Vec3& inv_d, const Vec3& d, const Node& n) {
  double t0 = 0.0, t1 = 1.0;
  for (int k = 0; k < 3; ++k) {
    const double lo = n.lo[k] - kSegmentBoxSlack, hi = n.hi[k] + kSegmentBoxSlack;
    if (d[k] == 0.0) {
      if (s[k] < lo || s[k] > hi) return false;
      continue;
    }
    double a = (lo - s[k]) * inv_d[k], b = (hi - s[k]) * inv_d[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  return true;
}

/// segmentMeetsBox for a segment with no zero (and no subnormal) direction
/// component, each slab's entry and exit bound picked once by the sign of
/// the direction: (lo - s) inv_d <= (hi - s) inv_d where inv_d > 0 (rounding
/// is monotone), so this is the pair segmentMeetsBox orders by a compare,
/// the same values in the same order: the same answer.
struct SegmentSlabs {
  Vec3 s, inv;
  int neg[3];
  SegmentSlabs(const Vec3& start, const Vec3& inv_d) : s(start), inv(inv_d) {
    for (int k = 0; k < 3; ++k) neg[k] = inv_d[k] < 0.0 ? 1 : 0;
  }
  bool meets(const Mesh::SlabBox& n) const {
    double t0 = 0.0, t1 = 1.0;
    for (int k = 0; k < 3; ++k) {
      const double a = (n.slab[neg[k]][k] - s[k]) * inv[k], b = (n.slab[1 - neg[k]][k] - s[k]) * inv[k];
      t0 = std::max(t0, a);
      t1 = std::min(t1, b);
      if (t0 > t1) return false;
    }
    return true;
  }
};

/// No link geometry reaches this far from its link frame, m: a mesh in
/// millimetres without its scale 0.001 does, and so does a garbage vertex.
constexpr double kMaxCoordinate = 10.0;

/// The triangles of one piece of link geometry, in its own frame and unit.
TriangleMesh pieceMesh(const LinkMesh& lm) {
  switch (lm.kind) {
    case GeometryKind::kBox:
      return boxMesh(lm.size);
    case GeometryKind::kCylinder:
      return cylinderMesh(lm.size.x(), lm.size.y());
    case GeometryKind::kSphere:
      return sphereMesh(lm.size.x());
    case GeometryKind::kMesh:
      break;
  }
  try {
    return readMesh(lm.path);
  } catch (const ModelError& e) {
    throw ModelError(lm.describe() + ": " + e.what());
  }
}

/// Appends one piece of geometry to `mesh`, in the link frame; adds its edge
/// topology to `topo`.
void appendFile(const LinkMesh& lm, Mesh* mesh, MeshTopology* topo) {
  const TriangleMesh tm = pieceMesh(lm);
  if (!lm.scale.allFinite() || !(lm.scale.array() > 0.0).all()) {
    throw ModelError(lm.describe() + ": scale must have three positive components");
  }
  const int base = static_cast<int>(mesh->vertices.size());
  for (std::size_t k = 0; k < tm.vertices.size(); ++k) {
    const Vec3 x = lm.T_L_M * Vec3(lm.scale.cwiseProduct(tm.vertices[k]));
    if (!(x.cwiseAbs().maxCoeff() <= kMaxCoordinate)) {
      std::ostringstream os;
      os << lm.describe() << ": vertex " << k << " is at (" << x.transpose() << ") m in the link frame, more than "
         << kMaxCoordinate << " m from it (a unit error? a mesh in mm needs scale=\"0.001 0.001 0.001\")";
      throw ModelError(os.str());
    }
    mesh->vertices.push_back(x);
  }
  std::vector<std::array<int, 3>> kept;
  kept.reserve(tm.triangles.size());
  for (const auto& t : tm.triangles) {
    if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0]) continue;  // collapsed by welding
    const int i0 = base + t[0];
    const int i1 = base + t[1];
    const int i2 = base + t[2];
    const Vec3& a = mesh->vertices[i0];
    const Vec3& b = mesh->vertices[i1];
    const Vec3& c = mesh->vertices[i2];
    const Vec3 cr = (b - a).cross(c - a);
    const double len = cr.norm();
    if (!(len > 0.0)) continue;  // zero area: no normal, cannot be touched
    mesh->indices.insert(mesh->indices.end(), {i0, i1, i2});
    mesh->tris.push_back(Tri{a, b, c, cr / len});
    mesh->area.push_back(0.5 * len);
    kept.push_back(t);
  }
  const MeshTopology part = meshTopology(kept);
  topo->boundary_edges += part.boundary_edges;
  topo->non_manifold_edges += part.non_manifold_edges;
  topo->misoriented_edges += part.misoriented_edges;
}

/// Copies the subtree of Bullet's quantized node `i` into m->nodes (preorder,
/// so children come after their parent); returns its index there.  Bullet
/// stores the left child right after a node and the right child after the
/// left child's subtree (its escape index).
int flatten(const QuantizedNodeArray& q, int i, Mesh* m, std::vector<int>* seen) {
  const int me = static_cast<int>(m->nodes.size());
  m->nodes.emplace_back();
  if (q[i].isLeafNode()) {
    const int t = q[i].getTriangleIndex();
    if (t < 0 || t >= m->size() || q[i].getPartId() != 0) throw ModelError("unexpected Bullet BVH leaf");
    ++(*seen)[t];
    const Tri& tr = m->tris[t];
    Node& n = m->nodes[me];
    n.lo = tr.a.cwiseMin(tr.b).cwiseMin(tr.c);
    n.hi = tr.a.cwiseMax(tr.b).cwiseMax(tr.c);
    n.second = t;
    return me;
  }
  const int l = i + 1;
  const int r = q[l].isLeafNode() ? l + 1 : l + q[l].getEscapeIndex();
  const int a = flatten(q, l, m, seen);
  const int b = flatten(q, r, m, seen);
  Node& n = m->nodes[me];  // after the recursion: emplace_back may have moved the array
  n.left = a;
  n.second = b;
  n.lo = m->nodes[a].lo.cwiseMin(m->nodes[b].lo);
  n.hi = m->nodes[a].hi.cwiseMax(m->nodes[b].hi);
  return me;
}

/// Pseudo-normals, box, BVH; everything but the touchable flags.
void finish(Mesh* m, const std::string& what) {
  const int nt = m->size();
  if (nt == 0) throw ModelError(what + ": the meshes have no triangle of non-zero area");
  // Angle-weighted vertex pseudo-normals (Baerentzen and Aanaes 2005).
  m->vertex_pn.assign(m->vertices.size(), Vec3::Zero());
  for (int t = 0; t < nt; ++t) {
    const Tri& tr = m->tris[t];
    const Vec3* c[3] = {&tr.a, &tr.b, &tr.c};
    for (int k = 0; k < 3; ++k) {
      const Vec3 e1 = (*c[(k + 1) % 3] - *c[k]).normalized();
      const Vec3 e2 = (*c[(k + 2) % 3] - *c[k]).normalized();
      const double angle = std::acos(std::clamp(e1.dot(e2), -1.0, 1.0));
      m->vertex_pn[m->indices[3 * t + k]] += angle * tr.n;
    }
  }
  // Edge pseudo-normals: sum of the normals of the faces sharing the edge.
  struct EdgeRef {
    int lo, hi, slot;
  };
  std::vector<EdgeRef> edges;
  edges.reserve(3 * nt);
  for (int t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) {
      const int i = m->indices[3 * t + k];
      const int j = m->indices[3 * t + (k + 1) % 3];
      edges.push_back(EdgeRef{std::min(i, j), std::max(i, j), 3 * t + k});
    }
  }
  std::sort(edges.begin(), edges.end(),
            [](const EdgeRef& x, const EdgeRef& y) { return x.lo != y.lo ? x.lo < y.lo : x.hi < y.hi; });
  m->edge_pn.assign(3 * nt, Vec3::Zero());
  for (std::size_t g = 0; g < edges.size();) {
    std::size_t e = g;
    Vec3 sum = Vec3::Zero();
    while (e < edges.size() && edges[e].lo == edges[g].lo && edges[e].hi == edges[g].hi) {
      sum += m->tris[edges[e].slot / 3].n;
      ++e;
    }
    for (std::size_t k = g; k < e; ++k) m->edge_pn[edges[k].slot] = sum;
    g = e;
  }
  m->lo = m->hi = m->tris[0].a;
  for (const Tri& t : m->tris) {
    m->lo = m->lo.cwiseMin(t.a).cwiseMin(t.b).cwiseMin(t.c);
    m->hi = m->hi.cwiseMax(t.a).cwiseMax(t.b).cwiseMax(t.c);
  }
  m->touchable.assign(nt, 1);

  btIndexedMesh im;
  im.m_numTriangles = nt;
  im.m_triangleIndexBase = reinterpret_cast<const unsigned char*>(m->indices.data());
  im.m_triangleIndexStride = 3 * static_cast<int>(sizeof(int));
  im.m_numVertices = static_cast<int>(m->vertices.size());
  im.m_vertexBase = reinterpret_cast<const unsigned char*>(m->vertices.data());
  im.m_vertexStride = static_cast<int>(sizeof(Vec3));
  im.m_vertexType = PHY_DOUBLE;
  static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles for Bullet");
  m->iva = std::make_unique<btTriangleIndexVertexArray>();
  m->iva->addIndexedMesh(im, PHY_INTEGER);
  // The shape's local box, which its BVH is quantized over: the exact
  // coordinate range of the triangles' vertices, as Bullet's own pass finds
  // it (the vertex farthest along each axis, collision margin 0), so the
  // same BVH, without that pass (six walks over every triangle).
  m->iva->setPremadeAabb(toBt(m->lo), toBt(m->hi));
  m->shape = std::make_unique<btBvhTriangleMeshShape>(m->iva.get(), /*useQuantizedAabbCompression=*/true);

  // Take Bullet's hierarchy for the closest-point walk; recompute the boxes
  // from the triangles so the pruning does not depend on the quantization.
  btOptimizedBvh* bvh = m->shape->getOptimizedBvh();
  if (bvh == nullptr || !bvh->isQuantized()) throw ModelError(what + ": Bullet built no quantized BVH");
  std::vector<int> seen(nt, 0);
  m->nodes.reserve(2 * nt);
  flatten(bvh->getQuantizedNodeArray(), 0, m, &seen);
  if (std::count(seen.begin(), seen.end(), 1) != nt) {
    throw ModelError(what + ": Bullet's BVH does not hold every triangle exactly once");
  }
  {  // the tree's depth (children come after their parent), for the walk's stack
    std::vector<int> level(m->nodes.size(), 1);
    for (std::size_t k = 0; k < m->nodes.size(); ++k) {
      const Node& nd = m->nodes[k];
      if (nd.left >= 0) level[nd.left] = level[nd.second] = level[k] + 1;
      m->depth = std::max(m->depth, level[k]);
    }
  }
  m->child_boxes.resize(m->nodes.size());
  for (std::size_t k = 0; k < m->nodes.size(); ++k) {
    const Node& nd = m->nodes[k];
    if (nd.left < 0) continue;
    for (int a = 0; a < 3; ++a) {
      m->child_boxes[k].lo[a][0] = m->nodes[nd.left].lo[a];
      m->child_boxes[k].lo[a][1] = m->nodes[nd.second].lo[a];
      m->child_boxes[k].hi[a][0] = m->nodes[nd.left].hi[a];
      m->child_boxes[k].hi[a][1] = m->nodes[nd.second].hi[a];
    }
    m->child_boxes[k].touchable[0] = m->nodes[nd.left].touchable;  // updated with the hidden faces
    m->child_boxes[k].touchable[1] = m->nodes[nd.second].touchable;
  }
  m->slab_boxes.resize(m->nodes.size());
  for (std::size_t k = 0; k < m->nodes.size(); ++k) {
    for (int a = 0; a < 3; ++a) {
      m->slab_boxes[k].slab[0][a] = m->nodes[k].lo[a] - kSegmentBoxSlack;
      m->slab_boxes[k].slab[1][a] = m->nodes[k].hi[a] + kSegmentBoxSlack;
    }
  }
  // Winding-number moments; children come after their parent.
  m->wnodes.assign(m->nodes.size(), WindingNode());
  for (int k = static_cast<int>(m->nodes.size()) - 1; k >= 0; --k) {
    const Node& nd = m->nodes[k];
    WindingNode& w = m->wnodes[k];
    if (nd.left < 0) {
      const Tri& t = m->tris[nd.second];
      w.area = m->area[nd.second];
      w.normal_area = w.area * t.n;
      w.centre = centroidOf(t);
      w.radius = std::max({(t.a - w.centre).norm(), (t.b - w.centre).norm(), (t.c - w.centre).norm()});
      continue;
    }
    const WindingNode& l = m->wnodes[nd.left];
    const WindingNode& r = m->wnodes[nd.second];
    w.area = l.area + r.area;
    w.normal_area = l.normal_area + r.normal_area;
    w.centre =
        w.area > 0.0 ? Vec3((l.area * l.centre + r.area * r.centre) / w.area) : Vec3(0.5 * (l.centre + r.centre));
    w.radius = std::max((l.centre - w.centre).norm() + l.radius, (r.centre - w.centre).norm() + r.radius);
  }
}

/// Builds the mesh of a list of files; nullptr if the list is empty.
std::unique_ptr<Mesh> buildMesh(const std::vector<LinkMesh>& files, const std::string& what) {
  if (files.empty()) return nullptr;
  auto m = std::make_unique<Mesh>();
  for (const LinkMesh& f : files) {
    const int before = m->size();
    appendFile(f, m.get(), &m->topology);
    if (m->size() > before) m->piece_start.push_back(before);
  }
  m->piece_start.push_back(m->size());
  m->watertight = m->piece_start.size() == 2 && m->topology.closed();
  std::string names;
  for (const LinkMesh& f : files) names += (names.empty() ? "" : ", ") + f.describe();
  finish(m.get(), what + " (" + names + ")");
  return m;
}

/// The winding number of one piece's triangles [begin, end) at a point, with
/// a bound of its distance from the exact sum (Mesh::windingOf): a tree over
/// the piece (median splits, leaves of up to 8 triangles) whose nodes beyond
/// kFar of their radius count as one dipole.  A node's dipole misses its
/// triangles' solid angle by at most 2 A R / (d - R)^3 (A their area, R the
/// radius about the centre c, d = |c - p|: the flux kernel (y - p) / |y - p|^3
/// moves by at most 2 / (d - R)^3 per metre within the ball).  Start-up only.
class PieceWinding {
 public:
  static constexpr int kMinTriangles = 256;  // a smaller piece is summed exactly

  PieceWinding(const Mesh& m, int begin, int end) : m_(m) {
    order_.resize(end - begin);
    std::iota(order_.begin(), order_.end(), begin);
    nodes_.reserve(2 * order_.size() / kLeaf + 2);
    build(0, static_cast<int>(order_.size()));
  }

  /// Sum of the solid angles / 4 pi; *bound: at most its distance from the exact sum.
  double at(const Vec3& p, double* bound) const {
    double w = 0.0, err = 0.0;
    int stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& n = nodes_[stack[--top]];
      const Vec3 r = n.centre - p;
      const double d = r.norm();
      if (d > kFar * n.radius) {
        w += n.normal_area.dot(r) / (d * d * d);
        const double g = d - n.radius;
        err += 2.0 * n.area * n.radius / (g * g * g);
      } else if (n.left < 0 || top + 2 > 128) {
        for (int k = n.begin; k < n.end; ++k) {
          const Tri& t = m_.tris[order_[k]];
          w += solidAngle(p, t.a, t.b, t.c);
        }
      } else {
        stack[top++] = n.left;
        stack[top++] = n.right;
      }
    }
    *bound = err / (4.0 * kPi);
    return w / (4.0 * kPi);
  }

 private:
  static constexpr int kLeaf = 8;
  static constexpr double kFar = 6.0;
  struct Node {
    Vec3 centre = Vec3::Zero();
    Vec3 normal_area = Vec3::Zero();
    double area = 0.0, radius = 0.0;
    int left = -1, right = -1, begin = 0, end = 0;
  };

  int build(int lo, int hi) {
    const int me = static_cast<int>(nodes_.size());
    nodes_.emplace_back();
    Node n;
    n.begin = lo;
    n.end = hi;
    Vec3 bmin = Vec3::Constant(kInf), bmax = Vec3::Constant(-kInf);
    for (int k = lo; k < hi; ++k) {
      const int t = order_[k];
      const Tri& tr = m_.tris[t];
      const Vec3 c = centroidOf(tr);
      n.area += m_.area[t];
      n.centre += m_.area[t] * c;
      n.normal_area += m_.area[t] * tr.n;
      bmin = bmin.cwiseMin(c);
      bmax = bmax.cwiseMax(c);
    }
    n.centre = n.area > 0.0 ? Vec3(n.centre / n.area) : Vec3(0.5 * (bmin + bmax));
    for (int k = lo; k < hi; ++k) {
      const Tri& tr = m_.tris[order_[k]];
      n.radius = std::max({n.radius, (tr.a - n.centre).norm(), (tr.b - n.centre).norm(), (tr.c - n.centre).norm()});
    }
    if (hi - lo > kLeaf) {
      int axis = 0;
      (bmax - bmin).maxCoeff(&axis);
      const int mid = lo + (hi - lo) / 2;
      auto key = [&](int t) {
        const Tri& tr = m_.tris[t];
        return tr.a[axis] + tr.b[axis] + tr.c[axis];
      };
      std::nth_element(order_.begin() + lo, order_.begin() + mid, order_.begin() + hi,
                       [&](int x, int y) { return key(x) < key(y); });
      n.left = build(lo, mid);
      n.right = build(mid, hi);
    }
    nodes_[me] = n;
    return me;
  }

  const Mesh& m_;
  std::vector<int> order_;
  std::vector<Node> nodes_;
};

/// The joint angles at which the hidden-face test looks.
std::vector<double> testAngles(const Link& joint, int n) {
  std::vector<double> q(n);
  const bool limited = std::isfinite(joint.lower) && std::isfinite(joint.upper) && joint.upper > joint.lower;
  for (int k = 0; k < n; ++k) {
    if (!limited) {
      q[k] = -kPi + 2.0 * kPi * k / n;
    } else if (n == 1) {
      q[k] = 0.5 * (joint.lower + joint.upper);
    } else {
      q[k] = joint.lower + (joint.upper - joint.lower) * k / (n - 1);
    }
  }
  return q;
}

/// Child link frame in the parent link frame at joint angle q.
Pose jointPose(const Link& joint, double q) {
  return joint.T_parent_joint * Pose{Eigen::AngleAxisd(q, joint.axis.normalized()).toRotationMatrix(), Vec3::Zero()};
}

}  // namespace

struct LinkSurfaces::Impl {
  std::vector<std::unique_ptr<Mesh>> links;  // nullptr: no surface
  std::unique_ptr<Mesh> root;

  const Mesh* mesh(int link) const {
    if (link < 0 || link >= static_cast<int>(links.size())) return nullptr;
    return links[link].get();
  }
};

namespace {

/// The default ForEachTask: every task in order on this thread (the first
/// exception ends it, as any runner's least k would).
void inOrder(int count, const std::function<void(int)>& task) {
  for (int k = 0; k < count; ++k) task(k);
}

/// After the hidden faces of m: its touchable areas, the tree's touchable
/// flags and the near lists.
void finishTouchable(Mesh& m) {
  m.cum_area.resize(m.size());
  double sum = 0.0;
  for (int t = 0; t < m.size(); ++t) {
    if (m.touchable[t]) {
      sum += m.area[t];
      ++m.num_touchable;
      m.last_touchable = t;
    }
    m.cum_area[t] = sum;
  }
  m.touchable_area = sum;
  // Children come after their parent: a reverse sweep sees them first.
  for (int k = static_cast<int>(m.nodes.size()) - 1; k >= 0; --k) {
    Node& nd = m.nodes[k];
    nd.touchable =
        nd.left < 0 ? m.touchable[nd.second] != 0 : m.nodes[nd.left].touchable || m.nodes[nd.second].touchable;
    if (nd.left >= 0) {
      m.child_boxes[k].touchable[0] = m.nodes[nd.left].touchable;
      m.child_boxes[k].touchable[1] = m.nodes[nd.second].touchable;
    }
  }
  m.buildNearLists();
}

}  // namespace

LinkSurfaces::LinkSurfaces(const RobotModel& model) : LinkSurfaces(model, SurfaceOptions{}) {}

LinkSurfaces::LinkSurfaces(const RobotModel& model, const SurfaceOptions& options) : impl_(std::make_unique<Impl>()) {
  if (!(options.hidden_offset >= 0.0) || !std::isfinite(options.hidden_offset)) {
    throw ModelError("SurfaceOptions.hidden_offset must be finite and >= 0");
  }
  if (options.hidden_angles < 1) throw ModelError("SurfaceOptions.hidden_angles must be >= 1");
  const int n = model.n();
  const ForEachTask forEach = options.for_each ? options.for_each : ForEachTask(inOrder);
  impl_->links.resize(n);
  // Reading and building the meshes: body 0 is the root link, body i + 1
  // link i; each task writes its own mesh.  The bodies go largest first by
  // their files' bytes (a guess of the work, for the runner's balance only:
  // a primitive counts as a small file, a file that cannot be read as none),
  // and a failure is kept per body and the first body's rethrown, so that
  // the order changes neither the surfaces nor the error.
  auto guess = [](const std::vector<LinkMesh>& meshes) {
    std::uintmax_t bytes = 0;
    for (const LinkMesh& lm : meshes) {
      if (lm.kind != GeometryKind::kMesh) {
        bytes += 4096;
        continue;
      }
      std::error_code ec;
      const std::uintmax_t size = std::filesystem::file_size(lm.path, ec);
      if (!ec) bytes += size;
    }
    return bytes;
  };
  std::vector<std::uintmax_t> work(n + 1);
  work[0] = guess(model.root_meshes);
  for (int i = 0; i < n; ++i) work[i + 1] = guess(model.links[i].meshes);
  std::vector<int> bodies(n + 1);
  std::iota(bodies.begin(), bodies.end(), 0);
  std::stable_sort(bodies.begin(), bodies.end(), [&](int a, int b) { return work[a] > work[b]; });
  std::vector<std::exception_ptr> failed(n + 1);
  forEach(n + 1, [&](int task) {
    const int k = bodies[task];
    try {
      if (k == 0)
        impl_->root = buildMesh(model.root_meshes, "root link '" + model.root_link + "'");
      else
        impl_->links[k - 1] = buildMesh(model.links[k - 1].meshes, "link '" + model.links[k - 1].link_name + "'");
    } catch (...) {
      failed[k] = std::current_exception();
    }
  });
  for (const std::exception_ptr& e : failed)
    if (e) std::rethrow_exception(e);
  // The links with a mesh, largest first (the longest tasks start first, so
  // that runners on several threads end together).
  std::vector<int> order;
  for (int i = 0; i < n; ++i)
    if (impl_->links[i]) order.push_back(i);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return impl_->links[a]->size() > impl_->links[b]->size(); });
  const int num_meshes = static_cast<int>(order.size());

  // Hidden faces, then the rest that follows from them (finishTouchable).
  // Poses are precomputed per neighbour and angle.  Link i's task reads its
  // neighbours' geometry (vertices, triangles, tree and winding nodes:
  // built, not written here) and writes its own touchable flags, areas and
  // near lists.
  forEach(num_meshes, [&](int task) {
    const int i = order[task];
    Mesh* m = impl_->links[i].get();
    const Mesh* parent = i == 0 ? impl_->root.get() : impl_->links[i - 1].get();
    const Mesh* child = i + 1 < n ? impl_->links[i + 1].get() : nullptr;
    std::vector<Pose> to_parent;  // this link -> parent link, per angle of joint i
    std::vector<Pose> to_child;   // this link -> child link, per angle of joint i+1
    if (parent != nullptr) {
      for (double q : testAngles(model.links[i], options.hidden_angles)) {
        to_parent.push_back(jointPose(model.links[i], q));
      }
    }
    if (child != nullptr) {
      for (double q : testAngles(model.links[i + 1], options.hidden_angles)) {
        to_child.push_back(jointPose(model.links[i + 1], q).inverse());
      }
    }
    // Per pose, the last closest triangle is the next query's hint: the
    // triangles come in mesh order, mostly neighbours (the same answers).
    std::vector<int> hint_parent(to_parent.size(), -1), hint_child(to_child.size(), -1);
    // Per pose, the last query of a closed mesh as a ball that lies wholly
    // on one side of its surface: the signed distance is 1-Lipschitz, so a
    // point within |d| of a point at signed distance d is on the same side.
    // The ball is shrunk by a relative 1e-6 and 1 nm, so that a point it
    // answers for lies at least that far from the surface, where the query's
    // sign (the pseudo-normal test) is exact: the same answer as the query.
    struct Ball {
      Vec3 centre = Vec3::Zero();
      double radius = -1.0;
      bool inside = false;
    };
    std::vector<Ball> ball_parent(to_parent.size()), ball_child(to_child.size());
    auto insideAll = [](const Mesh* other, const std::vector<Pose>& poses, std::vector<int>& hints,
                        std::vector<Ball>& balls, const Vec3& x) {
      if (other == nullptr || poses.empty()) return false;
      for (std::size_t k = 0; k < poses.size(); ++k) {
        const Vec3 y = poses[k] * x;
        Ball& b = balls[k];
        bool in;
        if (b.radius > 0.0 && (y - b.centre).squaredNorm() < b.radius * b.radius) {
          in = b.inside;
        } else if (other->watertight && other->inBox(y)) {
          const double d = other->signedDistance(y, &hints[k]);
          in = d < 0.0;
          b = Ball{y, std::isfinite(d) ? std::abs(d) * (1.0 - 1e-6) - 1e-9 : -1.0, in};
        } else {
          in = other->inside(y, &hints[k]);
        }
        if (!in) return false;
      }
      return true;
    };
    const int pieces = static_cast<int>(m->piece_start.size()) - 1;
    for (int k = 0; k < pieces; ++k) {
      const int begin = m->piece_start[k], end = m->piece_start[k + 1];
      // A large piece's own winding from its tree where the bound decides
      // the test, else summed exactly (the same decision either way).
      std::unique_ptr<PieceWinding> own;
      if (pieces > 1 && end - begin >= PieceWinding::kMinTriangles)
        own = std::make_unique<PieceWinding>(*m, begin, end);
      for (int t = begin; t < end; ++t) {
        const Tri& tr = m->tris[t];
        const Vec3 x = centroidOf(tr) + options.hidden_offset * tr.n;
        bool hidden = insideAll(parent, to_parent, hint_parent, ball_parent, x) ||
                      insideAll(child, to_child, hint_child, ball_child, x);
        // Inside another part of the same body (a finger in the hand): the
        // winding number of the other parts, the whole less this one's own.
        if (!hidden && pieces > 1) {
          const double whole = m->winding(x);
          bool decided = false;
          if (own) {
            // Both sums' rounding on top of the tree's bound.
            double bound = 0.0;
            const double v = whole - own->at(x, &bound) - 0.5;
            const double margin = bound + 1e-9 + 1e-13 * (end - begin);
            if (std::abs(v) > margin) {
              hidden = v > 0.0;
              decided = true;
            }
          }
          if (!decided) hidden = whole - m->windingOf(begin, end, x) > 0.5;
        }
        m->touchable[t] = hidden ? 0 : 1;
      }
    }
    // The rest reads this link's own flags alone, and the neighbours' tasks
    // read none of what it writes: the same task, no wait between.
    finishTouchable(*m);
  });
}

LinkSurfaces::~LinkSurfaces() = default;

int LinkSurfaces::numLinks() const { return static_cast<int>(impl_->links.size()); }

bool LinkSurfaces::hasSurface(int link) const { return impl_->mesh(link) != nullptr; }

int LinkSurfaces::numTriangles(int link) const {
  const Mesh* m = impl_->mesh(link);
  return m == nullptr ? 0 : m->size();
}

void LinkSurfaces::triangle(int link, int tri, Vec3* a, Vec3* b, Vec3* c) const {
  const Mesh* m = impl_->mesh(link);
  assert(m != nullptr && tri >= 0 && tri < m->size());
  const Tri& t = m->tris[tri];
  *a = t.a;
  *b = t.b;
  *c = t.c;
}

const Vec3& LinkSurfaces::triangleNormal(int link, int tri) const {
  const Mesh* m = impl_->mesh(link);
  assert(m != nullptr && tri >= 0 && tri < m->size());
  return m->tris[tri].n;
}

double LinkSurfaces::triangleArea(int link, int tri) const {
  const Mesh* m = impl_->mesh(link);
  assert(m != nullptr && tri >= 0 && tri < m->size());
  return m->area[tri];
}

double LinkSurfaces::touchableArea(int link) const {
  const Mesh* m = impl_->mesh(link);
  return m == nullptr ? 0.0 : m->touchable_area;
}

int LinkSurfaces::numTouchable(int link) const {
  const Mesh* m = impl_->mesh(link);
  return m == nullptr ? 0 : m->num_touchable;
}

double LinkSurfaces::totalArea(int link) const {
  const Mesh* m = impl_->mesh(link);
  double sum = 0.0;
  if (m != nullptr)
    for (double a : m->area) sum += a;
  return sum;
}

bool LinkSurfaces::bounds(int link, Vec3* lo, Vec3* hi) const {
  const Mesh* m = impl_->mesh(link);
  if (m == nullptr) return false;
  *lo = m->lo;
  *hi = m->hi;
  return true;
}

MeshTopology LinkSurfaces::topology(int link) const {
  const Mesh* m = impl_->mesh(link);
  return m == nullptr ? MeshTopology{} : m->topology;
}

bool LinkSurfaces::touchable(int link, int tri) const {
  const Mesh* m = impl_->mesh(link);
  return m != nullptr && tri >= 0 && tri < m->size() && m->touchable[tri] != 0;
}

namespace {
bool closestImpl(const Mesh* m, const Vec3& p, bool touchable_only, SurfacePoint* out, int hint = -1) {
  Closest c;
  if (m == nullptr || !m->closest(p, touchable_only, &c, hint)) return false;
  out->point = c.point;
  out->normal = m->tris[c.tri].n;
  out->triangle = c.tri;
  out->distance = std::sqrt(c.d2);
  return true;
}
}  // namespace

bool LinkSurfaces::closestPoint(int link, const Vec3& p_L, SurfacePoint* out) const {
  return closestImpl(impl_->mesh(link), p_L, false, out);
}

bool LinkSurfaces::closestTouchablePoint(int link, const Vec3& p_L, SurfacePoint* out) const {
  return closestImpl(impl_->mesh(link), p_L, true, out);
}

bool LinkSurfaces::closestTouchablePoint(int link, const Vec3& p_L, int hint, SurfacePoint* out) const {
  return closestImpl(impl_->mesh(link), p_L, true, out, hint);
}

int LinkSurfaces::localCandidates(int link, int tri, double* reach, std::vector<int>* candidates) const {
  const Mesh* m = impl_->mesh(link);
  *reach = 0.0;
  if (candidates != nullptr) candidates->clear();
  if (m == nullptr || tri < 0 || tri >= m->size()) return 0;
  const NearHead& head = m->near_heads[tri];
  *reach = head.reach;
  const int count = head.count;
  if (candidates != nullptr && count > 0) {
    candidates->push_back(tri);  // first in its own list
    for (int k = 1; k < count; ++k)
      candidates->push_back(m->near_blocks[head.block_begin + (k - 1) / 4].tri[(k - 1) % 4]);
  }
  return count;
}

double LinkSurfaces::signedDistance(int link, const Vec3& p_L) const {
  const Mesh* m = impl_->mesh(link);
  return m == nullptr ? kInf : m->signedDistance(p_L);
}

namespace {
/// The chord of the line origin + t dir through the mesh's bounding sphere
/// (slightly enlarged): it holds every intersection of the infinite line.
/// False if the line misses the sphere.
bool lineChord(const Mesh& m, const Vec3& origin_L, const Vec3& dir_L, double dn, Vec3* from, Vec3* to) {
  const Vec3 u = dir_L / dn;
  const Vec3 centre = 0.5 * (m.lo + m.hi);
  const double r = 0.5 * (m.hi - m.lo).norm() + 1e-3;
  const double s_mid = (centre - origin_L).dot(u);
  const double miss2 = (origin_L + s_mid * u - centre).squaredNorm();
  if (miss2 >= r * r) return false;
  const double half = std::sqrt(r * r - miss2);
  *from = origin_L + (s_mid - half) * u;
  *to = origin_L + (s_mid + half) * u;
  return true;
}

/// The chord of a line query on mesh m (null: no surface), or false where
/// the query has no hits to give (bad arguments, the line misses).
bool lineQuery(const Mesh* m, const Vec3& origin_L, const Vec3& dir_L, const LineHit* hits, int max_hits, Vec3* from,
               Vec3* to) {
  const double dn = dir_L.norm();
  if (m == nullptr || hits == nullptr || max_hits <= 0 || !(dn > 0.0) || !origin_L.allFinite() || !dir_L.allFinite()) {
    return false;
  }
  return lineChord(*m, origin_L, dir_L, dn, from, to);
}

/// Bullet's walk of the chord from-to: every triangle its boxes meet, to the collector.
int raycastBullet(const Mesh& m, const Vec3& from, const Vec3& to, LineCollector* collector) {
  LineCallback cb(toBt(from), toBt(to), collector);
  m.shape->performRaycast(&cb, toBt(from), toBt(to));
  return collector->count();
}
}  // namespace

int LinkSurfaces::intersectLine(int link, const Vec3& origin_L, const Vec3& dir_L, LineHit* hits, int max_hits) const {
  const Mesh* m = impl_->mesh(link);
  Vec3 from, to;
  if (!lineQuery(m, origin_L, dir_L, hits, max_hits, &from, &to)) return 0;
  LineCollector collector(*m, origin_L, dir_L, hits, max_hits);
  // A tree deeper than the walk's stack: Bullet's walk.
  if (m->depth > kMaxWalkDepth) return raycastBullet(*m, from, to, &collector);
  // Our tree is Bullet's, in the order Bullet walks it (preorder, left child
  // first): every triangle whose box the chord meets goes to the collector in
  // Bullet's order, so the same hits survive its deduplication and max_hits.
  // Bullet's quantized boxes only report more triangles, which the exact test
  // rejects.
  const Vec3 d = to - from;
  const Vec3 inv_d(d.x() != 0.0 ? 1.0 / d.x() : 0.0, d.y() != 0.0 ? 1.0 / d.y() : 0.0,
                   d.z() != 0.0 ? 1.0 / d.z() : 0.0);
  const bool slabs = inv_d.allFinite() && (d.array() != 0.0).all();
  const SegmentSlabs seg(from, inv_d);
  // A node is tested before it is pushed (the same nodes reach the
  // collector in the same order; a missed one costs no push and pop).
  auto meets = [&](int i) {
    return slabs ? seg.meets(m->slab_boxes[i]) : segmentMeetsBox(from, inv_d, d, m->nodes[i]);
  };
  int stack[kMaxWalkDepth + 1];  // a pending right child per level, and the node in hand
  int top = 0;
  if (meets(0)) stack[top++] = 0;
  while (top > 0) {
    const Node& n = m->nodes[stack[--top]];
    if (n.left < 0) {
      collector.triangle(n.second);
    } else {
      if (meets(n.second)) stack[top++] = n.second;  // after the left subtree
      if (meets(n.left)) stack[top++] = n.left;
    }
  }
  return collector.count();
}

int LinkSurfaces::intersectLineBullet(int link, const Vec3& origin_L, const Vec3& dir_L, LineHit* hits,
                                      int max_hits) const {
  const Mesh* m = impl_->mesh(link);
  Vec3 from, to;
  if (!lineQuery(m, origin_L, dir_L, hits, max_hits, &from, &to)) return 0;
  LineCollector collector(*m, origin_L, dir_L, hits, max_hits);
  return raycastBullet(*m, from, to, &collector);
}

SurfacePoint LinkSurfaces::samplePoint(int link, double u0, double u1, double u2) const {
  SurfacePoint s;
  const Mesh* m = impl_->mesh(link);
  if (m == nullptr || m->num_touchable == 0) return s;
  const double x = std::clamp(u0, 0.0, 1.0) * m->touchable_area;
  // First face whose cumulative area exceeds x; hidden faces span no area.
  int t = static_cast<int>(std::upper_bound(m->cum_area.begin(), m->cum_area.end(), x) - m->cum_area.begin());
  if (t >= m->size()) t = m->last_touchable;
  const Tri& tr = m->tris[t];
  const double r1 = std::sqrt(std::clamp(u1, 0.0, 1.0));
  const double w = std::clamp(u2, 0.0, 1.0);
  s.point = (1.0 - r1) * tr.a + (r1 * (1.0 - w)) * tr.b + (r1 * w) * tr.c;
  s.normal = tr.n;
  s.triangle = t;
  s.distance = 0.0;
  return s;
}

}  // namespace contact
