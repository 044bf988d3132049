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
#include <string>

#include "contact/dynamics.hpp"
#include "contact/evidence_window.hpp"
#include "contact/mesh_surface.hpp"
#include "contact/mode_tracker.hpp"
#include "contact/model_structure.hpp"
#include "contact/particles.hpp"
#include "contact/resampler.hpp"
#include "contact/sampler.hpp"

namespace contact {

/// Settings of the filter; lengths in m, times in s, torques in N m.
struct CpfConfig {
  int num_particles = 200;             ///< M (eq. 8)
  int particles_per_cycle = 25;        ///< particles moved and weighed per sample; one
                                       ///< iteration spans ceil(M / this) samples
  bool balanced_batches = true;        ///< the same work in every sample of an iteration: the sample that
                                       ///< resamples and the one that ends the iteration (weights, modes)
                                       ///< move fewer particles, the others more (the same number of samples
                                       ///< per iteration), and each sample's share mixes the generation's
                                       ///< kinds of particles (mode, hypothesis, injected)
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
                                       ///< assumes a force fixed in the base frame; a ramp is left out);
                                       ///< with force_scale the same on r / |r|
  bool force_scale = true;             ///< the window may give each snapshot its own force magnitude (a
                                       ///< force that grows and fades), used where that explains it better
                                       ///< (charged for the freedom); then the published force is the live
                                       ///< sample's magnitude along the window's direction
  double force_lead = 0.03;            ///< s (0: none): the published force makes up the residual's lag
                                       ///< behind a changing force (about 1 / K_O + output_filter): the live
                                       ///< residual goes ahead by that lag along its slope, fitted over the
                                       ///< last force_lead of residuals; with force_scale or force_drift
  bool force_free = false;             ///< the window may solve the force per snapshot, the point shared (a
                                       ///< force that turns: a soft hand dragged by the arm), used where that
                                       ///< explains it better, charged for the freedom; O(snapshots) per particle
  bool force_drift = true;             ///< the window may let the force change at a constant rate, the point
                                       ///< shared (a fingertip held by friction while the hand moves on: its
                                       ///< push turns), used where that explains it better, charged for the freedom
  std::string force_frame = "auto";    ///< base | link | auto: frame in which the window's force is shared
                                       ///< (link: a hand that follows a moving link); auto: the better fit
  bool forgetting = true;              ///< drop the snapshots that disagree with the recent ones at the
                                       ///< published point (it moved, or the force turned), with all older
  double forget_threshold = 3.0;       ///< misfit per joint (chi-square / n) that marks a snapshot
  double forget_recent = 0.3;          ///< s: the recent snapshots the old ones must agree with ...
  double forget_spread = 0.01;         ///< m: ... where those alone pin the point down this well
  bool rolling = true;                 ///< the point may roll on the link (a fingertip that keeps its
                                       ///< orientation while the link turns), where that explains it better
  bool push_only = true;               ///< the force must push into the surface (f . n <= 0)
  double friction_coefficient = 0.0;   ///< > 0: force inside the friction cone |f_t| <= mu |f_n|
  bool neighbour_links = true;         ///< particles on every candidate link, not only the isolated one
  bool remeasure_ruled_out = true;     ///< when the published mode leaves a link the residual has ruled out
                                       ///< (a joint beyond it sees the force), the window's per-snapshot
                                       ///< magnitudes, measured against it, are measured again against the new one
  bool scale_challenge = true;         ///< a point drawn over the candidates that explains the window with one
                                       ///< shared magnitude better than the published mode (with its own
                                       ///< magnitudes or one), within the noise, takes the reference
  bool mixture_spread = true;          ///< a mode's reported spread covers the mixture of the modes on its link
                                       ///< (widenByMixture)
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
  double settle_time = 0.3;            ///< s: over a contact's first settle_time the smoothing and the
                                       ///< hysteresis grow from nothing to the two above (a tap is short)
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
  double spread = 0.0;       ///< m: max(RMS distance of the mode's particles, Laplace extent of the
                             ///< cost at p_L, with mixture_spread the RMS distance from p_L to the
                             ///< contact under the modes on its link: widenByMixture); init_std at
                             ///< iteration 0; the plain filter (paper_mode): RMS distance of all particles
  double fit_error = 0.0;    ///< |r - J_c^T f| at the current sample, N m (r as measured: with
                             ///< force_lead, f is ahead of r by the residual's lag while it changes)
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
  const VecN* lag = nullptr;    ///< the residual's lag behind a ramp per joint, s (residualRampLag; null: none)
  unsigned candidates = 0;      ///< candidate links (bit mask)
  bool have_seed = false;       ///< a pseudoinversion point to start from
  int seed_link = -1;
  Vec3 seed_p_L = Vec3::Zero();
  Vec3 seed_f_B = Vec3::Zero();  ///< pseudoinversion's force (the first reference direction)
  bool seed_exact = false;       ///< the seed is on the line of action and explains r (a point force)
};

/// The units' settings from a CpfConfig: the one place paper_mode is read.
/// The plain filter (paper_mode) is a configuration of the units: current
/// sample only, free force, candidates = the seed link, no injection or
/// hypotheses, standard resampling over one cluster, and one answer, the
/// weighted mean of all particles.
struct CpfUnitOptions {
  EvidenceOptions evidence;
  ModeTrackerOptions modes;
  ResamplerOptions resampling;
  int num_particles = 200;
  int particles_per_cycle = 25;
  bool balanced_batches = true;
  double init_std = 0.02;
  double motion_std = 0.002;
  bool neighbour_links = true;
  bool remeasure_ruled_out = true;
  bool scale_challenge = true;
  bool mixture_spread = true;
  bool mean_answer = false;  ///< report the weighted mean of all particles, not the tracked modes
  std::uint64_t seed = 1;
};
/// Widens each of modes[0, count)'s spread to the RMS distance from its
/// point to the contact under the mixture of the modes on its link:
/// sqrt(sum_k p_k (s_k^2 + |x_k - x_m|^2) / sum_k p_k) over the modes k of
/// that link with p_k > 0 (x_k their points in the link frame, s_k their
/// spreads), capped at max_spread; a spread is never narrowed.  One mode on
/// a link keeps its own.  Several modes on one link say its point is that
/// uncertain, which each mode's own spread (its particles, its cost's
/// curvature) does not.
void widenByMixture(ContactMode* modes, int count, double max_spread);
CpfUnitOptions cpfUnitOptions(const CpfConfig& cfg);

/// The filter: an immutable view of model and surfaces, and its own
/// preallocated state (particles, window, generator).  step() allocates nothing.
/// It orchestrates the units: per sample the evidence window takes the
/// residual and a share of the particles is moved and weighed (eqs. 9-10);
/// once all are, weights (eq. 12), modes, resampling.
class ContactParticleFilter {
 public:
  ContactParticleFilter(const RobotModel& model, const LinkSurfaces& surfaces, const CpfConfig& cfg);

