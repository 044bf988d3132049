#include "contact/evidence_window.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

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

void snapshotStats(const Snapshot& snap, int num_joints, LinkStats* stats) {
  // Joint j's scaled Jacobian row for a point p on link b:
  //   a = s_j z_j x (R_b p + o_b - o_j) = B p + d,  B = s_j S(z_j) R_b,  d = s_j z_j x (o_b - o_j).
  double s = 0.0;
  for (int j = 0; j < num_joints; ++j) s += (snap.r[j] * snap.inv_sigma[j]) * (snap.r[j] * snap.inv_sigma[j]);
  for (int b = 0; b < num_joints; ++b) {
    LinkStats& st = stats[b];
    st.setZero();
    st.s = s;
    for (int j = 0; j <= b; ++j) {
      const double sj = snap.inv_sigma[j];
      const double y = snap.r[j] * sj;
      const Mat3 B = sj * skew(snap.z[j]) * snap.R[b];
      const Vec3 d = sj * snap.z[j].cross(snap.o[b] - snap.o[j]);
      for (int a = 0; a < 3; ++a) {
        for (int c = a; c < 3; ++c) st.T[a][c].noalias() += B.col(a) * B.col(c).transpose();
        st.U[a].noalias() += B.col(a) * d.transpose() + d * B.col(a).transpose();
      }
      st.V.noalias() += d * d.transpose();
      st.C += y * B;
      st.c0 += y * d;
    }
    for (int a = 0; a < 3; ++a)
      for (int c = 0; c < a; ++c) st.T[a][c] = st.T[c][a].transpose();
  }
}

EvidenceWindow::EvidenceWindow(int num_joints, const EvidenceOptions& opts) : opts_(opts), num_joints_(num_joints) {
  const int W = opts_.window > 0.0 ? std::max(1, opts_.window_samples) : 0;
  window_.assign(W, 0);
  live_.r.setZero(num_joints_);
  live_.inv_sigma.setZero(num_joints_);
  snapshot_period_us_ = W > 0 ? static_cast<std::int64_t>(1e6 * opts_.window / W) : 0;
  snap_stats_.resize(static_cast<std::size_t>(W) * num_joints_);
  window_stats_.resize(num_joints_);
  live_stats_.resize(num_joints_);
  for (LinkStats& b : snap_stats_) b.setZero();
  for (LinkStats& b : window_stats_) b.setZero();
  for (LinkStats& b : live_stats_) b.setZero();
}

void EvidenceWindow::reset() {
  history_count_ = 0;
  history_head_ = 0;
  win_count_ = 0;
  win_head_ = 0;
}

bool EvidenceWindow::steady(std::int64_t utime, const VecN& r) {
  // Compare with the newest stored residual at least steady_interval old.
  history_r_[history_head_] = r;
  history_t_[history_head_] = utime;
  history_head_ = (history_head_ + 1) % kHistory;
  history_count_ = std::min(history_count_ + 1, kHistory);
  const std::int64_t interval_us = static_cast<std::int64_t>(1e6 * opts_.steady_interval);
  for (int k = 1; k < history_count_; ++k) {
    const int idx = (history_head_ - 1 - k + kHistory) % kHistory;
    if (utime - history_t_[idx] >= interval_us)
      return (r - history_r_[idx]).norm() <= opts_.steady_tolerance * r.norm();
  }
  return false;
}

