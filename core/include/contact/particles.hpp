#pragma once
/// \file particles.hpp
/// The filter's particles as one structure of arrays, sized once.

#include <vector>

#include "contact/types.hpp"

namespace contact {

struct Particles {
  std::vector<int> link;       ///< 0-based link the particle lies on (-1: not placed)
  std::vector<Vec3> point_L;   ///< point on the touchable surface, link frame, m
  std::vector<Vec3> normal_L;  ///< outward surface normal there, link frame
  std::vector<int> triangle;   ///< the triangle point_L lies on (-1: unknown), the next query's hint
  std::vector<double> logl;    ///< log-likelihood of the last weighing (eq. 10)
  std::vector<double> weight;  ///< normalised weight (eq. 12)
  std::vector<Vec3> force_B;   ///< the point's best force, base frame, N
  std::vector<int> cluster;    ///< cluster index, from the mode tracker
  std::vector<int> order;      ///< indices by weight, heaviest first
  /// Scratch of normaliseWeights: (weight, index) pairs sorted in place, so
  /// the sort compares values next to each other instead of through order.
  struct WeightKey {
    double weight;
    int index;
  };
  std::vector<WeightKey> sort_keys;
  /// The particles weighed so far this iteration, (logl, index) by logl,
  /// highest first, ties by index (sortLoglBatch); merge_keys: its scratch.
  std::vector<WeightKey> logl_keys;
  std::vector<WeightKey> merge_keys;

  /// Capacity for M particles; allocates, so call once.
  void resize(int M) {
    link.assign(M, -1);
    point_L.assign(M, Vec3::Zero());
    normal_L.assign(M, Vec3::UnitZ());
    triangle.assign(M, -1);
    logl.assign(M, 0.0);
    weight.assign(M, 0.0);
    force_B.assign(M, Vec3::Zero());
    cluster.assign(M, 0);
    order.assign(M, 0);
    sort_keys.assign(M, WeightKey{0.0, 0});
    logl_keys.assign(M, WeightKey{0.0, 0});
    merge_keys.assign(M, WeightKey{0.0, 0});
  }
  int capacity() const { return static_cast<int>(link.size()); }
  /// Copy particle i's placement (link, point, normal) from src to slot k.
  void copyPlacement(int k, const Particles& src, int i) {
    link[k] = src.link[i];
    point_L[k] = src.point_L[i];
    normal_L[k] = src.normal_L[i];
    triangle[k] = src.triangle[i];
  }
};

}  // namespace contact
