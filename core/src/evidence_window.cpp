#include "contact/evidence_window.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace contact {
namespace {

/// Minimum of f^T A f - 2 c^T f (A symmetric PSD) by a truncated
/// eigen-decomposition: the minimum-norm solution when A is singular.
Vec3 solvePsd(const Mat3& A, const Vec3& c) {
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  es.computeDirect(A);
  const Vec3 lam = es.eigenvalues();
  const double tol = 1e-9 * std::max(lam.maxCoeff(), 1e-300);
  const Vec3 y = es.eigenvectors().transpose() * c;
  Vec3 z = Vec3::Zero();
  for (int k = 0; k < 3; ++k)
    if (lam[k] > tol) z[k] = y[k] / lam[k];
  return es.eigenvectors() * z;
}

/// Same on the plane f . n = 0 (n unit).
Vec3 solveOnPlane(const Mat3& A, const Vec3& c, const Vec3& n) {
  Vec3 t1 = n.unitOrthogonal();
  Vec3 t2 = n.cross(t1);
  Eigen::Matrix<double, 3, 2> T;
  T << t1, t2;
  const Eigen::Matrix2d A2 = T.transpose() * A * T;
  const Eigen::Vector2d c2 = T.transpose() * c;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es;
  es.computeDirect(A2);
  const Eigen::Vector2d lam = es.eigenvalues();
  const double tol = 1e-9 * std::max(lam.maxCoeff(), 1e-300);
  const Eigen::Vector2d y = es.eigenvectors().transpose() * c2;
  Eigen::Vector2d z = Eigen::Vector2d::Zero();
  for (int k = 0; k < 2; ++k)
    if (lam[k] > tol) z[k] = y[k] / lam[k];
  return T * (es.eigenvectors() * z);
}

/// Projection onto the friction cone about -n: |f_t| <= mu f_n, f_n = -f . n.
Vec3 projectCone(const Vec3& f, const Vec3& n, double mu) {
  const double s = -f.dot(n);
  const Vec3 t = f + s * n;  // tangential part
  const double tau = t.norm();
  if (tau <= mu * s) return f;
  if (mu * tau <= -s) return Vec3::Zero();
  const double s2 = (s + mu * tau) / (1.0 + mu * mu);
  return -s2 * n + (tau > 0.0 ? Vec3(t * (mu * s2 / tau)) : Vec3::Zero());
}

/// Below this weighted sum of squares the joints do not see a force
/// direction (magnitudeAlong; remeasure's form at the reference).
constexpr double kMinSeen = 1e-12;
/// A snapshot's magnitude floor: a sample that points against the
/// reference barely constrains the direction, and its misfit shows.
constexpr double kMinScale = 1e-3;

/// Weighted least-squares magnitude m of residual r, at a snapshot's pose
/// and weights, for a force m u (u unit, base frame) at p_L on link b: false
/// where the joints do not see that force.
bool magnitudeAlong(const Snapshot& snap, const VecN& r, int b, const Vec3& p_L, const Vec3& u, double* m) {
  const Vec3 p_B = snap.R[b] * p_L + snap.o[b];
  double num = 0.0, den = 0.0;
  for (int j = 0; j <= b; ++j) {
    const double a = snap.inv_sigma[j] * snap.z[j].cross(p_B - snap.o[j]).dot(u);
    num += a * r[j] * snap.inv_sigma[j];
    den += a * a;
  }
  if (den <= kMinSeen) return false;
  *m = num / den;
  return true;
}

/// The same for the snapshot's own residual.
bool magnitudeAlong(const Snapshot& snap, int b, const Vec3& p_L, const Vec3& u, double* m) {
  return magnitudeAlong(snap, snap.r, b, p_L, u, m);
}

}  // namespace

void LinkStats::setZero() {
  for (auto& row : T)
    for (Mat3& m : row) m.setZero();
  for (Mat3& m : U) m.setZero();
  V.setZero();
  C.setZero();
  c0.setZero();
  s = 0.0;
}

void LinkStats::add(const LinkStats& o) {
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) T[a][b] += o.T[a][b];
  for (int a = 0; a < 3; ++a) U[a] += o.U[a];
  V += o.V;
  C += o.C;
  c0 += o.c0;
  s += o.s;
}

void LinkStats::addScaled(const LinkStats& o, double w) {
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) T[a][b] += w * o.T[a][b];
  for (int a = 0; a < 3; ++a) U[a] += w * o.U[a];
  V += w * o.V;
  C += w * o.C;
  c0 += w * o.c0;
  s += w * o.s;
}