  /// Drop all particles and the window (contact ended, or a gap in the data).
  void reset();
  /// One sample while in contact.  ws holds the sample's kinematics.
  void step(const DynamicsWorkspace& ws, const CpfInput& in, CpfOutput& out);
  bool active() const { return active_; }

  int numParticles() const { return num_particles_; }
  int particleLink(int i) const { return particles_.link[i]; }
  const Vec3& particlePoint(int i) const { return particles_.point_L[i]; }
  /// Particle i's weight: of the generation last weighed (after the cycle
  /// that ends an iteration, the particles are that generation until the
  /// next cycle resamples them).
  double particleWeight(int i) const { return particles_.weight[i]; }
  /// Samples per iteration, ceil(M / particles_per_cycle), and where the
  /// share of sample c of an iteration ends (0 <= c < that; the shares are
  /// [batchEnd(c - 1), batchEnd(c)), the last ends at M).
  int samplesPerIteration() const { return static_cast<int>(batch_end_.size()); }
  int batchEnd(int c) const { return batch_end_[c]; }
  /// The slot a drawn generation's k-th particle takes (a permutation of 0..M-1).
  int slotOf(int k) const { return slot_[k]; }
  /// Concurrency point of joints 1..b+1 in link b's frame, if those axes meet in one point.
  bool concurrencyPoint(int link, Vec3* O_L) const { return structure_.concurrencyPoint(link, O_L); }
  const CpfConfig& config() const { return cfg_; }
  /// Scale challenges taken since the filter started (cpf.scale_challenge).
  int scaleChallenges() const { return challenges_; }