void EvidenceWindow::push(const DynamicsWorkspace& ws, std::int64_t utime, const VecN& r, const VecN& sigma) {
  live_.utime = utime;
  for (int b = 0; b < num_joints_; ++b) {
    live_.R[b] = ws.T_B_L[b].R;
    live_.o[b] = ws.T_B_L[b].p;
    live_.z[b] = ws.z_B[b];
  }
  live_.r = r;
  for (int j = 0; j < num_joints_; ++j) {
    const double s = std::hypot(sigma[j], opts_.model_error);
    live_.inv_sigma[j] = 1.0 / (opts_.meas_scale * std::max(s, 1e-6));
  }
  live_in_window_ = false;
  const bool is_steady = steady(utime, r);
  if (!window_.empty()) {
    const int W = static_cast<int>(window_.size());
    const int newest = (win_head_ + W - 1) % W;
    const bool due = win_count_ == 0 || utime - window_[newest] >= snapshot_period_us_;
    if (due && is_steady) {
      window_[win_head_] = live_.utime;
      snapshotStats(live_, num_joints_, &snap_stats_[static_cast<std::size_t>(win_head_) * num_joints_]);
      win_head_ = (win_head_ + 1) % W;
      win_count_ = std::min(win_count_ + 1, W);
      // Re-sum rather than add and subtract, so no rounding drifts in.
      for (int b = 0; b < num_joints_; ++b) {
        window_stats_[b].setZero();
        for (int k = 0; k < win_count_; ++k)
          window_stats_[b].add(snap_stats_[static_cast<std::size_t>(k) * num_joints_ + b]);
      }
      live_in_window_ = true;
    }
  }
  if (!live_in_window_) snapshotStats(live_, num_joints_, live_stats_.data());
}

double EvidenceWindow::evaluate(int link, const Vec3& p_L, const Vec3& n_L, Vec3* f_B) const {
  Mat3 A = Mat3::Zero();
  Vec3 c = Vec3::Zero();
  double s = 0.0;
  auto accumulate = [&](const LinkStats& st) {
    A += st.V;
    c += st.C * p_L + st.c0;
    s += st.s;
    for (int a = 0; a < 3; ++a) {
      A += p_L[a] * st.U[a];
      for (int b = 0; b < 3; ++b) A += (p_L[a] * p_L[b]) * st.T[a][b];
    }
  };
  const bool windowed = !window_.empty();
  if (windowed) accumulate(window_stats_[link]);
  if (!windowed || !live_in_window_) accumulate(live_stats_[link]);
  // A weak Gaussian prior on the force: bounds it in directions the torques
  // do not see (along the shoulder ray of links 1-3), negligible elsewhere.
  if (opts_.force_prior > 0.0) A.diagonal().array() += 1.0 / (opts_.force_prior * opts_.force_prior);

  Vec3 f = solvePsd(A, c);
  const Vec3 n_B = live_.R[link] * n_L;
  const double mu = opts_.friction_coefficient;
  if (mu > 0.0) {
    if (-f.dot(n_B) < 0.0 || (f + f.dot(n_B) * n_B * -1.0).norm() > mu * -f.dot(n_B)) {
      // Projected gradient on the cone (A is 3 x 3: a few dozen cheap steps).
      const double L = std::max(A.trace(), 1e-12);
      Vec3 x = projectCone(f, n_B, mu);
      for (int it = 0; it < 60; ++it) x = projectCone(x - (A * x - c) / L, n_B, mu);
      f = x;
    }
  } else if (opts_.push_only && f.dot(n_B) > 0.0) {
    f = solveOnPlane(A, c, n_B);
  }
  *f_B = f;
  const double H = std::max(0.0, f.dot(A * f) - 2.0 * c.dot(f) + s);
  return H;  // squared Mahalanobis mismatch summed over the window (eq. 10)
}

double EvidenceWindow::laplaceSpread(int link, const Vec3& p_L, const Vec3& n_L) const {
  // loglik = -H / 2, so the posterior precision in the tangent plane is half
  // the Hessian of H; its inverse is the covariance.
  const double h = opts_.laplace_step;
  const Vec3 t1 = n_L.unitOrthogonal();
  const Vec3 t2 = n_L.cross(t1);
  Vec3 f;
  auto H = [&](double a, double b) { return evaluate(link, p_L + h * (a * t1 + b * t2), n_L, &f); };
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
  return std::min(std::sqrt(var), opts_.max_spread);
}

}  // namespace contact