namespace {
/// S(u) M: column k is u x M.col(k).
inline Mat3 crossCols(const Vec3& u, const Mat3& M) {
  Mat3 out;
  for (int k = 0; k < 3; ++k) out.col(k) = u.cross(M.col(k));
  return out;
}

// Joint j's scaled Jacobian row for a point p on link b:
//   a = s_j z_j x (R_b p + o_b - o_j) = B p + d,  B = s_j S(z_j) R_b,  d = s_j z_j x (o_b - o_j).
// For a force f = scale R phi the row on phi is scale R^T a.  With w_j =
// scale s_j z_j, q_j = o_j x w_j and u_a = R_b e_a, B's column a is
// -S(u_a) w_j and d = -S(o_b) w_j + q_j, so the sums over j <= b are those
// of prefix sums over the joints: W = sum w w^T, N = sum w q^T, P = sum q q^T,
// Y = sum y w, Q = sum y q (y_j = r_j s_j):
//   T[a][c] = S(u_a) W S(u_c)^T,  U[a] = X_a + X_a^T, X_a = S(u_a) K, K = W S(o_b)^T - N,
//   V = S(o_b) K - (S(o_b) N)^T + P,  C e_a = Y x u_a,  c0 = Y x o_b + Q.
// In the link frame every vector is R_b^T of its base one (u_a = e_a).
// tests/core/test_evidence_window.cpp checks it against the sums over j.

/// The prefix sums over joints 0..b of one snapshot.
struct JointSums {
  Mat3 W = Mat3::Zero(), N = Mat3::Zero(), P = Mat3::Zero();
  Vec3 Y = Vec3::Zero(), Q = Vec3::Zero();
  /// Joint j joins the sums.
  void add(const Snapshot& snap, int j, double scale) {
    const Vec3 w = (scale * snap.inv_sigma[j]) * snap.z[j];
    const Vec3 q = snap.o[j].cross(w);
    const double y = snap.r[j] * snap.inv_sigma[j];
    W.noalias() += w * w.transpose();
    N.noalias() += w * q.transpose();
    P.noalias() += q * q.transpose();
    Y += y * w;
    Q += y * q;
  }
};

/// The residual's weighted sum of squares, every link's s.
double residualSquares(const Snapshot& snap, int num_joints) {
  double s = 0.0;
  for (int j = 0; j < num_joints; ++j) s += (snap.r[j] * snap.inv_sigma[j]) * (snap.r[j] * snap.inv_sigma[j]);
  return s;
}

/// Link b's statistics from the sums over joints 0..b (s: residualSquares).
void linkFromSums(const Snapshot& snap, int b, const JointSums& js, double s, ForceFrame frame, LinkStats& st) {
  const Mat3& R = snap.R[b];
  const bool link = frame == ForceFrame::kLink;
  Mat3 Wf = js.W, Nf = js.N, Pf = js.P;
  if (link) {  // rotated, and the symmetric ones kept exactly symmetric
    Wf = R.transpose() * js.W * R;
    Wf = 0.5 * (Wf + Wf.transpose()).eval();
    Nf = R.transpose() * js.N * R;
    Pf = R.transpose() * js.P * R;
    Pf = 0.5 * (Pf + Pf.transpose()).eval();
  }
  const Vec3 Yf = link ? Vec3(R.transpose() * js.Y) : js.Y;
  const Vec3 Qf = link ? Vec3(R.transpose() * js.Q) : js.Q;
  const Vec3 ob = link ? Vec3(R.transpose() * snap.o[b]) : snap.o[b];
  const Mat3 u = link ? Mat3(Mat3::Identity()) : R;  // u_a as columns
  st.s = s;
  Mat3 SW[3];  // S(u_a) W
  for (int a = 0; a < 3; ++a) SW[a] = crossCols(u.col(a), Wf);
  for (int a = 0; a < 3; ++a)
    for (int c = a; c < 3; ++c) {
      st.T[a][c] = crossCols(u.col(c), SW[a].transpose()).transpose();  // S(u_a) W S(u_c)^T
      if (c != a)
        st.T[c][a] = st.T[a][c].transpose();
      else
        st.T[a][a] = 0.5 * (st.T[a][a] + st.T[a][a].transpose()).eval();
    }
  const Mat3 K = crossCols(ob, Wf).transpose() - Nf;  // W S(o_b)^T - N (W symmetric)
  for (int a = 0; a < 3; ++a) {
    const Mat3 X = crossCols(u.col(a), K);
    st.U[a] = X + X.transpose();
    st.C.col(a) = Yf.cross(u.col(a));
  }
  st.V = crossCols(ob, K) - crossCols(ob, Nf).transpose() + Pf;
  st.V = 0.5 * (st.V + st.V.transpose()).eval();
  st.c0 = Yf.cross(ob) + Qf;
}

/// Link b's statistics of a snapshot alone (s: residualSquares): the same
/// sums, in the same order, as snapshotStats makes them.
void linkStats(const Snapshot& snap, int b, double s, ForceFrame frame, double scale, LinkStats& st) {
  JointSums js;
  for (int j = 0; j <= b; ++j) js.add(snap, j, scale);
  linkFromSums(snap, b, js, s, frame, st);
}

}  // namespace

void snapshotStats(const Snapshot& snap, int num_joints, LinkStats* stats, ForceFrame frame, double scale) {
  const double s = residualSquares(snap, num_joints);
  JointSums js;
  for (int b = 0; b < num_joints; ++b) {
    js.add(snap, b, scale);
    linkFromSums(snap, b, js, s, frame, stats[b]);
  }
}

void quadraticAt(const LinkStats& st, const Vec3& p_L, Mat3* A, Vec3* c, double* s) {
  *A += st.V;
  *c += st.C * p_L + st.c0;
  *s += st.s;
  for (int a = 0; a < 3; ++a) {
    *A += p_L[a] * st.U[a];
    for (int b = 0; b < 3; ++b) *A += (p_L[a] * p_L[b]) * st.T[a][b];
  }
}

void translateStats(const LinkStats& st, const Vec3& d, LinkStats* out) {
  // A(q + d) = V + sum_a (q + d)_a U_a + sum_ab (q + d)_a (q + d)_b T_ab:
  // V' = A(d), U'_a = U_a + sum_b d_b (T_ab + T_ba), T' = T; c(q + d) = C q + (c0 + C d).
  LinkStats& o = *out;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) o.T[a][b] = st.T[a][b];
  o.V = st.V;
  for (int a = 0; a < 3; ++a) {
    o.V += d[a] * st.U[a];
    o.U[a] = st.U[a];
    for (int b = 0; b < 3; ++b) {
      o.V += (d[a] * d[b]) * st.T[a][b];
      o.U[a] += d[b] * (st.T[a][b] + st.T[b][a]);
    }
  }
  o.V = 0.5 * (o.V + o.V.transpose()).eval();
  o.C = st.C;
  o.c0 = st.c0 + st.C * d;
  o.s = st.s;
}

void PointQuadratic::set(const LinkStats& st) {
  static constexpr int kRow[6] = {0, 0, 0, 1, 1, 2};
  static constexpr int kCol[6] = {0, 1, 2, 1, 2, 2};
  for (int e = 0; e < 6; ++e) {
    const int i = kRow[e], j = kCol[e];
    a[0][e] = st.V(i, j);
    for (int k = 0; k < 3; ++k) a[1 + k][e] = st.U[k](i, j);
    a[4][e] = st.T[0][0](i, j);
    a[5][e] = st.T[0][1](i, j) + st.T[1][0](i, j);
    a[6][e] = st.T[0][2](i, j) + st.T[2][0](i, j);
    a[7][e] = st.T[1][1](i, j);
    a[8][e] = st.T[1][2](i, j) + st.T[2][1](i, j);
    a[9][e] = st.T[2][2](i, j);
  }
  C = st.C;
  c0 = st.c0;
  s = st.s;
}

void PointQuadratic::at(const Vec3& p_L, Mat3* A, Vec3* c, double* s_out) const {
  const double x = p_L[0], y = p_L[1], z = p_L[2];
  const double m[10] = {1.0, x, y, z, x * x, x * y, x * z, y * y, y * z, z * z};
  double e[6];
#if defined(__SSE2__)
  // Two entries to a register: per entry the same products, added in the
  // same order, as the loop below (the compiler's own code for it copies a
  // to the stack first, at about twice the instructions).
  __m128d e01 = _mm_loadu_pd(&a[0][0]), e23 = _mm_loadu_pd(&a[0][2]), e45 = _mm_loadu_pd(&a[0][4]);
  for (int q = 1; q < 10; ++q) {
    const __m128d mq = _mm_set1_pd(m[q]);
    e01 = _mm_add_pd(e01, _mm_mul_pd(_mm_loadu_pd(&a[q][0]), mq));
    e23 = _mm_add_pd(e23, _mm_mul_pd(_mm_loadu_pd(&a[q][2]), mq));
    e45 = _mm_add_pd(e45, _mm_mul_pd(_mm_loadu_pd(&a[q][4]), mq));
  }
  _mm_storeu_pd(&e[0], e01);
  _mm_storeu_pd(&e[2], e23);
  _mm_storeu_pd(&e[4], e45);
#else
  for (int k = 0; k < 6; ++k) e[k] = a[0][k];
  for (int q = 1; q < 10; ++q)
    for (int k = 0; k < 6; ++k) e[k] += a[q][k] * m[q];
#endif
  *A << e[0], e[1], e[2], e[1], e[3], e[4], e[2], e[4], e[5];
  *c = C * p_L + c0;
  *s_out = s;
}

