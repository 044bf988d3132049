#include "contact/pseudoinverse_estimator.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace contact {
namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;
constexpr int kMaxHits = 32;

/// Surface point closest to the line o + t d (d unit), by alternating
/// projections between the line and the mesh (converges in a few steps for
/// a line passing near a convex-ish link).
bool closestToLine(const LinkSurfaces& s, int link, const Vec3& o, const Vec3& d, SurfacePoint* sp) {
  Vec3 x = o;
  bool ok = false;
  for (int it = 0; it < 8; ++it) {
    // The last step's triangle is the hint (the same answer, sooner).
    if (!s.closestTouchablePoint(link, x, ok ? sp->triangle : -1, sp)) return ok;
    ok = true;
    const Vec3 next = o + d * d.dot(sp->point - o);
    if ((next - x).norm() < 1e-7) break;
    x = next;
  }
  return ok;
}

}  // namespace

void pseudoinverseOnLink(const RobotModel& model, const LinkSurfaces& surfaces, const PinvConfig& cfg,
                         const DynamicsWorkspace& ws, const VecN& r, int link, PinvResult& out) {
  out = PinvResult();
  out.link = link;
  Mat6N J;
  linkJacobian(model, ws, link, J);
  // (J^T)^# = (J J^T)^# J; the eigenvalues of J J^T are the squared singular values.
  const Mat6 A = J * J.transpose();
  // The eigenvalues alone first (the same tridiagonalisation and QR steps
  // as with the vectors, so the same values): the rank and the condition.
  Eigen::SelfAdjointEigenSolver<Mat6> es(A, Eigen::EigenvaluesOnly);
  const Vec6 lam = es.eigenvalues().cwiseMax(0.0);  // ascending
  const double smax = std::sqrt(lam[5]);
  const double smin = std::sqrt(lam[0]);
  out.condition_number = smin > smax / cfg.max_condition ? smax / smin : cfg.max_condition;
  for (int k = 0; k < 6; ++k)
    if (std::sqrt(lam[k]) > cfg.rank_tolerance * smax) ++out.rank;
  const Vec6 Jr = J * r;
  Vec6 w;
  // Full rank (sigma_min > rank_tolerance sigma_max, so A's condition is
  // below 1 / rank_tolerance^2): no direction is dropped and the truncated
  // pseudoinverse is A^-1 J r, by Cholesky (to ~cond(A) eps of the
  // decomposition's answer); otherwise the decomposition drops the small ones.
  Eigen::LLT<Mat6> llt;
  if (out.rank == 6) llt.compute(A);
  if (out.rank == 6 && llt.info() == Eigen::Success) {
    w = llt.solve(Jr);
  } else {
    es.compute(A);
    const Vec6 y = es.eigenvectors().transpose() * Jr;
    Vec6 z = Vec6::Zero();
    for (int k = 0; k < 6; ++k)
      if (std::sqrt(lam[k]) > cfg.rank_tolerance * smax) z[k] = y[k] / lam[k];
    w = es.eigenvectors() * z;
  }
  out.f_B = w.head<3>();
  out.m_B = w.tail<3>();
  const double fn = out.f_B.norm();
  if (!(fn > cfg.min_force) || !surfaces.hasSurface(link)) return;

  out.p_line_B = out.f_B.cross(out.m_B) / (fn * fn);  // eq. 6
  const Pose& T = ws.T_B_L[link];
  const Vec3 o_L = T.R.transpose() * out.p_line_B;  // relative to the link origin = link frame
  const Vec3 d_L = T.R.transpose() * (out.f_B / fn);
  LineHit hits[kMaxHits];
  const int nh = surfaces.intersectLine(link, o_L, d_L, hits, kMaxHits);
  int pick = -1;
  for (int k = 0; k < nh; ++k) {
    if (hits[k].entering && surfaces.touchable(link, hits[k].triangle)) {
      pick = k;
      break;
    }
  }
  if (pick < 0)
    for (int k = 0; k < nh && pick < 0; ++k)
      if (hits[k].entering) pick = k;
  if (pick >= 0) {
    out.p_L = hits[pick].point;
    out.normal_L = hits[pick].normal;
    out.on_line = true;
  } else {
    SurfacePoint sp;
    if (!closestToLine(surfaces, link, o_L, d_L, &sp)) return;
    out.p_L = sp.point;
    out.normal_L = sp.normal;
  }
  out.p_B = T * out.p_L;
  Mat3N Jc;
  pointJacobian(model, ws, link, out.p_B, Jc);
  out.fit_error = (r - Jc.transpose() * out.f_B).norm();
  out.valid = true;
}

void pseudoinverseEstimate(const RobotModel& model, const LinkSurfaces& surfaces, const PinvConfig& cfg,
                           const DynamicsWorkspace& ws, const VecN& r, unsigned candidates, PinvResult& out) {
  out = PinvResult();
  PinvResult results[kMaxJoints];
  double best = INFINITY;
  for (int b = 0; b < model.n(); ++b) {
    if (!(candidates & (1u << b))) continue;
    pseudoinverseOnLink(model, surfaces, cfg, ws, r, b, results[b]);
    if (results[b].valid) best = std::min(best, results[b].fit_error);
  }
  for (int b = 0; b < model.n(); ++b) {
    if (!(candidates & (1u << b))) continue;
    if (results[b].valid && results[b].fit_error <= best + cfg.tie_tolerance) {
      out = results[b];
      return;
    }
  }
  // Nothing located: report the most proximal candidate's wrench, invalid.
  for (int b = 0; b < model.n(); ++b)
    if (candidates & (1u << b)) {
      out = results[b];
      return;
    }
}

}  // namespace contact
