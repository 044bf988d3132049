#pragma once
/// \file mode_tracker.hpp
/// Modes of the particle cloud followed over iterations: greedy clustering,
/// a score per cluster, the clusters' means and spreads, nearest-pair
/// matching to the last iteration's tracks (birth, decay, pruning), smoothed
/// probabilities, and hysteresis on the top mode.

#include <cstdint>

#include "contact/particles.hpp"
#include "contact/types.hpp"

namespace contact {

/// Most modes (clusters) reported.
constexpr int kMaxModes = 4;
/// Most clusters formed per iteration.
constexpr int kMaxClusters = kMaxModes * 4;

/// The largest x >= 0 whose std::sqrt is <= r (r finite, >= 0; else NaN):
/// sqrt is correctly rounded, so monotone, and sqrt(d2) > r exactly when
/// d2 > sqrtAtMost(r).
double sqrtAtMost(double r);

/// Settings of the tracker (see CpfConfig for their meaning).
struct ModeTrackerOptions {
  double cluster_radius = 0.045;       ///< m
  double keep_probability = 0.02;      ///< modes below this are let go
  double probability_smoothing = 0.1;  ///< s
  double switch_ratio = 1.5;           ///< hysteresis of the top mode
  double settle_time = 0.0;            ///< s: over a contact's first settle_time both grow from nothing
                                       ///< (a tap is over before a 0.1 s average has moved)
  bool single_cluster = false;         ///< all particles in one cluster (the plain filter)
  bool equal_scores = false;           ///< every cluster scores 1 (the plain filter)
};

/// A mode followed over iterations.
struct Track {
  int link = -1;
  Vec3 p_L = Vec3::Zero();
  Vec3 n_L = Vec3::UnitZ();  ///< outward normal of the surface at p_L (UnitZ off the surface)
  double probability = 0.0;
  double choice = 0.0;  ///< the same smoothed over the contact's age (settle_time): picks the top
  double spread = 0.0;  ///< m, max(RMS distance of the cluster's particles, the surface's extent)
  int id = 0;
  int missed = 0;  ///< iterations without a matching cluster
};

/// Where a cluster's mean lands on the surface, and the extent the data
/// allow there (the tracker's view of surfaces and evidence).
class ModeSurface {
 public:
  virtual ~ModeSurface() = default;
  /// The surface point p_L nearest mean_L, its outward normal n_L and the
  /// extent there.  False if the link has no touchable surface.  hint: a
  /// triangle near mean_L (-1: none), for a query whose answer does not
  /// depend on it (LinkSurfaces::closestTouchablePoint).
  virtual bool project(int link, const Vec3& mean_L, int hint, Vec3* p_L, Vec3* n_L, double* extent) const = 0;
};

class ModeTracker {
 public:
  static constexpr int kMaxMissed = 25;  ///< a track unmatched this many iterations is let go

  explicit ModeTracker(const ModeTrackerOptions& opts);
  /// Forget the tracks (the identities counter goes on).
  void reset();
  /// One iteration on normalised weights (P.weight, P.order): writes
  /// P.cluster and updates the tracks.  `first`: the filter's first iteration
  /// (no smoothing).
  void update(Particles& P, int M, std::int64_t utime, bool first, const ModeSurface& surface);

  int numTracks() const { return num_tracks_; }
  const Track& track(int t) const { return tracks_[t]; }
  const Track* tracks() const { return tracks_; }
  /// Cluster of this iteration feeding track t (-1: none, the track decays).
  const int* trackClusters() const { return track_cluster_; }
  int topId() const { return top_id_; }
  int numClusters() const { return num_clusters_; }
  double clusterScore(int c) const { return cluster_score_[c]; }
  /// Tracks in report order: the top first, the others by probability; returns the count.
  int reportOrder(int* idx) const;

 private:
  void cluster(Particles& P, int M);
  double score(const Particles& P, int M);
  void moments(const Particles& P, int M);
  void match(const Particles& P, int* cluster_track, int* track_match) const;
  int candidates(const Particles& P, double alpha, double alpha_choice, double score_total, const int* cluster_track,
                 const int* track_match, Track* cand, int* cand_cluster);
  /// A kept track fed by cluster c: its point on the surface and spread.
  void finishTrack(Track& tr, int c, const Particles& P, const ModeSurface& surface) const;
  void keepBest(const Track* cand, const int* cand_cluster, int nc);
  void chooseTop(double switch_ratio);

  ModeTrackerOptions opts_;
  /// sqrt(d2) > cluster_radius exactly when d2 > this (sqrtAtMost; NaN:
  /// a radius it cannot stand for, the roots are compared)
  double radius2_ = 0.0;
  int num_clusters_ = 0;
  int cluster_seed_[kMaxClusters];
  double cluster_score_[kMaxClusters];
  Vec3 mean_[kMaxClusters];
  double spread_[kMaxClusters];
  Track tracks_[kMaxModes];
  int num_tracks_ = 0;
  int track_cluster_[kMaxModes];
  int top_id_ = -1;
  int next_id_ = 0;
  std::int64_t last_utime_ = 0;
  std::int64_t start_utime_ = 0;  ///< the contact's first update
};

}  // namespace contact
