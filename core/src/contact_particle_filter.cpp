#include "contact/contact_particle_filter.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace contact {
namespace {

constexpr int kMaxClusters = kMaxModes * 4;
constexpr int kMaxHits = 16;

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

ContactParticleFilter::ContactParticleFilter(const RobotModel& model, const LinkSurfaces& surfaces,
                                             const CpfConfig& cfg)
    : model_(model), surfaces_(surfaces), cfg_(cfg), num_joints_(model.n()), rng_(cfg.seed) {
  if (cfg_.paper_mode) {
    cfg_.window = 0.0;
    cfg_.push_only = false;
    cfg_.friction_coefficient = 0.0;
    cfg_.neighbour_links = false;
    cfg_.uniform_share = 0.0;
    cfg_.structure_hypotheses = false;
    cfg_.mode_preserving = false;
  }
  const int M = std::max(1, cfg_.num_particles);
  cfg_.num_particles = M;
  cfg_.particles_per_cycle = std::clamp(cfg_.particles_per_cycle, 1, M);
  link_.assign(M, -1);
  point_L_.assign(M, Vec3::Zero());
  normal_L_.assign(M, Vec3::UnitZ());
  logl_.assign(M, 0.0);
  weight_.assign(M, 0.0);
  force_B_.assign(M, Vec3::Zero());
  cluster_.assign(M, 0);
  order_.assign(M, 0);
  new_link_.assign(M, -1);
  new_point_L_.assign(M, Vec3::Zero());
  new_normal_L_.assign(M, Vec3::UnitZ());
  const int W = cfg_.window > 0.0 ? std::max(1, cfg_.window_samples) : 0;
  window_.assign(W, 0);
  live_.r.setZero(num_joints_);
  live_.inv_sigma.setZero(num_joints_);
  snapshot_period_us_ = W > 0 ? static_cast<std::int64_t>(1e6 * cfg_.window / W) : 0;
  snap_stats_.resize(static_cast<std::size_t>(W) * num_joints_);
  window_stats_.resize(num_joints_);
  live_stats_.resize(num_joints_);
  for (LinkStats& b : snap_stats_) b.setZero();
  for (LinkStats& b : window_stats_) b.setZero();
  for (LinkStats& b : live_stats_) b.setZero();

  // Where the axes of joints 1..b+1 all pass through one point O, every
  // point on a line through O explains the same torques (with the force
  // scaled); find O from the model.  Axis lines at q = 0 suffice: rotations
  // about axes through O keep O fixed.
  DynamicsWorkspace ws(model_);
  forwardKinematics(model_, VecN::Zero(num_joints_), ws);
  for (int b = 0; b < kMaxJoints; ++b) has_O_[b] = false;
  for (int b = 1; b < num_joints_; ++b) {
    Mat3 A = Mat3::Zero();
    Vec3 y = Vec3::Zero();
    for (int j = 0; j <= b; ++j) {
      const Mat3 P = Mat3::Identity() - ws.z_B[j] * ws.z_B[j].transpose();
      A += P;
      y += P * ws.T_B_L[j].p;
    }
    Eigen::SelfAdjointEigenSolver<Mat3> es(A);
    if (es.eigenvalues().minCoeff() < 1e-6) continue;  // parallel axes: no single point
    const Vec3 O = A.ldlt().solve(y);
    double worst = 0.0;
    for (int j = 0; j <= b; ++j) {
      const Vec3 d = O - ws.T_B_L[j].p;
      worst = std::max(worst, (d - ws.z_B[j] * ws.z_B[j].dot(d)).norm());
    }
    if (worst < 1e-6) {
      has_O_[b] = true;
      O_L_[b] = ws.T_B_L[b].R.transpose() * (O - ws.T_B_L[b].p);
    }
  }
}

bool ContactParticleFilter::concurrencyPoint(int link, Vec3* O_L) const {
  if (link < 0 || link >= num_joints_ || !has_O_[link]) return false;
  *O_L = O_L_[link];
  return true;
}

void ContactParticleFilter::reset() {
  active_ = false;
  history_count_ = 0;
  history_head_ = 0;
  num_particles_ = 0;
  cursor_ = 0;
  iteration_ = 0;
  win_count_ = 0;
  win_head_ = 0;
  num_tracks_ = 0;
  top_id_ = -1;
  num_clusters_ = 0;
}

void ContactParticleFilter::LinkStats::setZero() {
  for (auto& row : T)
    for (Mat3& m : row) m.setZero();
  for (Mat3& m : U) m.setZero();
  V.setZero();
  C.setZero();
  c0.setZero();
  s = 0.0;
}

void ContactParticleFilter::LinkStats::add(const LinkStats& o) {
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) T[a][b] += o.T[a][b];
  for (int a = 0; a < 3; ++a) U[a] += o.U[a];
  V += o.V;
  C += o.C;
  c0 += o.c0;
  s += o.s;
}

