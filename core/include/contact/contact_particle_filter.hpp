#pragma once
/// \file contact_particle_filter.hpp
/// The contact particle filter (eqs. 8-12), with the options that go beyond
/// the paper: evidence over a window of residuals, a force that must push
/// into the surface, particles on every candidate link, a share injected over
/// the whole surface, explicit hypotheses where the model makes the point
/// unidentifiable (joint axes meeting in one point), mode tracking with
/// hysteresis and mode-preserving resampling.  `paper_mode` turns all of it
/// off for comparison.

#include <cstdint>
#include <random>
#include <vector>

#include "contact/dynamics.hpp"
#include "contact/mesh_surface.hpp"

namespace contact {

/// Most modes (clusters) reported.
constexpr int kMaxModes = 4;

/// Settings of the filter; lengths in m, times in s, torques in N m.
struct CpfConfig {
  int num_particles = 200;             ///< M (eq. 8)
  int particles_per_cycle = 25;        ///< particles moved and weighed per sample; one
                                       ///< iteration spans ceil(M / this) samples
  double init_std = 0.02;              ///< spread of the initial particles around eq. 7, m
  double motion_std = 0.002;           ///< Sigma_motion = motion_std^2 I per iteration (eq. 9), m
  double meas_scale = 1.0;             ///< Sigma_meas = meas_scale^2 (sigma_j^2 + model_error^2) (eq. 10);
                                       ///< sigma_j is the residual's noise from the detector's noise model
  double model_error = 0.05;           ///< N m, the model's torque error, added to the noise in quadrature
  double force_prior = 100.0;          ///< N, std of a zero-mean prior on each force component (0: none)
  double window = 6.0;                 ///< evidence window, s (0: the current sample only, as in eq. 10)
  int window_samples = 30;             ///< residual snapshots kept over the window
  double steady_interval = 0.05;       ///< s; a snapshot is taken only while the residual is steady:
  double steady_tolerance = 0.05;      ///< |r(t) - r(t - interval)| <= tolerance |r(t)| (the window
                                       ///< assumes a force fixed in the base frame; a ramp is left out)
  bool push_only = true;               ///< the force must push into the surface (f . n <= 0)
  double friction_coefficient = 0.0;   ///< > 0: force inside the friction cone |f_t| <= mu |f_n|
  bool neighbour_links = true;         ///< particles on every candidate link, not only the isolated one
  double uniform_share = 0.05;         ///< share of particles re-drawn over the candidate surfaces each iteration
  bool structure_hypotheses = true;    ///< seed the points the concurrent-axes ray meets on the surface
  double hypothesis_share = 0.15;      ///< share of particles put on such a hypothesis
  bool mode_preserving = true;         ///< resample within modes, each keeping a minimum share
  double min_mode_share = 0.15;        ///< particles kept by every mode with probability >= keep_probability
  double keep_probability = 0.02;      ///< modes below this are let go
  double cluster_radius = 0.045;       ///< particles within this of a mode's seed join it, m
  double laplace_step = 0.003;         ///< m, step of the finite-difference curvature behind a mode's spread
  double max_spread = 0.15;            ///< m, cap on a mode's reported spread (a flat direction)
  double probability_smoothing = 0.1;  ///< time constant of the mode probabilities, s
  double switch_ratio = 1.5;           ///< the top mode changes only when another is this much more probable
  bool paper_mode = false;             ///< plain CPF: current sample only, free force, standard resampling,
                                       ///< one answer = weighted mean of all particles
  std::uint64_t seed = 1;              ///< generator seed (deterministic output)
};

/// One reported contact hypothesis.
struct ContactMode {
  int link = -1;             ///< 0-based link
  Vec3 p_L = Vec3::Zero();   ///< point, link frame, m
  Vec3 p_B = Vec3::Zero();   ///< point, base frame, m
  Vec3 f_B = Vec3::Zero();   ///< force on the robot, base frame, N
  double probability = 0.0;  ///< share of the posterior
  double spread = 0.0;       ///< RMS distance of the mode's particles from p_L, m
  double fit_error = 0.0;    ///< |r - J_c^T f| at the current sample, N m
};

/// Filter output for one sample.
struct CpfOutput {
  bool active = false;
  int num_modes = 0;  ///< modes[0] is the published estimate
  ContactMode modes[kMaxModes];
  int iteration = 0;  ///< completed iterations since the filter started (0: the prior
                      ///< around the pseudoinversion point is reported)
};

/// What the filter needs of the current sample.
struct CpfInput {
  std::int64_t utime = 0;
  const VecN* r = nullptr;      ///< residual, N m
  const VecN* sigma = nullptr;  ///< residual noise std per joint, N m
  unsigned candidates = 0;      ///< candidate links (bit mask)
  int isolated = -1;            ///< isolated link
  bool have_seed = false;       ///< a pseudoinversion point to start from
  int seed_link = -1;
  Vec3 seed_p_L = Vec3::Zero();
};

/// The filter: an immutable view of model and surfaces, and its own
/// preallocated state (particles, window, generator).  step() allocates nothing.
class ContactParticleFilter {
 public:
  ContactParticleFilter(const RobotModel& model, const LinkSurfaces& surfaces, const CpfConfig& cfg);