bool solveSpd3(const Mat3& A, const Vec3& c, Vec3* f) {
  // The lower triangle, as the eigen-decomposition reads it.
  const double a = A(0, 0), b = A(1, 0), d = A(2, 0), e = A(1, 1), g = A(2, 1), h = A(2, 2);
  const double tr = a + e + h;
  const double k00 = e * h - g * g, k01 = d * g - b * h, k02 = b * g - e * d;
  const double det = a * k00 + b * k01 + d * k02;
  // lambda_min >= det / lambda_max^2 and lambda_max <= trace: the ratio
  // exceeds det / trace^3, far above the decomposition's 1e-9 cut (the
  // determinant's rounding, about 1e-16 trace^3, does not reach the test).
  if (!(tr > 0.0) || !(det > 1e-6 * tr * tr * tr)) return false;
  const double k11 = a * h - d * d, k12 = b * d - a * g, k22 = a * e - b * b;
  const double inv = 1.0 / det;
  *f = Vec3((k00 * c[0] + k01 * c[1] + k02 * c[2]) * inv, (k01 * c[0] + k11 * c[1] + k12 * c[2]) * inv,
            (k02 * c[0] + k12 * c[1] + k22 * c[2]) * inv);
  return true;
}

EvidenceWindow::EvidenceWindow(int num_joints, const EvidenceOptions& opts) : opts_(opts), num_joints_(num_joints) {
  const int W = opts_.window > 0.0 ? std::max(1, opts_.window_samples) : 0;
  window_.assign(W, 0);
  live_.r.setZero(num_joints_);
  live_.inv_sigma.setZero(num_joints_);
  lead_r_.setZero(num_joints_);
  lag_.setZero(num_joints_);
  snapshot_period_us_ = W > 0 ? static_cast<std::int64_t>(1e6 * opts_.window / W) : 0;
  for (int sl = 0; sl < numSlots(); ++sl) {
    snap_stats_[sl].resize(static_cast<std::size_t>(W) * num_joints_);
    window_stats_[sl].resize(num_joints_);
    live_stats_[sl].resize(num_joints_);
    if (opts_.force_drift && !slotScaled(sl)) {
      drift1_[sl].resize(num_joints_);
      drift2_[sl].resize(num_joints_);
    }
    for (LinkStats& b : snap_stats_[sl]) b.setZero();
    for (LinkStats& b : live_stats_[sl]) b.setZero();
    point_q_[sl].resize(num_joints_);
    point_q_gen_[sl].assign(num_joints_, 0);
  }
  misfit_.assign(W, 0.0);
  snap_R_.assign(static_cast<std::size_t>(W) * num_joints_, Mat3::Identity());
  snap_theta_.assign(static_cast<std::size_t>(W) * num_joints_, Vec3::Zero());
  for (int sl = 0; sl < numSlots(); ++sl) roll_stats_[sl].resize(W);
  reset();
}

void EvidenceWindow::reset() {
  history_count_ = 0;
  history_head_ = 0;
  lead_made_ = false;
  have_lag_ = false;
  win_count_ = 0;
  win_head_ = 0;
  have_ref_ = false;
  frame_ = opts_.force_frame == ForceFrame::kLink ? ForceFrame::kLink : ForceFrame::kBase;
  scaled_ = false;
  free_ = false;
  drift_ = false;
  for (double& s : live_scale_) s = 1.0;
  for (unsigned& m : live_links_) m = 0;
  forgotten_ = 0;
  for (Vec3& t : theta_) t.setZero();
  have_prev_R_ = false;
  roll_link_ = -1;
  roll_rho_ = 0.0;
  roll_shift_.setZero();
  roll_live_made_ = 0;
  roll_choice_link_ = -1;
  isolated_link_ = -1;
  // The sums are made where read, of the now empty window: zero.
  for (int sl = 0; sl < numSlots(); ++sl) window_made_[sl] = drift_made_[sl] = 0;
  ++stats_gen_;
}

bool EvidenceWindow::steady(std::int64_t utime, const VecN& r) {
  // Compare with the newest stored residual at least steady_interval old;
  // with force_scale only the residual's direction must hold still.
  history_r_[history_head_] = r;
  history_t_[history_head_] = utime;
  history_head_ = (history_head_ + 1) % kHistory;
  history_count_ = std::min(history_count_ + 1, kHistory);
  const std::int64_t interval_us = static_cast<std::int64_t>(1e6 * opts_.steady_interval);
  for (int k = 1; k < history_count_; ++k) {
    const int idx = (history_head_ - 1 - k + kHistory) % kHistory;
    if (utime - history_t_[idx] >= interval_us) {
      if (!opts_.force_scale) return (r - history_r_[idx]).norm() <= opts_.steady_tolerance * r.norm();
      const double a = r.norm(), b = history_r_[idx].norm();
      if (a <= 0.0 || b <= 0.0) return false;
      return (r / a - history_r_[idx] / b).norm() <= opts_.steady_tolerance;
    }
  }
  return false;
}

const VecN& EvidenceWindow::leadResidual() const {
  if (lead_made_) return lead_r_;
  lead_made_ = true;
  lead_r_ = live_.r;
  if (!have_lag_) return lead_r_;
  // A least-squares line through the residuals of the last lead_window,
  // newest (the live one) first, in one pass: with x = t - now (s),
  // slope = (k sum x r - sum x sum r) / (k sum x^2 - (sum x)^2).  The two
  // products cancel to within the rounding of k^2 |x| |r| (|x| < 0.13 s):
  // about 1e-13 N m / s of slope for 10 N m of residual.
  const std::int64_t now = live_.utime;
  const std::int64_t span_us = static_cast<std::int64_t>(1e6 * opts_.lead_window);
  const int n = num_joints_;
  double sx = 0.0, sxx = 0.0, sr[kMaxJoints] = {}, sxr[kMaxJoints] = {};
  int count = 0;
  for (int idx = history_head_ - 1; count < history_count_; ++count, --idx) {
    if (idx < 0) idx += kHistory;
    const std::int64_t dt_us = history_t_[idx] - now;
    if (-dt_us > span_us) break;
    const double x = 1e-6 * static_cast<double>(dt_us);
    const double* r = history_r_[idx].data();
    sx += x;
    sxx += x * x;
    for (int j = 0; j < n; ++j) {
      sr[j] += r[j];
      sxr[j] += x * r[j];
    }
  }
  const double den = count * sxx - sx * sx;
  if (count < kLeadMin || !(den > 0.0)) return lead_r_;
  for (int j = 0; j < n; ++j) lead_r_[j] += lag_[j] * (count * sxr[j] - sx * sr[j]) / den;
  return lead_r_;
}

