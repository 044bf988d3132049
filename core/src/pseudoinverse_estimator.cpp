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

/// Rank and condition number of J from the eigenvalues of A = J J^T (the
/// squared singular values); *lam the eigenvalues, ascending, >= 0.
void rankAndCondition(const Mat6& A, const PinvConfig& cfg, PinvResult& out, Vec6* lam) {
  // The eigenvalues alone (the same tridiagonalisation and QR steps as with
  // the vectors, so the same values).
  const Eigen::SelfAdjointEigenSolver<Mat6> es(A, Eigen::EigenvaluesOnly);
  *lam = es.eigenvalues().cwiseMax(0.0);
  const double smax = std::sqrt((*lam)[5]);
  const double smin = std::sqrt((*lam)[0]);
  out.condition_number = smin > smax / cfg.max_condition ? smax / smin : cfg.max_condition;
  out.rank = 0;
  for (int k = 0; k < 6; ++k)
    if (std::sqrt((*lam)[k]) > cfg.rank_tolerance * smax) ++out.rank;
}

/// True where A's Cholesky factor A = L L^T proves every singular value of J
/// above rank_tolerance sigma_max: lambda_min = 1 / |A^-1|_2 >= 1 / |L^-1|_F^2
/// and lambda_max <= trace A, with a factor 2 to spare (far above the
/// eigenvalues' rounding).  L^-1 by forward substitution (21 entries).
bool certainlyFullRank(const Mat6& A, const Eigen::LLT<Mat6>& llt, const PinvConfig& cfg) {
  const Mat6& L = llt.matrixLLT();  // lower triangle: L
  double X[6][6] = {};              // L^-1, lower triangular
  double norm2 = 0.0;
  for (int c = 0; c < 6; ++c) {
    X[c][c] = 1.0 / L(c, c);
    norm2 += X[c][c] * X[c][c];
    for (int i = c + 1; i < 6; ++i) {
      double sum = 0.0;
      for (int k = c; k < i; ++k) sum += L(i, k) * X[k][c];
      X[i][c] = -sum / L(i, i);
      norm2 += X[i][c] * X[i][c];
    }
  }
  const double tol2 = cfg.rank_tolerance * cfg.rank_tolerance;
  return std::isfinite(norm2) && 1.0 > 2.0 * tol2 * A.trace() * norm2;
}

/// pseudoinverseOnLink; with defer_condition, where a full rank is certain
/// (certainlyFullRank), the eigenvalues and so the condition number are left
/// out (*deferred true): pseudoinverseEstimate needs them only for the link
/// it reports.
void onLink(const RobotModel& model, const LinkSurfaces& surfaces, const PinvConfig& cfg, const DynamicsWorkspace& ws,
            const VecN& r, int link, bool defer_condition, PinvResult& out, bool* deferred) {
  out = PinvResult();
  out.link = link;
  *deferred = false;
  Mat6N J;
  linkJacobian(model, ws, link, J);
  // (J^T)^# = (J J^T)^# J; the eigenvalues of J J^T are the squared singular values.
  const Mat6 A = J * J.transpose();
  const Vec6 Jr = J * r;
  // Full rank (sigma_min > rank_tolerance sigma_max, so A's condition is
  // below 1 / rank_tolerance^2): no direction is dropped and the truncated
  // pseudoinverse is A^-1 J r, by Cholesky (to ~cond(A) eps of the
  // decomposition's answer); otherwise the decomposition drops the small ones.
  const Eigen::LLT<Mat6> llt(A);
  const bool factored = llt.info() == Eigen::Success;
  Vec6 w;
  if (defer_condition && factored && certainlyFullRank(A, llt, cfg)) {
    out.rank = 6;
    w = llt.solve(Jr);
    *deferred = true;
  } else {
    Vec6 lam;
    rankAndCondition(A, cfg, out, &lam);
    if (out.rank == 6 && factored) {
      w = llt.solve(Jr);
    } else {
      const Eigen::SelfAdjointEigenSolver<Mat6> es(A);
      const double smax = std::sqrt(lam[5]);
      const Vec6 y = es.eigenvectors().transpose() * Jr;
      Vec6 z = Vec6::Zero();
      for (int k = 0; k < 6; ++k)
        if (std::sqrt(lam[k]) > cfg.rank_tolerance * smax) z[k] = y[k] / lam[k];
      w = es.eigenvectors() * z;
    }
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

}  // namespace

void pseudoinverseOnLink(const RobotModel& model, const LinkSurfaces& surfaces, const PinvConfig& cfg,
                         const DynamicsWorkspace& ws, const VecN& r, int link, PinvResult& out) {
  bool deferred = false;
  onLink(model, surfaces, cfg, ws, r, link, false, out, &deferred);
}

void pseudoinverseEstimate(const RobotModel& model, const LinkSurfaces& surfaces, const PinvConfig& cfg,
                           const DynamicsWorkspace& ws, const VecN& r, unsigned candidates, PinvResult& out) {
  out = PinvResult();
  PinvResult results[kMaxJoints];
  bool deferred[kMaxJoints] = {};
  double best = INFINITY;
  for (int b = 0; b < model.n(); ++b) {
    if (!(candidates & (1u << b))) continue;
    onLink(model, surfaces, cfg, ws, r, b, true, results[b], &deferred[b]);
    if (results[b].valid) best = std::min(best, results[b].fit_error);
  }
  // The reported link: the most proximal fit within tie_tolerance of the
  // best, else (nothing located) the most proximal candidate's wrench, invalid.
  int pick = -1;
  for (int b = 0; b < model.n() && pick < 0; ++b)
    if ((candidates & (1u << b)) && results[b].valid && results[b].fit_error <= best + cfg.tie_tolerance) pick = b;
  for (int b = 0; b < model.n() && pick < 0; ++b)
    if (candidates & (1u << b)) pick = b;
  if (pick < 0) return;
  out = results[pick];
  if (deferred[pick]) {  // its condition number, as pseudoinverseOnLink gives it
    Mat6N J;
    linkJacobian(model, ws, pick, J);
    Vec6 lam;
    rankAndCondition(J * J.transpose(), cfg, out, &lam);  // rank 6 again (certainlyFullRank)
  }
}

}  // namespace contact
