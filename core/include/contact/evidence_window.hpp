#pragma once
/// \file evidence_window.hpp
/// The filter's evidence: residual snapshots over a window (eq. 10 summed
/// over time), kept as per-link sufficient statistics so a point's cost is
/// O(1) in the window length; the steadiness test that decides which samples
/// enter; and the constrained force fit behind every particle's likelihood.
///
/// What the window shares across its snapshots is the contact point and the
/// force's direction, in the base frame or in the link's (a hand that follows
/// a moving link); with force_scale each snapshot may carry its own
/// magnitude, its projection on the direction fitted at the filter's
/// reference point, so a force that grows and fades is still one contact.
/// With force_drift the force may change at a constant rate over the window
/// (f_i = f + (t_i - t) g: a hand that stays on a point while its push turns,
/// as a fingertip stuck by friction while the hand moves on).
/// The window keeps statistics for every model the options allow and uses
/// the one that explains it best at the reference.
/// With forgetting, snapshots that the reference no longer explains while
/// newer ones do (the point has moved) are dropped with all older ones.

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "contact/dynamics.hpp"

namespace contact {

/// The frame in which the window's snapshots share one force.
enum class ForceFrame { kBase = 0, kLink = 1, kAuto = 2 };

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
  // Beyond a fixed force at a fixed point (all off: the window of issue 2).
  bool force_scale = false;                    ///< per-snapshot magnitude, shared direction
  bool force_free = false;                     ///< per-snapshot force, shared point
  bool force_drift = false;                    ///< a force that changes at a constant rate, shared point
  int drift_min_joints = 4;                    ///< ... only on links at least this many joints see
  int drift_min_terms = 3;                     ///< ... and with this many terms in the window
  double drift_spread_ratio = 2.0;             ///< ... and a point at most this much less determined
  ForceFrame force_frame = ForceFrame::kBase;  ///< frame of the shared force
  bool forgetting = false;                     ///< drop snapshots the reference no longer explains
  double forget_threshold = 3.0;               ///< misfit per joint (chi-square / n) that marks a snapshot
  double forget_recent = 0.3;                  ///< s: the snapshots the old ones are compared with
  double forget_spread = 0.01;                 ///< m: ... if those alone pin the point down this well
  double lead_window = 0.0;                    ///< s: the live residual goes ahead by the residual's lag
                                               ///< along its slope over this much of the recent residuals
                                               ///< (liveForce; 0: none)
  bool rolling = false;                        ///< the point may roll: a fingertip that keeps its
                                               ///< orientation while the link turns under it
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
  void addScaled(const LinkStats& o, double w);  ///< every sum of o times w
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

/// Per-link statistics of one snapshot (stats has num_joints entries), for a
/// force f = scale R phi (R = I in the base frame, R_b in link b's frame).
void snapshotStats(const Snapshot& snap, int num_joints, LinkStats* stats, ForceFrame frame = ForceFrame::kBase,
                   double scale = 1.0);

/// The windowed cost's quadratic form in the force at point p_L:
/// H(f) = f^T A f - 2 c^T f + s.
void quadraticAt(const LinkStats& st, const Vec3& p_L, Mat3* A, Vec3* c, double* s);

/// quadraticAt's form as a polynomial in the point, for the particles' O(1)
/// evaluation: A(p)'s six distinct entries (00, 01, 02, 11, 12, 22), each a
/// combination of the monomials 1, p0, p1, p2, p0^2, p0 p1, p0 p2, p1^2,
/// p1 p2, p2^2 (the cross terms' T[a][b] + T[b][a] summed once), so A(p) is
/// exactly symmetric and costs 60 multiply-adds instead of 117.  Agrees with
/// quadraticAt to rounding (tests/core/test_evidence_window.cpp).
struct PointQuadratic {
  double a[10][6];  ///< [monomial][entry]
  Mat3 C;
  Vec3 c0;
  double s = 0.0;
  void set(const LinkStats& st);
  void at(const Vec3& p_L, Mat3* A, Vec3* c, double* s) const;
};

/// Minimum of f^T A f - 2 c^T f for a symmetric positive definite 3 x 3 A by
/// its adjugate, where A is well conditioned: det A > 1e-6 trace(A)^3, so
/// lambda_min / lambda_max > 1e-6 and no eigenvalue would be truncated.
/// False (f untouched) otherwise: the caller takes the eigen-decomposition.
bool solveSpd3(const Mat3& A, const Vec3& c, Vec3* f);

/// The statistics of the same terms with the point shifted by d: out's
/// form at p equals st's at p + d (quadraticAt), for every p.
void translateStats(const LinkStats& st, const Vec3& d, LinkStats* out);

/// That quadratic form, summed over terms (LinkStats) at one point.
struct Quadratic {
  Mat3 A = Mat3::Zero();
  Vec3 c = Vec3::Zero();
  double s = 0.0;
  void add(const LinkStats& st, const Vec3& p_L) { quadraticAt(st, p_L, &A, &c, &s); }
};

class EvidenceWindow {
 public:
  /// Allocates the ring; nothing afterwards.
  EvidenceWindow(int num_joints, const EvidenceOptions& opts);
  /// Empty the window and the steadiness history.
  void reset();
  /// The current sample: becomes the live sample, and a snapshot of the
  /// window when one is due and the residual is steady.
  /// lag: the residual's lag behind a ramp per joint (s; null: none), for
  /// the lead of liveForce.
  void push(const DynamicsWorkspace& ws, std::int64_t utime, const VecN& r, const VecN& sigma,
            const VecN* lag = nullptr);
  /// Windowed least-squares force (under the options' constraints) and its
  /// cost H (squared Mahalanobis mismatch summed over the window) for a point
  /// on a link.  loglik = -H / 2.
  double evaluate(int link, const Vec3& p_L, const Vec3& n_L, Vec3* f_B) const;
  /// The same for a given shared-force model: frame (kBase or kLink),
  /// magnitudes per snapshot or shared (as far as the options keep that model).
  double evaluateIn(ForceFrame frame, bool scaled, int link, const Vec3& p_L, const Vec3& n_L, Vec3* f_B) const;
  /// The filter's current estimate (link, point, normal, force at the live
  /// sample, base frame): the reference for the snapshots' magnitudes.
  /// Called when the filter starts (pseudoinversion point and force) and after
  /// every iteration (the published mode); with forgetting it drops the
  /// snapshots the reference no longer explains, and it picks the force
  /// model (frame in kAuto; shared or per-snapshot magnitude with
  /// force_scale) that explains the window best, a per-snapshot magnitude
  /// charged for its extra freedom.
  void setReference(int link, const Vec3& p_L, const Vec3& n_L, const Vec3& f_B, bool adapt);
  /// Per-snapshot magnitudes (measured against the reference) in use, with
  /// no drift and no force per snapshot: where scaleChallenge applies.
  bool scaledInUse() const { return scaled_ && !drift_ && !free_; }
  /// The cost with the magnitudes shared (the frame in use): free of the
  /// reference the per-snapshot magnitudes were measured against.
  double evaluateShared(int link, const Vec3& p_L, const Vec3& n_L, Vec3* f_B) const;
  /// The per-snapshot magnitudes' charge, as setReference's model choice has it.
  double scaleCharge() const;
  /// What a model that holds leaves of the cost on a link, at most: the
  /// window's residual components there (terms x the joints that see the
  /// link) plus three standard deviations of their chi-square.
  double fitBound(int link) const;
  /// The detector's isolated link now (the most distal joint that sees the
  /// force): a drift is only chosen once the residual itself has said, since
  /// the last reset, that at least drift_min_joints joints see the contact
  /// (the most distal isolation so far; no limit before the first call).
  void setIsolatedLink(int link) { isolated_link_ = std::max(isolated_link_, link); }
  /// Every snapshot's magnitude measured again against the current
  /// reference (its weighted least-squares magnitude along the reference's
  /// direction at the reference's point, as when it was taken): for a
  /// window whose magnitudes were measured against a reference the residual
  /// has since ruled out (a link beyond which a joint now sees the force), so
  /// that they are in one unit with the live sample's.  Nothing without
  /// per-snapshot magnitudes or a reference.
  void remeasure();
  /// The reference's link (-1: none yet).
  int referenceLink() const { return have_ref_ ? ref_link_ : -1; }
  /// The live sample's force magnitude along f_B's direction at p_L (weighted
  /// least squares over the joints): the window's direction with the live
  /// sample's magnitude.  Returns f_B unchanged unless per-snapshot
  /// magnitudes are in use.  With lead_window the magnitude is the lead
  /// residual's (leadResidual).
  Vec3 liveForce(int link, const Vec3& p_L, const Vec3& f_B) const;
  /// The live residual gone ahead by its lag: r + lag * slope, the slope a
  /// least-squares line through the residuals of the last lead_window (at
  /// least kLeadMin of them since reset; otherwise, or without lead, r).
  /// Made on first use after each push.
  const VecN& leadResidual() const;
  static constexpr int kLeadMin = 5;
  ForceFrame frame() const { return frame_; }      ///< the frame in use (kBase or kLink)
  bool scaled() const { return scaled_; }          ///< per-snapshot magnitudes in use
  bool perSnapshotForce() const { return free_; }  ///< a force per snapshot in use
  bool drifting() const { return drift_; }         ///< a force changing at a constant rate in use
  /// The rolling radius in use (m; 0: the point is fixed on the link) and its link (-1: none).
  double rollingRadius() const { return roll_link_ >= 0 ? roll_rho_ : 0.0; }
  int rollingLink() const { return roll_link_; }
  int forgotten() const { return forgotten_; }  ///< snapshots dropped by forgetting since reset
  /// Posterior RMS extent of a mode along the surface, from the curvature of
  /// the cost at p_L in the tangent plane (Laplace approximation), scaled by
  /// the reduced chi-square of the fit where it exceeds 1, capped at max_spread.
  double laplaceSpread(int link, const Vec3& p_L, const Vec3& n_L) const;