double EvidenceWindow::scaleOf(const Snapshot& snap, ForceFrame frame) const {
  if (!opts_.force_scale || !have_ref_) return 1.0;
  // Weighted least-squares magnitude of the snapshot's residual along the
  // reference force direction at the reference point.
  const int b = ref_link_;
  const Vec3 u = frame == ForceFrame::kLink ? Vec3(snap.R[b] * ref_u_L_) : ref_u_B_;
  double m = 0.0;
  return magnitudeAlong(snap, b, ref_p_L_, u, &m) ? m : 0.0;
}

void EvidenceWindow::resum() {
  // Re-sum rather than add and subtract, so no rounding drifts in.  The sums
  // are made where they are read (windowStats, makeDriftStats), from the
  // snapshots as they stand now: every change to them (a snapshot in or
  // out, forgetting, re-measuring, a new rolling link) ends in a resum.
  for (int sl = 0; sl < numSlots(); ++sl) window_made_[sl] = drift_made_[sl] = 0;
  // The drifting force's time-weighted sums are about the newest snapshot
  // (read only where a slot has them: makeDriftStats, evaluateDrift).
  drift_epoch_ = win_count_ > 0 ? window_[ring(0)] : 0;
  ++stats_gen_;
}

const LinkStats& EvidenceWindow::windowStats(int sl, int b) const {
  LinkStats& sum = window_stats_[sl][static_cast<std::size_t>(b)];
  if (!((window_made_[sl] >> b) & 1u)) {
    sum.setZero();
    for (int i = 0; i < win_count_; ++i) sum.add(snapStats(sl, i, b));
    window_made_[sl] |= 1u << b;
  }
  return sum;
}

void EvidenceWindow::makeDriftStats(int sl, int b) const {
  if ((drift_made_[sl] >> b) & 1u) return;
  LinkStats& d1 = drift1_[sl][static_cast<std::size_t>(b)];
  LinkStats& d2 = drift2_[sl][static_cast<std::size_t>(b)];
  d1.setZero();
  d2.setZero();
  for (int i = 0; i < win_count_; ++i) {
    const double tau = 1e-6 * static_cast<double>(window_[ring(i)] - drift_epoch_);
    d1.addScaled(snapStats(sl, i, b), tau);
    d2.addScaled(snapStats(sl, i, b), tau * tau);
  }
  drift_made_[sl] |= 1u << b;
}

void EvidenceWindow::push(const DynamicsWorkspace& ws, std::int64_t utime, const VecN& r, const VecN& sigma,
                          const VecN* lag) {
  live_.utime = utime;
  for (unsigned& m : live_links_) m = 0;  // every live term is made again, on first use (liveTerm)
  for (int b = 0; b < num_joints_; ++b) {
    live_.R[b] = ws.T_B_L[b].R;
    live_.o[b] = ws.T_B_L[b].p;
    live_.z[b] = ws.z_B[b];
  }
  // Theta: each link's turn since the last sample, in its own frame (only
  // on the links a radius may be chosen for: chooseRolling).
  for (int b = 0; b < num_joints_; ++b) {
    if (!opts_.rolling || !manyJointsSee(b)) continue;
    if (have_prev_R_) {
      const Eigen::AngleAxisd aa(Mat3(prev_R_[b].transpose() * live_.R[b]));
      theta_[b] += aa.angle() * aa.axis();
    }
    prev_R_[b] = live_.R[b];
  }
  have_prev_R_ = true;
  if (roll_link_ >= 0) roll_shift_ = rollShift(theta_[roll_link_]);
  roll_live_made_ = 0;
  live_.r = r;
  for (int j = 0; j < num_joints_; ++j) {
    const double s = std::hypot(sigma[j], opts_.model_error);
    live_.inv_sigma[j] = 1.0 / (opts_.meas_scale * std::max(s, 1e-6));
  }
  // Each model's magnitude of the live sample, floored (kMinScale).
  for (int sl = 0; sl < numSlots(); ++sl)
    live_scale_[sl] = slotScaled(sl) ? std::max(scaleOf(live_, slotFrame(sl)), kMinScale) : 1.0;
  live_in_window_ = false;
  const bool is_steady = steady(utime, r);
  // The lead is made on first use (leadResidual).
  lead_made_ = false;
  have_lag_ = lag != nullptr && opts_.lead_window > 0.0;
  if (have_lag_) lag_ = *lag;
  if (!window_.empty()) {
    const int W = static_cast<int>(window_.size());
    // Snapshots older than the window leave it, even while none is added.
    const std::int64_t span_us = static_cast<std::int64_t>(1e6 * opts_.window);
    bool changed = false;
    while (win_count_ > 0 && utime - window_[(win_head_ - win_count_ + W) % W] > span_us) {
      --win_count_;
      changed = true;
    }
    const int newest = (win_head_ + W - 1) % W;
    const bool due = win_count_ == 0 || utime - window_[newest] >= snapshot_period_us_;
    if (due && is_steady) {
      window_[win_head_] = live_.utime;
      for (int b = 0; b < num_joints_; ++b) {
        snap_R_[static_cast<std::size_t>(win_head_) * num_joints_ + b] = live_.R[b];
        snap_theta_[static_cast<std::size_t>(win_head_) * num_joints_ + b] = theta_[b];
      }
      for (int sl = 0; sl < numSlots(); ++sl) {
        LinkStats* st = &snap_stats_[sl][static_cast<std::size_t>(win_head_) * num_joints_];
        snapshotStats(live_, num_joints_, st, slotFrame(sl), live_scale_[sl]);
        if (roll_link_ >= 0)
          translateStats(st[roll_link_], -rollShift(theta_[roll_link_]), &roll_stats_[sl][win_head_]);
      }
      win_head_ = (win_head_ + 1) % W;
      win_count_ = std::min(win_count_ + 1, W);
      live_in_window_ = true;
      changed = true;
    }
    if (changed) resum();
  }
  // The live sample's statistics are made per model and link where they are
  // first read (liveTerm): the particles' links of the model in use, the
  // reference's link of the models compared.
  ++stats_gen_;  // live_in_window_ decides which terms the polynomials hold
}

const LinkStats& EvidenceWindow::liveTerm(int sl, int link) const {
  if (link != roll_link_) return rawLiveTerm(sl, link);
  if (sl == kFree) sl = kFreeStats;
  if (!((roll_live_made_ >> sl) & 1u)) {
    translateStats(rawLiveTerm(sl, link), -roll_shift_, &roll_live_[sl]);
    roll_live_made_ |= 1u << sl;
  }
  return roll_live_[sl];
}

const LinkStats& EvidenceWindow::rawLiveTerm(int sl, int link) const {
  if (sl == kFree) sl = kFreeStats;
  LinkStats& st = live_stats_[sl][static_cast<std::size_t>(link)];
  if (!((live_links_[sl] >> link) & 1u)) {
    // The sums snapshotStats makes for this link, in the same order.
    linkStats(live_, link, residualSquares(live_, num_joints_), slotFrame(sl), live_scale_[sl], st);
    live_links_[sl] |= 1u << link;
  }
  return st;
}