 private:
  /// The tracker's view of surfaces and evidence.
  class Surface final : public ModeSurface {
   public:
    Surface(const LinkSurfaces& s, const EvidenceWindow& w) : surfaces_(s), window_(w) {}
    bool project(int link, const Vec3& mean_L, int hint, Vec3* p_L, Vec3* n_L, double* extent) const override;

   private:
    const LinkSurfaces& surfaces_;
    const EvidenceWindow& window_;
  };
  /// The plain filter's single answer (mean_answer).
  struct MeanAnswer {
    int link = -1;
    Vec3 p_L = Vec3::Zero();
    Vec3 f_B = Vec3::Zero();
    double spread = 0.0;
  };
  static constexpr int kReisolateSamples = 20;      ///< samples on another link before re-isolating
  static constexpr int kOnsetSamples = 5;           ///< ... at a push's onset, on a link beyond the start link
  static constexpr std::int64_t kOnsetUs = 250000;  ///< us after the start that count as the onset

  void start(const DynamicsWorkspace& ws, const CpfInput& in);
  void moveAndWeigh(int i);
  void finishIteration(const CpfInput& in);
  /// The scale challenge at an iteration's end (cpf.scale_challenge): true
  /// where the iteration's best fresh particle under one shared magnitude
  /// took the window's reference instead of the published mode tr (in_use:
  /// tr's cost under the model in use).
  bool scaleChallenge(const Track& tr, double in_use);
  /// The resampling of the iteration that ended the cycle before.
  void resampleDue();
  void meanAnswer();
  void report(const DynamicsWorkspace& ws, const CpfInput& in, CpfOutput& out);
  /// One reported mode; f_B null: the windowed force fit at p_L, with the
  /// surface normal n_L there (null: looked up).
  void fillMode(const DynamicsWorkspace& ws, const CpfInput& in, int link, const Vec3& p_L, const Vec3* n_L,
                double probability, double spread, const Vec3* f_B, ContactMode& m) const;
  /// The next generation (next_, in the order it was drawn) becomes the
  /// current one, particle k in slot slot_[k].
  void adopt(int M);
  /// batch_end_ and slot_ from the options (constructor).
  void planBatches();

  const RobotModel& model_;
  const LinkSurfaces& surfaces_;
  CpfConfig cfg_;
  CpfUnitOptions opts_;
  int num_joints_ = 0;
  int num_particles_ = 0;
  bool active_ = false;
  int batch_ = 0;  ///< the sample's place in the iteration: its share is [batch_end_[batch_ - 1], batch_end_[batch_])
  int iteration_ = 0;
  unsigned candidates_ = 0;
  int reisolate_count_ = 0;
  bool resample_due_ = false;  ///< an iteration ended; its resampling comes with the next cycle
  int start_link_ = -1;        ///< the pseudoinversion point the filter started from
  std::int64_t start_utime_ = 0;
  Vec3 start_p_L_ = Vec3::Zero();

  ModelStructure structure_;
  EvidenceWindow window_;
  Surface surface_;
  ModeTracker modes_;
  Resampler resampler_;
  Particles particles_;               ///< capacity num_particles, fixed at construction
  Particles next_;                    ///< the next generation's placement, while resampling
  std::vector<int> batch_end_;        ///< per sample of an iteration, the end of its share of the particles
  std::vector<int> slot_;             ///< per particle of a drawn generation (in draw order), its slot
  std::vector<unsigned char> fresh_;  ///< per slot: drawn over the whole candidate surface this generation
  int injected_from_ = 0;             ///< the drawn generation's first such particle (draw order)
  int challenges_ = 0;                ///< challenges taken since the filter started
  MeanAnswer answer_;
  Sampler rng_;
};

}  // namespace contact