  bool windowed() const { return !window_.empty(); }
  int snapshots() const { return win_count_; }           ///< snapshots in the window
  bool liveInWindow() const { return live_in_window_; }  ///< the last push became a snapshot
  const EvidenceOptions& options() const { return opts_; }

 private:
  bool steady(std::int64_t utime, const VecN& r);
  /// RMS extent along the surface (tangent plane of n_L at p_L) of the
  /// posterior exp(-cost / 2), from cost's finite-difference curvature
  /// (Laplace approximation), capped at max_spread.
  /// With dof > 0 the covariance is scaled by the reduced chi-square
  /// max(1, cost(p_L) / dof): a cost the noise does not explain (a force the
  /// model does not describe) widens the extent, as in least squares.
  template <typename Cost>
  double curvatureSpread(const Cost& cost, const Vec3& p_L, const Vec3& n_L, double dof = 0.0) const {
    // loglik = -H / 2, so the posterior precision in the tangent plane is half
    // the Hessian of H; its inverse is the covariance.
    const double h = opts_.laplace_step;
    const Vec3 t1 = n_L.unitOrthogonal();
    const Vec3 t2 = n_L.cross(t1);
    auto H = [&](double a, double b) { return cost(Vec3(p_L + h * (a * t1 + b * t2))); };
    const double c0 = H(0, 0);
    const double h11 = (H(1, 0) - 2 * c0 + H(-1, 0)) / (h * h);
    const double h22 = (H(0, 1) - 2 * c0 + H(0, -1)) / (h * h);
    const double h12 = (H(1, 1) - H(1, -1) - H(-1, 1) + H(-1, -1)) / (4 * h * h);
    Eigen::Matrix2d P;
    P << 0.5 * h11, 0.5 * h12, 0.5 * h12, 0.5 * h22;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es;
    es.computeDirect(P);
    const double floor = 1.0 / (opts_.max_spread * opts_.max_spread);
    double var = 0.0;
    for (int k = 0; k < 2; ++k) var += 1.0 / std::max(es.eigenvalues()[k], floor);
    if (dof > 0.0) var *= std::max(1.0, c0 / dof);
    return std::min(std::sqrt(var), opts_.max_spread);
  }
  /// Magnitude of snapshot snap along the reference direction in a frame.
  double scaleOf(const Snapshot& snap, ForceFrame frame) const;
  void resum();
  /// Forgetting's test at p_L (r: the recent terms' quadratic form there,
  /// in slot sl): the newest snapshot that disagrees with them, which goes
  /// with everything older once they pin the point down (-1: none).
  int forgetFrom(int link, const Vec3& p_L, int sl, const Quadratic& r);
  /// Ring index of the i-th newest snapshot (0: the newest).
  int ring(int i) const {
    const int W = static_cast<int>(window_.size());
    return (win_head_ - 1 - i + 2 * W) % W;
  }
  /// Slot sl's statistics of the i-th newest snapshot for link b.
  /// On the rolling link: translated by the snapshot's roll (roll_stats_).
  const LinkStats& snapStats(int sl, int i, int b) const {
    if (b == roll_link_) return roll_stats_[sl][static_cast<std::size_t>(ring(i))];
    return snap_stats_[sl][static_cast<std::size_t>(ring(i)) * num_joints_ + b];
  }
  /// The same, never translated.
  const LinkStats& rawSnapStats(int sl, int i, int b) const {
    return snap_stats_[sl][static_cast<std::size_t>(ring(i)) * num_joints_ + b];
  }
  /// Where a link's window and live statistics are evaluated for the point
  /// p_L now: p_L itself, or on the rolling link p_L + rho Theta(now) x n (the
  /// snapshots' statistics hold -rho Theta_i x n, so snapshot i is evaluated
  /// at p_L + rho (Theta(now) - Theta_i) x n, where the point was then).
  Vec3 evalPoint(int link, const Vec3& p_L) const { return link == roll_link_ ? Vec3(p_L + roll_shift_) : p_L; }
  /// rho Theta x n for a turn Theta of the rolling link.
  Vec3 rollShift(const Vec3& theta) const { return roll_rho_ * theta.cross(roll_n_); }
  /// At least drift_min_joints joints see the link: where a drift or a
  /// rolling radius may be chosen.
  bool manyJointsSee(int link) const { return link + 1 >= opts_.drift_min_joints; }
  /// The terms of the window's cost: its snapshots, and the live sample
  /// unless it is the newest of them.
  int windowTerms() const { return win_count_ + (live_in_window_ ? 0 : 1); }
  /// The rolling radius for the reference (link, p_L, n_L): the candidates'
  /// windowed costs at the point, a radius charged for its freedom; rebuilds
  /// the rolling statistics when it changes.
  void chooseRolling(int link, const Vec3& p_L, const Vec3& n_L);
  /// Makes roll_stats_ (and the sums) for roll_link_, roll_rho_ and roll_n_.
  void rebuildRolling();
  /// The force models the window keeps statistics for: frames (base, link)
  /// x magnitudes (shared, per snapshot), as far as the options allow.
  int numFrames() const { return opts_.force_frame == ForceFrame::kAuto ? 2 : 1; }
  int numScales() const { return opts_.force_scale ? 2 : 1; }
  int numSlots() const { return numFrames() * numScales(); }
  int slot(ForceFrame f, bool scaled) const {
    const int fi = opts_.force_frame == ForceFrame::kAuto && f == ForceFrame::kLink ? 1 : 0;
    return fi * numScales() + (scaled && opts_.force_scale ? 1 : 0);
  }
  ForceFrame slotFrame(int sl) const {
    return opts_.force_frame == ForceFrame::kAuto ? static_cast<ForceFrame>(sl / numScales()) : opts_.force_frame;
  }
  bool slotScaled(int sl) const { return opts_.force_scale && sl % numScales() == 1; }
  /// The unscaled slot the drifting force of frame index fi reads.
  int driftSlot(int fi) const { return slot(fi == 0 ? slotFrame(0) : ForceFrame::kLink, false); }
  int active() const { return free_ ? kFree : slot(frame_, scaled_ && !drift_); }
  /// The drifting force's cost in (unscaled) slot sl: f_i = f + (t_i - t) g
  /// at the point, g eliminated; *f_B the live sample's force f.
  double evaluateDrift(int sl, int link, const Vec3& p_L, const Vec3& n_L, Vec3* f_B) const;
  /// The per-snapshot force's cost: the point shared, a force per snapshot.
  double evaluateFree(int link, const Vec3& p_L, const Vec3& n_L, Vec3* f_B) const;
  /// The constrained force fit of H(f) = f^T (A + prior I) f - 2 c^T f + s.
  double fit(const Mat3& A, const Vec3& c, double s, const Vec3& n, double prior, Vec3* f) const;
  /// The live sample's statistics of one link in slot sl (its magnitude
  /// from the reference), made on first read after push or a change of the
  /// slot's magnitude: a cycle makes only the links it reads (its particles'
  /// in the model in use, the reference's in the models compared).
  const LinkStats& liveTerm(int sl, int link) const;
  /// The same, never translated (liveTerm on the rolling link translates it).
  const LinkStats& rawLiveTerm(int sl, int link) const;
  /// Windowed cost and force (N, base frame, live sample) in slot sl.
  double evaluateSlot(int sl, int link, const Vec3& p_L, const Vec3& n_L, Vec3* f_B) const;
  /// evaluateSlot's constrained fit of the form (A, c, s) at the point.
  double fitSlot(int sl, int link, const Vec3& n_L, const Mat3& A, const Vec3& c, double s, Vec3* f_B) const;
  /// Slot sl's window and live terms of one link as one polynomial in the
  /// point (evaluate's fast path), made on first use after the statistics
  /// change (stats_gen_).
  const PointQuadratic& pointQuadratic(int sl, int link) const;
  /// Slot sl's sum over the window for link b, made on first use after a
  /// resum: the sum resum defined, in the same order (newest first).
  const LinkStats& windowStats(int sl, int b) const;
  /// The same for the drifting force's time-weighted sums (drift1_, drift2_).
  void makeDriftStats(int sl, int b) const;