const PointQuadratic& EvidenceWindow::pointQuadratic(int sl, int link) const {
  PointQuadratic& pq = point_q_[sl][link];
  std::uint64_t& gen = point_q_gen_[sl][link];
  if (gen != stats_gen_) {
    // The terms evaluateSlot adds: the window's, and the live sample's
    // unless it is the newest snapshot.
    const bool windowed = !window_.empty();
    if (windowed && !live_in_window_) {
      LinkStats sum = windowStats(sl, link);
      sum.add(liveTerm(sl, link));
      pq.set(sum);
    } else {
      pq.set(windowed ? windowStats(sl, link) : liveTerm(sl, link));
    }
    gen = stats_gen_;
  }
  return pq;
}

double EvidenceWindow::evaluate(int link, const Vec3& p_L, const Vec3& n_L, Vec3* f_B) const {
  // The drift only where it may be chosen: on links 1-3 a drift would leave
  // the point to three torques per snapshot (their particles keep the fixed
  // force of the same frame).
  if (drift_ && manyJointsSee(link)) return evaluateDrift(active(), link, p_L, n_L, f_B);
  const int sl = active();
  if (sl == kFree) return evaluateFree(link, p_L, n_L, f_B);
  // The window and live terms as one polynomial in the point (made once per
  // change of the statistics, used by every particle on the link).
  Mat3 A;
  Vec3 c;
  double s = 0.0;
  pointQuadratic(sl, link).at(evalPoint(link, p_L), &A, &c, &s);
  return fitSlot(sl, link, n_L, A, c, s, f_B);
}

double EvidenceWindow::evaluateShared(int link, const Vec3& p_L, const Vec3& n_L, Vec3* f_B) const {
  // Direct, not through the slot's point polynomial: a few points per
  // iteration, where the polynomial would be made for them alone.
  return evaluateSlot(slot(frame_, false), link, p_L, n_L, f_B);
}

double EvidenceWindow::scaleCharge() const {
  const int terms = windowTerms();
  return terms + 3.0 * std::sqrt(2.0 * terms);
}

double EvidenceWindow::fitBound(int link) const {
  const double n = static_cast<double>(windowTerms()) * (link + 1);
  return n + 3.0 * std::sqrt(2.0 * n);
}

double EvidenceWindow::evaluateIn(ForceFrame frame, bool scaled, int link, const Vec3& p_L, const Vec3& n_L,
                                  Vec3* f_B) const {
  return evaluateSlot(slot(frame, scaled), link, p_L, n_L, f_B);
}

double EvidenceWindow::fit(const Mat3& A_in, const Vec3& c, double s, const Vec3& n, double prior, Vec3* f_out) const {
  // A weak Gaussian prior on the force: bounds it in directions the torques
  // do not see (along the shoulder ray of links 1-3), negligible elsewhere.
  Mat3 A = A_in;
  A.diagonal().array() += prior;
  Vec3 f;
  if (!solveSpd3(A, c, &f)) f = solvePsd(A, c);  // well conditioned: the adjugate
  const double mu = opts_.friction_coefficient;
  if (mu > 0.0) {
    if (-f.dot(n) < 0.0 || (f + f.dot(n) * n * -1.0).norm() > mu * -f.dot(n)) {
      // Projected gradient on the cone (A is 3 x 3: a few dozen cheap steps).
      const double L = std::max(A.trace(), 1e-12);
      Vec3 x = projectCone(f, n, mu);
      for (int it = 0; it < 60; ++it) x = projectCone(x - (A * x - c) / L, n, mu);
      f = x;
    }
  } else if (opts_.push_only && f.dot(n) > 0.0) {
    f = solveOnPlane(A, c, n);
  }
  *f_out = f;
  return std::max(0.0, f.dot(A * f) - 2.0 * c.dot(f) + s);
}

double EvidenceWindow::evaluateSlot(int sl, int link, const Vec3& p_L, const Vec3& n_L, Vec3* f_B) const {
  if (sl == kFree) return evaluateFree(link, p_L, n_L, f_B);
  Quadratic q;
  const bool windowed = !window_.empty();
  const Vec3 P = evalPoint(link, p_L);
  if (windowed) q.add(windowStats(sl, link), P);
  if (!windowed || !live_in_window_) q.add(liveTerm(sl, link), P);
  return fitSlot(sl, link, n_L, q.A, q.c, q.s, f_B);
}

double EvidenceWindow::fitSlot(int sl, int link, const Vec3& n_L, const Mat3& A, const Vec3& c, double s,
                               Vec3* f_B) const {
  const ForceFrame frame = slotFrame(sl);
  // The fit is for phi, f = scale R phi at the live sample.
  const double scale = live_scale_[sl];
  const Mat3& R = live_.R[link];
  const double prior = opts_.force_prior > 0.0 ? (scale * scale) / (opts_.force_prior * opts_.force_prior) : 0.0;
  const Vec3 n = frame == ForceFrame::kLink ? n_L : Vec3(R * n_L);  // f . n in phi's frame
  Vec3 f;
  const double H = fit(A, c, s, n, prior, &f);
  *f_B = scale * (frame == ForceFrame::kLink ? Vec3(R * f) : f);
  return H;  // squared Mahalanobis mismatch summed over the window (eq. 10)
}

double EvidenceWindow::evaluateDrift(int sl, int link, const Vec3& p_L, const Vec3& n_L, Vec3* f_B) const {
  // Snapshot i's force is f + tau_i g, tau_i = t_i - t (s, t the live
  // sample): with the sums about the epoch (tau'_i = t_i - epoch, dt = t -
  // epoch) the cost is
  //   H = f^T A0 f + 2 f^T A1 g + g^T A2 g - 2 c0^T f - 2 c1^T g + s,
  //   A1 = S1 - dt Sw, A2 = S2 - 2 dt S1 + dt^2 Sw, c1 = s1 - dt sw
  // (S, s: the window's A and c weighted by 1, tau', tau'^2; the live sample
  // has tau = 0).  g is eliminated in closed form (its Schur complement), so
  // the constrained fit is the shared force's, on f.
  if (window_.empty() || win_count_ == 0) return evaluateSlot(sl, link, p_L, n_L, f_B);
  Quadratic w, q1, q2;
  const Vec3 P = evalPoint(link, p_L);
  w.add(windowStats(sl, link), P);
  makeDriftStats(sl, link);
  q1.add(drift1_[sl][link], P);
  q2.add(drift2_[sl][link], P);
  Quadratic q = w;
  if (!live_in_window_) q.add(liveTerm(sl, link), P);
  const double dt = 1e-6 * static_cast<double>(live_.utime - drift_epoch_);
  const Mat3 A1 = q1.A - dt * w.A;
  const Vec3 c1 = q1.c - dt * w.c;
  Mat3 A2 = q2.A - 2.0 * dt * q1.A + (dt * dt) * w.A;
  // A weak prior on the rate: the change over the window about force_prior.
  const double span = std::max(opts_.window, 1e-3);
  A2.diagonal().array() +=
      opts_.force_prior > 0.0 ? (span * span) / (opts_.force_prior * opts_.force_prior) : 1e-9 * A2.trace() + 1e-300;
  const Mat3 M = A2.inverse();
  const Mat3 A = q.A - A1 * M * A1.transpose();
  const Vec3 c = q.c - A1 * (M * c1);
  const double s = q.s - c1.dot(M * c1);
  const ForceFrame frame = slotFrame(sl);
  const Mat3& R = live_.R[link];
  const double prior = opts_.force_prior > 0.0 ? 1.0 / (opts_.force_prior * opts_.force_prior) : 0.0;
  const Vec3 n = frame == ForceFrame::kLink ? n_L : Vec3(R * n_L);
  Vec3 f;
  const double H = fit(0.5 * (A + A.transpose()), c, s, n, prior, &f);
  *f_B = frame == ForceFrame::kLink ? Vec3(R * f) : f;
  return H;
}

