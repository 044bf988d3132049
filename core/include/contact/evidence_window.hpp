#pragma once
/// \file evidence_window.hpp
/// The filter's evidence: residual snapshots over a window (eq. 10 summed
/// over time, for a force fixed in the base frame), kept as per-link
/// sufficient statistics so a point's cost is O(1) in the window length; the
/// steadiness test that decides which samples enter; and the constrained
/// force fit behind every particle's likelihood.

#include <cstdint>
#include <vector>

#include "contact/dynamics.hpp"

namespace contact {

/// Settings of the evidence window (see CpfConfig for their meaning).
struct EvidenceOptions {
  double window = 6.0;                ///< s; 0: the current sample only (eq. 10)
  int window_samples = 30;            ///< snapshots kept over the window
  double steady_interval = 0.05;      ///< s
  double steady_tolerance = 0.05;     ///< relative
  double meas_scale = 1.0;            ///< scale of Sigma_meas
  double model_error = 0.05;          ///< N m, added to the noise in quadrature
  double force_prior = 100.0;         ///< N, std of the force prior (0: none)
  bool push_only = true;              ///< f . n <= 0
  double friction_coefficient = 0.0;  ///< > 0: friction cone
  double laplace_step = 0.003;        ///< m, finite-difference step of laplaceSpread
  double max_spread = 0.15;           ///< m, cap of laplaceSpread
};

/// The windowed cost of a point p (link frame) on one link is a polynomial
/// in p: each joint row of the scaled Jacobian is a = B p + d with B, d
/// independent of the point.  These sums make the cost O(1) in the window
/// length:  A(p) = sum_ab T[a][b] p_a p_b + sum_a U[a] p_a + V,
/// c(p) = C p + c0, s = sum y^2.
struct LinkStats {
  Mat3 T[3][3];
  Mat3 U[3];
  Mat3 V;
  Mat3 C;
  Vec3 c0;
  double s = 0.0;
  void setZero();
  void add(const LinkStats& o);
};

/// One sample's kinematics and scaled residual.
struct Snapshot {
  std::int64_t utime = 0;
  Mat3 R[kMaxJoints];
  Vec3 o[kMaxJoints];
  Vec3 z[kMaxJoints];
  VecN r;
  VecN inv_sigma;
};

/// Per-link statistics of one snapshot (stats has num_joints entries).
void snapshotStats(const Snapshot& snap, int num_joints, LinkStats* stats);

class EvidenceWindow {
 public:
  /// Allocates the ring; nothing afterwards.
  EvidenceWindow(int num_joints, const EvidenceOptions& opts);
  /// Empty the window and the steadiness history.
  void reset();
  /// The current sample: becomes the live sample, and a snapshot of the
  /// window when one is due and the residual is steady.
  void push(const DynamicsWorkspace& ws, std::int64_t utime, const VecN& r, const VecN& sigma);
  /// Windowed least-squares force (under the options' constraints) and its
  /// cost H (squared Mahalanobis mismatch summed over the window) for a point
  /// on a link.  loglik = -H / 2.
  double evaluate(int link, const Vec3& p_L, const Vec3& n_L, Vec3* f_B) const;
  /// Posterior RMS extent of a mode along the surface, from the curvature of
  /// the cost at p_L in the tangent plane (Laplace approximation), capped at max_spread.
  double laplaceSpread(int link, const Vec3& p_L, const Vec3& n_L) const;

  bool windowed() const { return !window_.empty(); }
  int snapshots() const { return win_count_; }           ///< snapshots in the window
  bool liveInWindow() const { return live_in_window_; }  ///< the last push became a snapshot
  const EvidenceOptions& options() const { return opts_; }

 private:
  bool steady(std::int64_t utime, const VecN& r);

  EvidenceOptions opts_;
  int num_joints_ = 0;
  std::vector<std::int64_t> window_;  ///< snapshot times, a ring (their evidence lives in snap_stats_)
  int win_count_ = 0;
  int win_head_ = 0;
  Snapshot live_;
  std::int64_t snapshot_period_us_ = 0;
  std::vector<LinkStats> snap_stats_;    ///< per snapshot and link, W x n
  std::vector<LinkStats> window_stats_;  ///< sum over the window, per link
  std::vector<LinkStats> live_stats_;    ///< the live sample, per link
  bool live_in_window_ = false;          ///< the live sample is the newest snapshot
  static constexpr int kHistory = 128;   ///< recent residuals, for the steadiness test
  VecN history_r_[kHistory];
  std::int64_t history_t_[kHistory] = {};
  int history_head_ = 0;
  int history_count_ = 0;
};

}  // namespace contact