  /// Drop all particles and the window (contact ended, or a gap in the data).
  void reset();
  /// One sample while in contact.  ws holds the sample's kinematics.
  void step(const DynamicsWorkspace& ws, const CpfInput& in, CpfOutput& out);
  bool active() const { return active_; }

  int numParticles() const { return num_particles_; }
  int particleLink(int i) const { return link_[i]; }
  const Vec3& particlePoint(int i) const { return point_L_[i]; }
  double particleWeight(int i) const { return weight_[i]; }
  /// Concurrency point of joints 1..b+1 in link b's frame, if those axes meet in one point.
  bool concurrencyPoint(int link, Vec3* O_L) const;
  const CpfConfig& config() const { return cfg_; }

 private:
  struct Snapshot {
    std::int64_t utime = 0;
    Mat3 R[kMaxJoints];
    Vec3 o[kMaxJoints];
    Vec3 z[kMaxJoints];
    VecN r;
    VecN inv_sigma;
  };
  /// The windowed cost of a point p (link frame) on one link is a polynomial
  /// in p: each joint row of the scaled Jacobian is a = B p + d with B, d
  /// independent of the particle.  These sums make evaluate() O(1) in the
  /// window length:  A(p) = sum_ab T[a][b] p_a p_b + sum_a U[a] p_a + V,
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
  struct Track {
    int link = -1;
    Vec3 p_L = Vec3::Zero();
    double probability = 0.0;
    double spread = 0.0;
    int id = 0;
    int missed = 0;  ///< iterations without a matching cluster
  };
  static constexpr int kMaxMissed = 25;  ///< a track unmatched this many iterations is let go

  void start(const DynamicsWorkspace& ws, const CpfInput& in);
  void pushSnapshot(const DynamicsWorkspace& ws, const CpfInput& in, bool force);
  void snapshotStats(const Snapshot& snap, LinkStats* stats) const;
  /// Windowed least-squares force and cost for a point on a link.
  double evaluate(int link, const Vec3& p_L, const Vec3& n_L, Vec3* f_B) const;
  /// Posterior RMS extent of a mode along the surface, from the curvature of
  /// the cost at p_L in the tangent plane (Laplace approximation).
  double laplaceSpread(int link, const Vec3& p_L, const Vec3& n_L) const;
  void moveAndWeigh(int i);
  void finishIteration(const CpfInput& in);
  void report(const DynamicsWorkspace& ws, const CpfInput& in, CpfOutput& out);
  int drawCandidate(unsigned candidates);
  void placeAround(int i, int link, const Vec3& centre, double stdev);
  void placeUniform(int i, unsigned candidates);
  double gauss() { return normal_(rng_); }
  double uniform() { return uniform_(rng_); }

  const RobotModel& model_;
  const LinkSurfaces& surfaces_;
  CpfConfig cfg_;
  int num_joints_ = 0;
  int num_particles_ = 0;
  bool active_ = false;
  int cursor_ = 0;
  int iteration_ = 0;
  unsigned candidates_ = 0;
  std::int64_t last_utime_ = 0;

  // Particles (capacity num_particles, fixed at construction).
  std::vector<int> link_;
  std::vector<Vec3> point_L_;
  std::vector<Vec3> normal_L_;
  std::vector<double> logl_;
  std::vector<double> weight_;
  std::vector<Vec3> force_B_;
  std::vector<int> cluster_;
  std::vector<int> order_;
  std::vector<int> new_link_;
  std::vector<Vec3> new_point_L_;
  std::vector<Vec3> new_normal_L_;

  // Evidence window: a ring of snapshot times (their evidence lives in
  // snap_stats_) plus the live sample.
  std::vector<std::int64_t> window_;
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

  // Modes.
  int num_clusters_ = 0;
  int cluster_seed_[kMaxModes * 4];
  double cluster_score_[kMaxModes * 4];
  Track tracks_[kMaxModes];
  static constexpr int kReisolateSamples = 20;  ///< samples on another link before re-isolating
  int reisolate_count_ = 0;
  int start_link_ = -1;  ///< the pseudoinversion point the filter started from
  Vec3 start_p_L_ = Vec3::Zero();
  int num_tracks_ = 0;
  int track_cluster_[kMaxModes] = {-1, -1, -1, -1};
  int top_id_ = -1;
  int next_id_ = 0;

  // The plain filter's single answer (paper_mode).
  Vec3 paper_p_ = Vec3::Zero();
  Vec3 paper_f_ = Vec3::Zero();
  double paper_spread_ = 0.0;
  int paper_link_ = -1;

  // Model structure.
  bool has_O_[kMaxJoints];
  Vec3 O_L_[kMaxJoints];

  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
};

}  // namespace contact