double EvidenceWindow::evaluateFree(int link, const Vec3& p_L, const Vec3& n_L, Vec3* f_B) const {
  // The point shared, the force solved per snapshot (each under the same
  // constraints, in its own pose): a force that turns, grows and fades.
  // O(snapshots) per point, where the shared models are O(1).
  const double prior = opts_.force_prior > 0.0 ? 1.0 / (opts_.force_prior * opts_.force_prior) : 0.0;
  const bool in_link = slotFrame(kFreeStats) == ForceFrame::kLink;
  double H = 0.0;
  // One term: its constrained fit, the normal in its own pose (R_b);
  // *f_B takes the live sample's force.
  const Vec3 P = evalPoint(link, p_L);
  auto term = [&](const LinkStats& st, const Mat3& R_b, bool live) {
    Quadratic q;
    q.add(st, P);
    Vec3 f;
    H += fit(q.A, q.c, q.s, in_link ? n_L : Vec3(R_b * n_L), prior, &f);
    if (live) *f_B = in_link ? Vec3(live_.R[link] * f) : f;
  };
  for (int i = 0; i < win_count_; ++i) {
    const std::size_t k = static_cast<std::size_t>(ring(i)) * num_joints_ + link;
    term(snapStats(kFreeStats, i, link), snap_R_[k], i == 0 && live_in_window_);
  }
  if (!live_in_window_) term(liveTerm(kFreeStats, link), live_.R[link], true);
  return H;
}

void EvidenceWindow::setReference(int link, const Vec3& p_L, const Vec3& n_L, const Vec3& f_B, bool adapt) {
  Vec3 f = f_B;
  if (adapt && !window_.empty() && win_count_ > 0 && (numSlots() > 1 || opts_.force_free || opts_.force_drift)) {
    // The model that explains the window best at the filter's estimate.  A
    // per-snapshot magnitude is charged for its extra freedom (about one
    // unit of H per term when the force is steady, plus 3 of its standard
    // deviations); a change needs a likelihood ratio of e^2 beyond that, so
    // the choice does not flicker.
    // The models are compared at this link only: the other models' live
    // statistics are made for it alone (liveTerm).
    const int terms = windowTerms();
    // Expected drop of H under a steady force: one per term for a magnitude
    // (scaleCharge), three per term (less the shared model's three) for a
    // whole force.
    const double charge = scaleCharge();
    const double charge_free = 3.0 * (terms - 1) + 3.0 * std::sqrt(6.0 * terms);
    double cost[kSlots + 3];
    double raw[kSlots + 3];  // the costs before their charges
    Vec3 fits[kSlots + 3];
    for (int sl = 0; sl < numSlots(); ++sl) {
      raw[sl] = evaluateSlot(sl, link, p_L, n_L, &fits[sl]);
      cost[sl] = raw[sl] + (slotScaled(sl) ? charge : 0.0);
    }
    // A force per snapshot leaves the point to the torques beyond the
    // force's three in every snapshot: only where at least five joints see
    // the link (two constraints per snapshot); elsewhere the shared force is
    // what locates the point, and a free force would fit anywhere.
    const bool free_allowed = opts_.force_free && link + 1 >= 5;
    if (!free_allowed && free_) free_ = false;
    if (free_allowed) {
      raw[kFree] = evaluateFree(link, p_L, n_L, &fits[kFree]);
      cost[kFree] = raw[kFree] + charge_free;
    }
    // A force changing at a constant rate: three more unknowns in all.
    // Charged its expected drop (3) plus 3 standard deviations.  Only where
    // at least drift_min_joints see the link (links 1-3 are located by the
    // window's force holding still: with a drift, three torques per snapshot
    // leave the point to the motion alone), where the residual has isolated
    // such a link since the reset (a push on link 3 leaves joints 4-7 at
    // zero; published on link 4 or 5 meanwhile, a drift there would hold the
    // wrong link: links 2-3 of the MuJoCo plant 76 % within before this
    // condition, 86 % with it) and the window holds drift_min_terms terms
    // (a rate from fewer is their noise).
    const double charge_drift = 3.0 + 3.0 * std::sqrt(6.0);
    const bool drift_allowed = opts_.force_drift && manyJointsSee(link) &&
                               (isolated_link_ < 0 || manyJointsSee(isolated_link_)) && terms >= opts_.drift_min_terms;
    if (!drift_allowed) drift_ = false;
    if (drift_allowed)
      for (int fi = 0; fi < numFrames(); ++fi) {
        raw[kDrift + fi] = evaluateDrift(driftSlot(fi), link, p_L, n_L, &fits[kDrift + fi]);
        cost[kDrift + fi] = raw[kDrift + fi] + charge_drift;
      }
    const int in_use = drift_ ? kDrift + (frame_ == ForceFrame::kLink && numFrames() == 2 ? 1 : 0) : active();
    auto pick = [&](bool with_drift) {
      // From the model in use, a change needs e^2 beyond the charges; without
      // the drift, from a drift in use, the best fixed model is taken.
      int b = in_use >= kDrift && !with_drift ? -1 : in_use;
      const double margin = b < 0 ? 0.0 : 4.0;
      for (int sl = 0; sl < kSlots + 3; ++sl) {
        if (sl < kSlots && sl >= numSlots()) continue;
        if (sl == kFree && !free_allowed) continue;
        if (sl >= kDrift && !(with_drift && drift_allowed && sl - kDrift < numFrames())) continue;
        if (b < 0 || cost[sl] + margin < cost[b]) b = sl;
      }
      return b;
    };
    int best = pick(true);
    if (best >= kDrift) {
      // The drifting force must explain the window better without leaving
      // the point much less determined (Laplace extent) than the best fixed
      // model does there: on a fast arm with few snapshots a drift absorbs
      // what a wrong point leaves, and the particles spread.
      const int fixed = pick(false);
      Vec3 ff;
      // At the centre (exactly p_L) both costs are known from above.
      auto atP = [&](const Vec3& q) { return std::memcmp(q.data(), p_L.data(), sizeof(double) * 3) == 0; };
      const double sp_drift = curvatureSpread(
          [&](const Vec3& q) {
            return atP(q) ? raw[best] : evaluateDrift(driftSlot(best - kDrift), link, q, n_L, &ff);
          },
          p_L, n_L);
      const double sp_fixed = curvatureSpread(
          [&](const Vec3& q) { return atP(q) ? raw[fixed] : evaluateSlot(fixed, link, q, n_L, &ff); }, p_L, n_L);
      if (sp_drift > opts_.drift_spread_ratio * sp_fixed) best = fixed;
    }
    free_ = best == kFree;
    drift_ = best >= kDrift;
    if (drift_) {
      frame_ = numFrames() == 2 ? static_cast<ForceFrame>(best - kDrift) : slotFrame(0);
      scaled_ = false;
    } else if (!free_) {
      frame_ = slotFrame(best);
      scaled_ = slotScaled(best);
    }
    f = fits[best];
  }
  if (adapt && opts_.forgetting && !window_.empty() && win_count_ >= 1) {
    // Do the old snapshots still agree with the recent ones?  The force of
    // the recent ones (the live sample and the snapshots of the last
    // forget_recent s) at the estimate's point gives a direction; each
    // snapshot's misfit is its cost along that direction with its own best
    // magnitude.  A point that moved or a force that turned shows in the
    // old snapshots, not in the recent ones.
    const int sl = free_ ? kFreeStats : active();
    const std::int64_t recent_us = static_cast<std::int64_t>(1e6 * opts_.forget_recent);
    // The recent terms' quadratic form at a point.
    auto recent = [&](const Vec3& q) {
      Quadratic r;
      const Vec3 Q = evalPoint(link, q);
      if (!live_in_window_) r.add(liveTerm(sl, link), Q);
      for (int i = 0; i < win_count_; ++i)
        if (i == 0 || live_.utime - window_[ring(i)] <= recent_us) r.add(snapStats(sl, i, link), Q);
      return r;
    };
    // Old snapshots that disagree with the recent ones at the published
    // point say the contact changed only if the recent ones pin the point
    // down by themselves; otherwise (a link few joints see, a short window
    // on a still arm) the published point may be what is wrong, and the old
    // snapshots are the evidence that corrects it.
    auto recentCost = [&](const Vec3& q) {
      const Quadratic r = recent(q);
      return std::max(0.0, r.s - r.c.dot(solvePsd(r.A, r.c)));
    };
    // Which snapshots would go first: the spread (nine fits of the recent
    // terms) only decides when some would.
    const int cut = forgetFrom(link, p_L, sl, recent(p_L));
    if (cut >= 0 && curvatureSpread(recentCost, p_L, n_L) <= opts_.forget_spread) {
      forgotten_ += win_count_ - cut;
      win_count_ = cut;
      resum();
    }
  }
  if (adapt && opts_.rolling) chooseRolling(link, p_L, n_L);
  const double norm = f.norm();
  const Vec3 u = norm > 1e-9 ? Vec3(f / norm) : Vec3(-(live_.R[link] * n_L));
  have_ref_ = true;
  ref_link_ = link;
  ref_p_L_ = p_L;
  ref_u_B_ = u;
  ref_u_L_ = live_.R[link].transpose() * u;
  if (opts_.force_scale) {
    // The live sample against the new reference.
    for (int sl = 0; sl < numSlots(); ++sl)
      if (slotScaled(sl)) {
        live_scale_[sl] = std::max(scaleOf(live_, slotFrame(sl)), kMinScale);
        live_links_[sl] = 0;  // made again at this scale where read next
      }
    ++stats_gen_;
  }
}