void ContactParticleFilter::snapshotStats(const Snapshot& snap, LinkStats* stats) const {
  // Joint j's scaled Jacobian row for a point p on link b:
  //   a = s_j z_j x (R_b p + o_b - o_j) = B p + d,  B = s_j S(z_j) R_b,  d = s_j z_j x (o_b - o_j).
  double s = 0.0;
  for (int j = 0; j < num_joints_; ++j) s += (snap.r[j] * snap.inv_sigma[j]) * (snap.r[j] * snap.inv_sigma[j]);
  for (int b = 0; b < num_joints_; ++b) {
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

void ContactParticleFilter::pushSnapshot(const DynamicsWorkspace& ws, const CpfInput& in, bool force) {
  live_.utime = in.utime;
  for (int b = 0; b < num_joints_; ++b) {
    live_.R[b] = ws.T_B_L[b].R;
    live_.o[b] = ws.T_B_L[b].p;
    live_.z[b] = ws.z_B[b];
  }
  live_.r = *in.r;
  for (int j = 0; j < num_joints_; ++j) {
    const double s = std::hypot((*in.sigma)[j], cfg_.model_error);
    live_.inv_sigma[j] = 1.0 / (cfg_.meas_scale * std::max(s, 1e-6));
  }
  live_in_window_ = false;
  // Is the residual steady?  Compare with the newest stored residual at least
  // steady_interval old.
  history_r_[history_head_] = *in.r;
  history_t_[history_head_] = in.utime;
  history_head_ = (history_head_ + 1) % kHistory;
  history_count_ = std::min(history_count_ + 1, kHistory);
  bool steady = false;
  const std::int64_t interval_us = static_cast<std::int64_t>(1e6 * cfg_.steady_interval);
  for (int k = 1; k < history_count_; ++k) {
    const int idx = (history_head_ - 1 - k + kHistory) % kHistory;
    if (in.utime - history_t_[idx] >= interval_us) {
      steady = (*in.r - history_r_[idx]).norm() <= cfg_.steady_tolerance * in.r->norm();
      break;
    }
  }
  if (!window_.empty()) {
    const int W = static_cast<int>(window_.size());
    const int newest = (win_head_ + W - 1) % W;
    const bool due = win_count_ == 0 || in.utime - window_[newest] >= snapshot_period_us_;
    if (force || (due && steady)) {
      window_[win_head_] = live_.utime;
      snapshotStats(live_, &snap_stats_[static_cast<std::size_t>(win_head_) * num_joints_]);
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
  if (!live_in_window_) snapshotStats(live_, live_stats_.data());
}

double ContactParticleFilter::evaluate(int link, const Vec3& p_L, const Vec3& n_L, Vec3* f_B) const {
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
  if (cfg_.force_prior > 0.0) A.diagonal().array() += 1.0 / (cfg_.force_prior * cfg_.force_prior);

  Vec3 f = solvePsd(A, c);
  const Vec3 n_B = live_.R[link] * n_L;
  if (cfg_.friction_coefficient > 0.0) {
    if (-f.dot(n_B) < 0.0 || (f + f.dot(n_B) * n_B * -1.0).norm() > cfg_.friction_coefficient * -f.dot(n_B)) {
      // Projected gradient on the cone (A is 3 x 3: a few dozen cheap steps).
      const double L = std::max(A.trace(), 1e-12);
      Vec3 x = projectCone(f, n_B, cfg_.friction_coefficient);
      for (int it = 0; it < 60; ++it) x = projectCone(x - (A * x - c) / L, n_B, cfg_.friction_coefficient);
      f = x;
    }
  } else if (cfg_.push_only && f.dot(n_B) > 0.0) {
    f = solveOnPlane(A, c, n_B);
  }
  *f_B = f;
  const double H = std::max(0.0, f.dot(A * f) - 2.0 * c.dot(f) + s);
  return H;  // squared Mahalanobis mismatch summed over the window (eq. 10)
}

double ContactParticleFilter::laplaceSpread(int link, const Vec3& p_L, const Vec3& n_L) const {
  // loglik = -H / 2, so the posterior precision in the tangent plane is half
  // the Hessian of H; its inverse is the covariance.
  const double h = cfg_.laplace_step;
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
  const double floor = 1.0 / (cfg_.max_spread * cfg_.max_spread);
  double var = 0.0;
  for (int k = 0; k < 2; ++k) var += 1.0 / std::max(es.eigenvalues()[k], floor);
  return std::min(std::sqrt(var), cfg_.max_spread);
}

int ContactParticleFilter::drawCandidate(unsigned candidates) {
  double total = 0.0;
  for (int b = 0; b < num_joints_; ++b)
    if ((candidates >> b) & 1u) total += surfaces_.touchableArea(b);
  double u = uniform() * total;
  int last = -1;
  for (int b = 0; b < num_joints_; ++b) {
    if (!((candidates >> b) & 1u) || surfaces_.touchableArea(b) <= 0.0) continue;
    last = b;
    u -= surfaces_.touchableArea(b);
    if (u <= 0.0) return b;
  }
  return last;
}

void ContactParticleFilter::placeUniform(int i, unsigned candidates) {
  const int b = drawCandidate(candidates);
  if (b < 0) return;
  const double u0 = uniform(), u1 = uniform(), u2 = uniform();
  const SurfacePoint sp = surfaces_.samplePoint(b, u0, u1, u2);
  new_link_[i] = b;
  new_point_L_[i] = sp.point;
  new_normal_L_[i] = sp.normal;
}

void ContactParticleFilter::placeAround(int i, int link, const Vec3& centre, double stdev) {
  const Vec3 x = centre + stdev * Vec3(gauss(), gauss(), gauss());
  SurfacePoint sp;
  if (!surfaces_.closestTouchablePoint(link, x, &sp)) return;
  new_link_[i] = link;
  new_point_L_[i] = sp.point;
  new_normal_L_[i] = sp.normal;
}

void ContactParticleFilter::start(const DynamicsWorkspace& ws, const CpfInput& in) {
  reset();
  active_ = true;
  num_particles_ = cfg_.num_particles;
  candidates_ = cfg_.neighbour_links ? (in.candidates | (1u << in.seed_link)) : (1u << in.seed_link);
  start_link_ = in.seed_link;
  start_p_L_ = in.seed_p_L;
  const int uniform_count = static_cast<int>(std::floor(cfg_.uniform_share * num_particles_));
  for (int i = 0; i < num_particles_; ++i) {
    new_link_[i] = -1;
    if (i < num_particles_ - uniform_count)
      placeAround(i, in.seed_link, in.seed_p_L, cfg_.init_std);
    else
      placeUniform(i, candidates_);
    if (new_link_[i] < 0) placeAround(i, in.seed_link, in.seed_p_L, cfg_.init_std);
  }
  for (int i = 0; i < num_particles_; ++i) {
    link_[i] = new_link_[i];
    point_L_[i] = new_point_L_[i];
    normal_L_[i] = new_normal_L_[i];
    weight_[i] = 1.0 / num_particles_;
  }
  pushSnapshot(ws, in, false);
}

void ContactParticleFilter::moveAndWeigh(int i) {
  // Random walk (eq. 9), then back onto the touchable surface.
  const Vec3 x = point_L_[i] + cfg_.motion_std * Vec3(gauss(), gauss(), gauss());
  SurfacePoint sp;
  if (surfaces_.closestTouchablePoint(link_[i], x, &sp)) {
    point_L_[i] = sp.point;
    normal_L_[i] = sp.normal;
  }
  // Likelihood (eqs. 10-12), as a log.
  logl_[i] = -0.5 * evaluate(link_[i], point_L_[i], normal_L_[i], &force_B_[i]);
}

void ContactParticleFilter::finishIteration(const CpfInput& in) {
  const int M = num_particles_;
  double maxl = -INFINITY;
  for (int i = 0; i < M; ++i) maxl = std::max(maxl, logl_[i]);
  double wsum = 0.0;
  for (int i = 0; i < M; ++i) {
    weight_[i] = std::exp(logl_[i] - maxl);
    wsum += weight_[i];
  }
  for (int i = 0; i < M; ++i) weight_[i] /= wsum;

  // Clusters: greedy, heaviest particle first.
  for (int i = 0; i < M; ++i) order_[i] = i;
  std::sort(order_.begin(), order_.begin() + M,
            [&](int a, int b) { return weight_[a] > weight_[b] || (weight_[a] == weight_[b] && a < b); });
  num_clusters_ = 0;
  if (!cfg_.mode_preserving && cfg_.paper_mode) {
    for (int i = 0; i < M; ++i) cluster_[i] = 0;
    cluster_seed_[0] = order_[0];
    num_clusters_ = 1;
  } else {
    for (int k = 0; k < M; ++k) {
      const int i = order_[k];
      int best = -1;
      double bestd = INFINITY;
      for (int c = 0; c < num_clusters_; ++c) {
        const int s = cluster_seed_[c];
        if (link_[s] != link_[i]) continue;
        const double d = (point_L_[i] - point_L_[s]).norm();
        if (d < bestd) {
          bestd = d;
          best = c;
        }
      }
      if ((best < 0 || bestd > cfg_.cluster_radius) && num_clusters_ < kMaxClusters) {
        cluster_seed_[num_clusters_] = i;
        best = num_clusters_++;
      } else if (best < 0) {
        best = num_clusters_ - 1;
      }
      cluster_[i] = best;
    }
  }
  // A mode's score is the mean of its best few weights: a profile likelihood
  // that does not depend on how many particles the mode happens to hold, so
  // equally good modes keep equal probabilities.
  double score_total = 0.0;
  for (int c = 0; c < num_clusters_; ++c) {
    double sum = 0.0;
    int cnt = 0;
    for (int k = 0; k < M && cnt < 3; ++k)
      if (cluster_[order_[k]] == c) {
        sum += weight_[order_[k]];
        ++cnt;
      }
    cluster_score_[c] = cfg_.paper_mode ? 1.0 : sum / std::max(cnt, 1);
    score_total += cluster_score_[c];
  }

  // Mode means and spreads (weighted), projected back to the surface.
  Vec3 mean[kMaxClusters];
  double wc[kMaxClusters], spread[kMaxClusters];
  for (int c = 0; c < num_clusters_; ++c) {
    mean[c].setZero();
    wc[c] = 0.0;
    spread[c] = 0.0;
  }
  for (int i = 0; i < M; ++i) {
    mean[cluster_[i]] += weight_[i] * point_L_[i];
    wc[cluster_[i]] += weight_[i];
  }
  for (int c = 0; c < num_clusters_; ++c) mean[c] /= std::max(wc[c], 1e-300);
  for (int i = 0; i < M; ++i) spread[cluster_[i]] += weight_[i] * (point_L_[i] - mean[cluster_[i]]).squaredNorm();
  for (int c = 0; c < num_clusters_; ++c) spread[c] = std::sqrt(spread[c] / std::max(wc[c], 1e-300));

  // Tracks: modes followed over iterations, probabilities smoothed.
  const double dt = last_utime_ > 0 ? 1e-6 * static_cast<double>(in.utime - last_utime_) : 0.0;
  last_utime_ = in.utime;
  const double alpha = (iteration_ == 0 || cfg_.probability_smoothing <= 0.0)
                           ? 1.0
                           : 1.0 - std::exp(-std::max(dt, 1e-6) / cfg_.probability_smoothing);
  // Match clusters to the tracks of the last iteration: nearest pairs first,
  // each track and each cluster used once, so a mode keeps its identity
  // (and the hysteresis below has something to hold on to).
  int cluster_track[kMaxClusters];
  for (int c = 0; c < num_clusters_; ++c) cluster_track[c] = -1;
  int track_match[kMaxModes] = {-1, -1, -1, -1};
  {
    struct Pair {
      double d;
      int t, c;
    };
    Pair pairs[kMaxModes * kMaxClusters];
    int np = 0;
    for (int t = 0; t < num_tracks_; ++t)
      for (int c = 0; c < num_clusters_; ++c) {
        if (link_[cluster_seed_[c]] != tracks_[t].link) continue;
        const double d = (tracks_[t].p_L - mean[c]).norm();
        if (d < 2.0 * cfg_.cluster_radius) pairs[np++] = Pair{d, t, c};
      }
    std::sort(pairs, pairs + np, [](const Pair& a, const Pair& b) {
      return a.d < b.d || (a.d == b.d && (a.t < b.t || (a.t == b.t && a.c < b.c)));
    });
    for (int k = 0; k < np; ++k)
      if (track_match[pairs[k].t] < 0 && cluster_track[pairs[k].c] < 0) {
        track_match[pairs[k].t] = pairs[k].c;
        cluster_track[pairs[k].c] = pairs[k].t;
      }
  }
  // Candidate tracks for this iteration: matched ones (updated), unmatched
  // old ones (kept for a grace period, decaying), new clusters (born at their
  // own probability; the hysteresis guards the top).
  Track cand[kMaxModes + kMaxClusters];
  int cand_cluster[kMaxModes + kMaxClusters];
  int nc = 0;
  auto finishTrack = [&](Track& tr, int c) {
    SurfacePoint sp;
    if (surfaces_.closestTouchablePoint(tr.link, mean[c], &sp)) {
      tr.p_L = sp.point;
      // Honest extent: the particle cloud can be narrower than the region the
      // data allow (resampling pulls it together); the cost's curvature is not.
      tr.spread = std::max(spread[c], laplaceSpread(tr.link, sp.point, sp.normal));
    } else {
      tr.p_L = mean[c];
      tr.spread = spread[c];
    }
  };
  for (int t = 0; t < num_tracks_; ++t) {
    Track tr = tracks_[t];
    const int c = track_match[t];
    if (c >= 0) {
      tr.probability = alpha * (cluster_score_[c] / score_total) + (1.0 - alpha) * tr.probability;
      tr.missed = 0;
      finishTrack(tr, c);
    } else {
      tr.probability *= 1.0 - alpha;
      if (++tr.missed > kMaxMissed) continue;
    }
    cand_cluster[nc] = c;
    cand[nc++] = tr;
  }
  int corder[kMaxClusters];
  for (int c = 0; c < num_clusters_; ++c) corder[c] = c;
  std::sort(corder, corder + num_clusters_, [&](int a, int b) {
    return cluster_score_[a] > cluster_score_[b] || (cluster_score_[a] == cluster_score_[b] && a < b);
  });
  for (int k = 0; k < num_clusters_; ++k) {
    const int c = corder[k];
    if (cluster_track[c] >= 0) continue;
    const double P = cluster_score_[c] / score_total;
    if (P < cfg_.keep_probability && !(num_tracks_ == 0 && k == 0)) continue;
    Track tr;
    tr.link = link_[cluster_seed_[c]];
    tr.id = next_id_++;
    tr.probability = P;
    finishTrack(tr, c);
    cand_cluster[nc] = c;
    cand[nc++] = tr;
  }
  // Keep the most probable kMaxModes, the current top among them.
  int idx[kMaxModes + kMaxClusters];
  for (int k = 0; k < nc; ++k) idx[k] = k;
  std::sort(idx, idx + nc, [&](int a, int b) {
    const bool ta = cand[a].id == top_id_, tb = cand[b].id == top_id_;
    if (ta != tb) return ta;
    return cand[a].probability > cand[b].probability || (cand[a].probability == cand[b].probability && a < b);
  });
  int num_next = 0;
  double ptot = 0.0;
  for (int t = 0; t < kMaxModes; ++t) track_cluster_[t] = -1;
  for (int k = 0; k < nc && num_next < kMaxModes; ++k) {
    const Track& tr = cand[idx[k]];
    if (tr.probability < 0.5 * cfg_.keep_probability && num_next > 0) continue;
    tracks_[num_next] = tr;
    track_cluster_[num_next] = cand_cluster[idx[k]];
    ptot += tr.probability;
    ++num_next;
  }
  num_tracks_ = num_next;
  for (int t = 0; t < num_tracks_; ++t) tracks_[t].probability /= std::max(ptot, 1e-300);

  // Top mode with hysteresis.
  int top = -1, best = -1;
  for (int t = 0; t < num_tracks_; ++t) {
    if (tracks_[t].id == top_id_) top = t;
    if (best < 0 || tracks_[t].probability > tracks_[best].probability) best = t;
  }
  if (top < 0 || (best != top && tracks_[best].probability > cfg_.switch_ratio * tracks_[top].probability)) top = best;
  top_id_ = top >= 0 ? tracks_[top].id : -1;

  // Resampling into new_*.
  int filled = 0;
  auto resampleFrom = [&](int c_track, int count) {
    // Low-variance resampling of `count` particles among the members of the
    // cluster feeding track c_track (all particles when c_track < 0).
    double tot = 0.0;
    for (int i = 0; i < M; ++i)
      if (c_track < 0 || cluster_[i] == track_cluster_[c_track]) tot += weight_[i];
    if (tot <= 0.0 || count <= 0) return;
    const double step = tot / count;
    double u = uniform() * step, acc = 0.0;
    int i = 0;
    for (int k = 0; k < count && filled < M; ++k) {
      const double target = u + k * step;
      while (i < M) {
        if (c_track < 0 || cluster_[i] == track_cluster_[c_track]) {
          if (acc + weight_[i] >= target) break;
          acc += weight_[i];
        }
        ++i;
      }
      if (i >= M) break;
      new_link_[filled] = link_[i];
      new_point_L_[filled] = point_L_[i];
      new_normal_L_[filled] = normal_L_[i];
      ++filled;
    }
  };
  const int uniform_count = static_cast<int>(std::floor(cfg_.uniform_share * M));
  if (!cfg_.mode_preserving || num_tracks_ == 0) {
    resampleFrom(-1, M - uniform_count);
  } else {
    int hyp_reserve = cfg_.structure_hypotheses ? static_cast<int>(std::floor(cfg_.hypothesis_share * M)) : 0;
    const int budget = M - uniform_count - hyp_reserve;
    double share_tot = 0.0;
    double share[kMaxModes];
    for (int t = 0; t < num_tracks_; ++t) {
      share[t] = std::max(tracks_[t].probability, cfg_.min_mode_share);
      share_tot += share[t];
    }
    for (int t = 0; t < num_tracks_; ++t) {
      const int count = static_cast<int>(std::floor(budget * share[t] / share_tot));
      if (track_cluster_[t] >= 0) resampleFrom(t, count);
    }
    // Hypotheses from the model's structure: where the line through the
    // concurrency point O and a mode meets the surface again.
    for (int t = 0; t < num_tracks_ && hyp_reserve > 0; ++t) {
      const int b = tracks_[t].link;
      if (!has_O_[b]) continue;
      const Vec3 d = tracks_[t].p_L - O_L_[b];
      if (d.norm() < 1e-6) continue;
      LineHit hits[kMaxHits];
      const int nh = surfaces_.intersectLine(b, O_L_[b], d, hits, kMaxHits);
      for (int h = 0; h < nh && hyp_reserve > 0; ++h) {
        if (!surfaces_.touchable(b, hits[h].triangle)) continue;
        bool known = false;
        for (int u = 0; u < num_tracks_; ++u)
          if (tracks_[u].link == b && (tracks_[u].p_L - hits[h].point).norm() < cfg_.cluster_radius) known = true;
        if (known) continue;
        const int count = std::min(hyp_reserve, std::max(1, static_cast<int>(cfg_.hypothesis_share * M / 2)));
        for (int k = 0; k < count && filled < M; ++k) {
          placeAround(filled, b, hits[h].point, cfg_.motion_std);
          if (new_link_[filled] >= 0) ++filled;
        }
        hyp_reserve -= count;
      }
    }
  }
  // Whatever is left: drawn over the whole candidate surface.
  candidates_ = cfg_.neighbour_links ? (in.candidates | candidates_) : candidates_;
  while (filled < M) {
    new_link_[filled] = -1;
    placeUniform(filled, candidates_);
    if (new_link_[filled] < 0) {  // no candidate surface: duplicate the best particle
      new_link_[filled] = link_[order_[0]];
      new_point_L_[filled] = point_L_[order_[0]];
      new_normal_L_[filled] = normal_L_[order_[0]];
    }
    ++filled;
  }
  // Paper mode keeps its single weighted answer from before resampling.
  if (cfg_.paper_mode) {
    Vec3 pm = Vec3::Zero(), fm = Vec3::Zero();
    for (int i = 0; i < M; ++i) {
      pm += weight_[i] * point_L_[i];
      fm += weight_[i] * force_B_[i];
    }
    paper_p_ = pm;
    paper_f_ = fm;
    double sp2 = 0.0;
    for (int i = 0; i < M; ++i) sp2 += weight_[i] * (point_L_[i] - pm).squaredNorm();
    paper_spread_ = std::sqrt(sp2);
    paper_link_ = link_[order_[0]];
  }
  for (int i = 0; i < M; ++i) {
    link_[i] = new_link_[i];
    point_L_[i] = new_point_L_[i];
    normal_L_[i] = new_normal_L_[i];
  }
  ++iteration_;
}

void ContactParticleFilter::report(const DynamicsWorkspace& ws, const CpfInput& in, CpfOutput& out) {
  out.active = active_;
  out.iteration = iteration_;
  out.num_modes = 0;
  if (!out.active) return;
  if (iteration_ == 0) {
    // Until the first iteration completes the posterior is the prior around
    // the pseudoinversion point (eq. 7) the particles were drawn from.
    ContactMode& m = out.modes[0];
    m.link = start_link_;
    m.p_L = start_p_L_;
    m.p_B = ws.T_B_L[m.link] * m.p_L;
    SurfacePoint sp;
    Vec3 n_L = Vec3::UnitZ();
    if (surfaces_.closestTouchablePoint(m.link, m.p_L, &sp)) n_L = sp.normal;
    evaluate(m.link, m.p_L, n_L, &m.f_B);
    m.probability = 1.0;
    m.spread = cfg_.init_std;
    Mat3N J;
    pointJacobian(model_, ws, m.link, m.p_B, J);
    m.fit_error = (*in.r - J.transpose() * m.f_B).norm();
    out.num_modes = 1;
    return;
  }
  if (cfg_.paper_mode) {
    ContactMode& m = out.modes[0];
    m.link = paper_link_;
    m.p_L = paper_p_;
    m.p_B = ws.T_B_L[m.link] * m.p_L;
    m.f_B = paper_f_;
    m.probability = 1.0;
    m.spread = paper_spread_;
    Mat3N J;
    pointJacobian(model_, ws, m.link, m.p_B, J);
    m.fit_error = (*in.r - J.transpose() * m.f_B).norm();
    out.num_modes = 1;
    return;
  }
  // Top mode first, then the others by probability.
  int idx[kMaxModes];
  int cnt = 0;
  for (int t = 0; t < num_tracks_; ++t)
    if (tracks_[t].id == top_id_) idx[cnt++] = t;
  for (int t = 0; t < num_tracks_; ++t)
    if (tracks_[t].id != top_id_) idx[cnt++] = t;
  std::sort(idx + std::min(cnt, 1), idx + cnt,
            [&](int a, int b) { return tracks_[a].probability > tracks_[b].probability; });
  for (int k = 0; k < cnt; ++k) {
    const Track& tr = tracks_[idx[k]];
    ContactMode& m = out.modes[out.num_modes++];
    m.link = tr.link;
    m.p_L = tr.p_L;
    m.p_B = ws.T_B_L[tr.link] * tr.p_L;
    SurfacePoint sp;
    Vec3 n_L = Vec3::UnitZ();
    if (surfaces_.closestTouchablePoint(tr.link, tr.p_L, &sp)) n_L = sp.normal;
    evaluate(tr.link, tr.p_L, n_L, &m.f_B);
    m.probability = tr.probability;
    m.spread = tr.spread;
    Mat3N J;
    pointJacobian(model_, ws, tr.link, m.p_B, J);
    m.fit_error = (*in.r - J.transpose() * m.f_B).norm();
  }
}

void ContactParticleFilter::step(const DynamicsWorkspace& ws, const CpfInput& in, CpfOutput& out) {
  if (!active_) {
    if (!in.have_seed || in.seed_link < 0) {
      out = CpfOutput();
      return;
    }
    start(ws, in);
  } else {
    // Re-isolation: with particles on one link only, follow pseudoinversion
    // when it has settled on another link.
    reisolate_count_ =
        (!cfg_.neighbour_links && in.have_seed && in.seed_link != start_link_) ? reisolate_count_ + 1 : 0;
    if (reisolate_count_ >= kReisolateSamples) {
      reisolate_count_ = 0;
      start(ws, in);
    } else {
      pushSnapshot(ws, in, false);
    }
  }
  if (cfg_.neighbour_links) candidates_ |= in.candidates;
  const int end = std::min(num_particles_, cursor_ + cfg_.particles_per_cycle);
  for (int i = cursor_; i < end; ++i) moveAndWeigh(i);
  cursor_ = end;
  if (cursor_ >= num_particles_) {
    finishIteration(in);
    cursor_ = 0;
  }
  report(ws, in, out);
}

}  // namespace contact