  EvidenceOptions opts_;
  int num_joints_ = 0;
  std::vector<std::int64_t> window_;  ///< snapshot times, a ring (their evidence lives in snap_stats_)
  int win_count_ = 0;
  int win_head_ = 0;
  Snapshot live_;
  std::int64_t snapshot_period_us_ = 0;
  static constexpr int kSlots = 4;
  static constexpr int kFree = kSlots;         ///< the per-snapshot force's evaluation "slot"
  static constexpr int kFreeStats = 0;         ///< ... which reads the unscaled statistics
  static constexpr int kDrift = kSlots + 1;    ///< the drifting force's "slots", one per frame
  std::vector<LinkStats> snap_stats_[kSlots];  ///< per model slot, snapshot and link, W x n
  /// Per model slot, the sum over the window, per link: made where first
  /// read after a resum (windowStats), as liveTerm makes the live terms, so
  /// a new snapshot costs the sums that are used, not all of them.
  mutable std::vector<LinkStats> window_stats_[kSlots];
  mutable std::vector<LinkStats> live_stats_[kSlots];  ///< per model slot, the live sample, per link (liveTerm)
  mutable std::vector<LinkStats> drift1_[kSlots];      ///< unscaled slots: sum of (t_i - epoch) x stats, per link
  mutable std::vector<LinkStats> drift2_[kSlots];      ///< ... of (t_i - epoch)^2 x stats (A terms used)
  mutable unsigned window_made_[kSlots] = {};          ///< bit b: window_stats_[sl][b] is the current window's
  mutable unsigned drift_made_[kSlots] = {};           ///< bit b: drift1_ and drift2_[sl][b] are too
  std::int64_t drift_epoch_ = 0;                       ///< us: the newest snapshot's time at the last resum
  double live_scale_[kSlots] = {1.0, 1.0, 1.0, 1.0};   ///< the live sample's magnitude per slot
  mutable unsigned live_links_[kSlots] = {};           ///< bit b: live_stats_[sl][b] made from live_ at live_scale_[sl]
  std::vector<double> misfit_;                         ///< scratch, W
  ForceFrame frame_ = ForceFrame::kBase;               ///< the frame evaluate() uses
  bool scaled_ = false;                                ///< evaluate() uses per-snapshot magnitudes
  bool free_ = false;                                  ///< evaluate() uses a force per snapshot
  bool drift_ = false;                                 ///< evaluate() uses a force changing at a constant rate
  std::vector<Mat3> snap_R_;                           ///< per snapshot and link, W x n: link orientations
  // Rolling: Theta_b, the integral of link b's angular velocity (its own
  // frame) since the window started; the contact of a fingertip that keeps
  // its orientation moves on the link by -rho dTheta x n (no slip).
  Vec3 theta_[kMaxJoints];
  Mat3 prev_R_[kMaxJoints];
  bool have_prev_R_ = false;
  std::vector<Vec3> snap_theta_;               ///< per snapshot and link, W x n: Theta then
  int isolated_link_ = -1;                     ///< the most distal isolation since the reset (-1: none given)
  int roll_link_ = -1;                         ///< the link whose point rolls (-1: none)
  double roll_rho_ = 0.0;                      ///< m
  Vec3 roll_n_ = Vec3::UnitZ();                ///< the normal (link frame) the roll is about
  Vec3 roll_shift_ = Vec3::Zero();             ///< rho Theta(now) x n
  std::vector<LinkStats> roll_stats_[kSlots];  ///< per slot, W: roll_link_'s snapshots, translated
  mutable LinkStats roll_live_[kSlots];        ///< the live term, translated by -roll_shift_
  mutable unsigned roll_live_made_ = 0;        ///< bit sl: roll_live_[sl] is current
  int roll_choice_link_ = -1;                  ///< the window chooseRolling last saw: link, ...
  std::int64_t roll_choice_newest_ = 0;        ///< ... newest snapshot's time ...
  int roll_choice_count_ = 0;                  ///< ... and snapshot count
  bool have_ref_ = false;
  int ref_link_ = 0;
  Vec3 ref_p_L_ = Vec3::Zero();
  Vec3 ref_u_B_ = Vec3::Zero();  ///< reference direction at the live sample, base frame
  Vec3 ref_u_L_ = Vec3::Zero();  ///< the same in the reference link's frame
  int forgotten_ = 0;
  bool live_in_window_ = false;         ///< the live sample is the newest snapshot
  static constexpr int kHistory = 128;  ///< recent residuals, for the steadiness test
  VecN history_r_[kHistory];
  std::int64_t history_t_[kHistory] = {};
  int history_head_ = 0;
  int history_count_ = 0;
  mutable VecN lead_r_;             ///< leadResidual(), ...
  mutable bool lead_made_ = false;  ///< ... made since the last push
  bool have_lag_ = false;           ///< the last push gave a lag (and lead_window > 0)
  VecN lag_;                        ///< ... that lag, s

  // evaluate()'s cache: one polynomial per model slot and link, and the
  // stats_gen_ it was made at (0: never); stats_gen_ is bumped whenever the
  // window's or the live sample's statistics change.
  std::uint64_t stats_gen_ = 1;
  mutable std::vector<PointQuadratic> point_q_[kSlots];
  mutable std::vector<std::uint64_t> point_q_gen_[kSlots];
};

}  // namespace contact