void EvidenceWindow::remeasure() {
  if (!opts_.force_scale || !have_ref_ || window_.empty() || win_count_ == 0) return;
  // A snapshot's statistics at magnitude m are its unscaled ones with the
  // force's terms times m^2 (A) and m (c), and its magnitude along the
  // reference is u.c / u.A u of the unscaled form at the reference point
  // (magnitudeAlong's weighted least squares), in either frame: the link
  // frame's form is in phi with f = R_b phi, u = ref_u_L_.
  const int b = ref_link_;
  for (int sl = 0; sl < numSlots(); ++sl) {
    if (!slotScaled(sl)) continue;
    const ForceFrame fr = slotFrame(sl);
    const int us = slot(fr, false);
    const Vec3& u = fr == ForceFrame::kLink ? ref_u_L_ : ref_u_B_;
    for (int i = 0; i < win_count_; ++i) {
      const std::size_t base = static_cast<std::size_t>(ring(i)) * num_joints_;
      Mat3 A = Mat3::Zero();
      Vec3 c = Vec3::Zero();
      double s = 0.0;
      quadraticAt(snap_stats_[us][base + b], ref_p_L_, &A, &c, &s);
      const double den = u.dot(A * u);
      const double m = std::max(den > kMinSeen ? u.dot(c) / den : 0.0, kMinScale);
      for (int k = 0; k < num_joints_; ++k) {
        const LinkStats& src = snap_stats_[us][base + k];
        LinkStats& dst = snap_stats_[sl][base + k];
        for (int x = 0; x < 3; ++x) {
          for (int y = 0; y < 3; ++y) dst.T[x][y] = (m * m) * src.T[x][y];
          dst.U[x] = (m * m) * src.U[x];
        }
        dst.V = (m * m) * src.V;
        dst.C = m * src.C;
        dst.c0 = m * src.c0;
        dst.s = src.s;
      }
    }
  }
  rebuildRolling();  // translates the rolling link's snapshots again and re-sums
}

void EvidenceWindow::chooseRolling(int link, const Vec3& p_L, const Vec3& n_L) {
  // A fingertip that keeps its orientation (a hand, a probe) while the link
  // turns under it: without slip its contact moves on the link by
  // -rho dTheta x n (rho: the fingertip's radius, about its own and the
  // link's curvature; dTheta: the link's turn in its own frame), so snapshot
  // i saw the point p + rho (Theta(now) - Theta_i) x n.  One unknown, rho,
  // fitted at the reference point among a few candidates under the shared
  // force of the frame in use, charged for its freedom (its expected drop,
  // 1, plus 3 standard deviations) and needing e^2 beyond that to switch
  // on or off (a step of the radius: e^0.5), so the choice does not flicker.
  constexpr double kMaxRadius = 0.05;  // m
  constexpr int kMinTerms = 5;
  const int terms = windowTerms();
  const double cur = link == roll_link_ ? roll_rho_ : 0.0;
  // Only where at least drift_min_joints see the link, as the drift: links
  // 1-3 are located by the window's point holding still while the arm moves
  // (MuJoCo's links 2-3: 8.2 -> 12.0 cm with a radius there).
  if (window_.empty() || terms < kMinTerms || !manyJointsSee(link)) {
    if (roll_link_ >= 0) {
      roll_link_ = -1;
      rebuildRolling();
    }
    return;
  }
  // The window changes with its snapshots (one per window / window_samples
  // s); the live sample alone moves the choice little: chosen again when a
  // snapshot came or went, or the reference changed link.
  const std::int64_t newest = window_[ring(0)];
  if (link == roll_choice_link_ && newest == roll_choice_newest_ && win_count_ == roll_choice_count_) return;
  roll_choice_link_ = link;
  roll_choice_newest_ = newest;
  roll_choice_count_ = win_count_;
  const int sl = free_ ? kFreeStats : slot(frame_, scaled_ && !drift_);
  // The normal the roll is about: kept while the reference's stays within
  // about 10 degrees of it (a rebuild per iteration otherwise).
  const Vec3 n = link == roll_link_ && roll_n_.dot(n_L) > 0.985 ? roll_n_ : n_L;
  const Vec3& th = theta_[link];
  auto cost = [&](double rho) {
    Quadratic q;
    for (int i = 0; i < win_count_; ++i) {
      const Vec3& ti = snap_theta_[static_cast<std::size_t>(ring(i)) * num_joints_ + link];
      q.add(rawSnapStats(sl, i, link), Vec3(p_L + rho * (th - ti).cross(n)));
    }
    if (!live_in_window_) q.add(rawLiveTerm(sl, link), p_L);
    Vec3 f;
    return fitSlot(sl, link, n_L, q.A, q.c, q.s, &f);
  };
  const double charge = 1.0 + 3.0 * std::sqrt(2.0);
  double cand[6];
  int nc = 0;
  if (cur > 0.0) {
    const double step = std::max(2.5e-3, 0.25 * cur);
    cand[nc++] = 0.0;
    cand[nc++] = std::max(0.0, cur - step);
    cand[nc++] = std::min(kMaxRadius, cur + step);
  } else {
    for (const double r : {2.5e-3, 5e-3, 1e-2, 2e-2, 4e-2}) cand[nc++] = r;
  }
  const double cost_cur = cost(cur) + (cur > 0.0 ? charge : 0.0);
  double best = cur, best_cost = cost_cur;
  for (int k = 0; k < nc; ++k) {
    if (cand[k] == cur) continue;
    const double c = cost(cand[k]) + (cand[k] > 0.0 ? charge : 0.0);
    const double margin = (cand[k] > 0.0) != (cur > 0.0) ? 4.0 : 1.0;
    // A radius refines a point that the window already nearly explains: it
    // must take a tenth off the cost.  Where the point itself is wrong (the
    // filter still converging), the cost is large and a radius takes
    // little off; let in, it would hold the point where it is (LWR4+ ideal
    // plant, link 4: 241 -> 233 at 15 terms, the point then 5.6 cm off).
    if (cur == 0.0 && !(c <= 0.9 * cost_cur)) continue;
    if (c + margin < cost_cur && c < best_cost) {
      best = cand[k];
      best_cost = c;
    }
  }
  const int new_link = best > 0.0 ? link : -1;
  if (new_link == roll_link_ && (new_link < 0 || (best == roll_rho_ && n == roll_n_))) return;
  roll_link_ = new_link;
  roll_rho_ = best > 0.0 ? best : 0.0;
  roll_n_ = n;
  rebuildRolling();
}

void EvidenceWindow::rebuildRolling() {
  if (roll_link_ >= 0) {
    for (int sl = 0; sl < numSlots(); ++sl)
      for (int i = 0; i < win_count_; ++i) {
        const std::size_t k = static_cast<std::size_t>(ring(i)) * num_joints_ + roll_link_;
        translateStats(snap_stats_[sl][k], -rollShift(snap_theta_[k]),
                       &roll_stats_[sl][static_cast<std::size_t>(ring(i))]);
      }
    roll_shift_ = rollShift(theta_[roll_link_]);
  } else {
    roll_shift_.setZero();
  }
  roll_live_made_ = 0;
  resum();
}

int EvidenceWindow::forgetFrom(int link, const Vec3& p_L, int sl, const Quadratic& r) {
  // The recent terms' force direction at the point; each snapshot's misfit
  // is its cost along it with its own best magnitude (with a force per
  // snapshot: its cost with its own force).
  Vec3 dir = solvePsd(r.A, r.c);
  dir = dir.norm() > 1e-12 ? Vec3(dir.normalized()) : Vec3::Zero();
  const Vec3 P = evalPoint(link, p_L);
  auto misfit = [&](const LinkStats& st) {
    Quadratic q;
    q.add(st, P);
    if (free_) return std::max(0.0, q.s - q.c.dot(solvePsd(q.A, q.c)));  // the point with its own force
    const double a = dir.dot(q.A * dir), b = std::max(0.0, q.c.dot(dir));
    return std::max(0.0, a > 1e-300 ? q.s - b * b / a : q.s);
  };
  for (int i = 0; i < win_count_; ++i) misfit_[i] = misfit(snapStats(sl, i, link));
  double newer = 0.0;
  int n_newer = 0;
  if (!live_in_window_) {
    newer = misfit(liveTerm(sl, link));
    n_newer = 1;
  }
  const double thr = opts_.forget_threshold * num_joints_;
  for (int i = 0; i < win_count_; ++i) {
    // Snapshot i (0 newest) and the next older one both misfit, while
    // the newer ones are explained twice as well: the contact has moved
    // or changed since; i and everything older go.
    const bool bad = misfit_[i] > thr && (i + 1 >= win_count_ || misfit_[i + 1] > thr);
    if (bad && n_newer > 0 && newer / n_newer < 0.5 * misfit_[i]) return i;
    newer += misfit_[i];
    ++n_newer;
  }
  return -1;
}

Vec3 EvidenceWindow::liveForce(int link, const Vec3& p_L, const Vec3& f_B) const {
  if (!(scaled_ || drift_) || free_) return f_B;
  const double norm = f_B.norm();
  if (norm <= 1e-12) return f_B;
  const Vec3 u = f_B / norm;
  double m = 0.0;
  if (!magnitudeAlong(live_, leadResidual(), link, p_L, u, &m)) return f_B;
  return std::max(0.0, m) * u;
}

double EvidenceWindow::laplaceSpread(int link, const Vec3& p_L, const Vec3& n_L) const {
  Vec3 f;
  // Degrees of freedom of the fit: every joint of every term, less the
  // force's three and the point's two (a force per snapshot: three per term).
  const int terms = window_.empty() ? 1 : windowTerms();
  const double dof = std::max(1.0, terms * num_joints_ -
                                       (free_                           ? 3.0 * terms
                                        : drift_ && manyJointsSee(link) ? 6.0
                                                                        : 3.0) -
                                       2.0);
  return curvatureSpread([&](const Vec3& q) { return evaluate(link, q, n_L, &f); }, p_L, n_L, dof);
}

}  // namespace contact
