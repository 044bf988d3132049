#include "contact/pseudoinverse_estimator.hpp"

#include "contact/symmetric_eigenvalues.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace contact {
namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;
constexpr int kMaxHits = 32;
constexpr double kMaxForceGain = 20.0;    ///< a zero-pitch force at most this x the least-norm one
constexpr double kAlongTolerance = 1e-4;  ///< m: hits closer than this along the line count as one

/// Surface point closest to the line o + t d (d unit), by alternating
/// projections between the line and the mesh (converges in a few steps for
/// a line passing near a convex-ish link), from the line's point nearest
/// the last sample's answer where memory has one (else nearest the link
/// origin, o), which it then keeps.
bool closestToLine(const LinkSurfaces& s, int link, const Vec3& o, const Vec3& d, SurfacePoint* sp,
                   PinvMemory* memory) {
  const bool warm = memory != nullptr && memory->have[link];
  Vec3 x = warm ? Vec3(o + d * d.dot(memory->p_L[link] - o)) : o;
  int hint = warm ? memory->triangle[link] : -1;
  bool ok = false;
  for (int it = 0; it < 8; ++it) {
    // The last step's triangle is the hint (the same answer, sooner).
    if (!s.closestTouchablePoint(link, x, hint, sp)) break;
    ok = true;
    hint = sp->triangle;
    const Vec3 next = o + d * d.dot(sp->point - o);
    if ((next - x).norm() < 1e-7) break;
    x = next;
  }
  if (ok && memory != nullptr) {
    memory->have[link] = true;
    memory->p_L[link] = sp->point;
    memory->triangle[link] = sp->triangle;
  }
  return ok;
}

/// The first entering hit of the line o_L + t d_L (link frame) on the mesh:
/// on a touchable triangle if one is hit, else any; -1 if none.
int firstEntering(const LinkSurfaces& s, int link, const Vec3& o_L, const Vec3& d_L, LineHit* hits, int* count) {
  *count = s.intersectLine(link, o_L, d_L, hits, kMaxHits);
  for (int k = 0; k < *count; ++k)
    if (hits[k].entering && s.touchable(link, hits[k].triangle)) return k;
  for (int k = 0; k < *count; ++k)
    if (hits[k].entering) return k;
  return -1;
}

/// A link moved by five joints: the wrenches that explain r are w0 + a n,
/// n spanning the null space of J^T (r tells nothing along it), and the
/// least-norm w0 is in general no point force. A point force has zero pitch,
/// f . m = 0, a quadratic in a with up to two roots; each root's line of
/// action is a point-force explanation of r. Picks the root whose line enters
/// a touchable triangle of the link with the force nearest the inward normal
/// there (a push inside its friction cone rather than along the surface) and
/// writes its wrench to *w. False (w untouched) when no root's line does.
bool zeroPitchWrench(const LinkSurfaces& s, int link, const Pose& T, const Vec6& w0, const Vec6& n, Vec6* w) {
  const Vec3 f0 = w0.head<3>(), m0 = w0.tail<3>(), nf = n.head<3>(), nm = n.tail<3>();
  const double qa = nf.dot(nm), qb = f0.dot(nm) + nf.dot(m0), qc = f0.dot(m0);
  double roots[2];
  int nr = 0;
  const double scale = std::max({std::abs(qa), std::abs(qb), std::abs(qc)});
  if (!(scale > 0.0)) return false;
  if (std::abs(qa) > 1e-12 * scale) {
    const double disc = qb * qb - 4.0 * qa * qc;
    if (disc < 0.0) return false;
    // The numerically stable pair of roots.
    const double q = -0.5 * (qb + std::copysign(std::sqrt(disc), qb));
    roots[nr++] = q / qa;
    if (q != 0.0) roots[nr++] = qc / q;
  } else if (std::abs(qb) > 0.0) {
    roots[nr++] = -qc / qb;
  }
  double best = -2.0;
  for (int k = 0; k < nr; ++k) {
    const Vec6 wk = w0 + roots[k] * n;
    const Vec3 f = wk.head<3>();
    const double fn = f.norm();
    // A root far out along n (a family that is nearly a pure moment) is no
    // push: the point forces of the tests need at most 5 x the least-norm force.
    if (!(fn > 0.0) || fn > kMaxForceGain * f0.norm()) continue;
    const Vec3 p_line = f.cross(Vec3(wk.tail<3>())) / (fn * fn);
    const Vec3 d_L = T.R.transpose() * (f / fn);
    LineHit hits[kMaxHits];
    int nh = 0;
    const int pick = firstEntering(s, link, T.R.transpose() * p_line, d_L, hits, &nh);
    if (pick < 0 || !s.touchable(link, hits[pick].triangle)) continue;
    const double along = -hits[pick].normal.dot(d_L);  // cosine to the inward normal
    if (along > best) {
      best = along;
      *w = wk;
    }
  }
  return best > -2.0;
}

/// Rank and condition number of J from lam, the eigenvalues of A = J J^T
/// (the squared singular values), ascending, >= 0.
void rankAndConditionOf(const Vec6& lam, const PinvConfig& cfg, PinvResult& out) {
  const double smax = std::sqrt(lam[5]);
  const double smin = std::sqrt(lam[0]);
  out.condition_number = smin > smax / cfg.max_condition ? smax / smin : cfg.max_condition;
  out.rank = 0;
  for (int k = 0; k < 6; ++k)
    if (std::sqrt(lam[k]) > cfg.rank_tolerance * smax) ++out.rank;
}

/// The same from A; *lam its eigenvalues, ascending, >= 0 (the fixed-size
/// routine, Eigen's decomposition where it declines).
void rankAndCondition(const Mat6& A, const PinvConfig& cfg, PinvResult& out, Vec6* lam) {
  if (!symmetricEigenvalues6(A, lam)) {
    const Eigen::SelfAdjointEigenSolver<Mat6> es(A, Eigen::EigenvaluesOnly);
    *lam = es.eigenvalues();
  }
  *lam = lam->cwiseMax(0.0);
  rankAndConditionOf(*lam, cfg, out);
}

/// True where the Cholesky factor G = L L^T of a K x K Gram matrix (A = J J^T,
/// or J_k^T J_k for a link moved by k < 6 joints) proves every singular value
/// of J above rank_tolerance sigma_max: lambda_min = 1 / |G^-1|_2 >=
/// 1 / |L^-1|_F^2 and lambda_max <= trace G, with a factor 2 to spare (far
/// above the eigenvalues' rounding).  L^-1 by forward substitution.
template <int K>
bool certainlyFullRank(const Eigen::Matrix<double, K, K>& G, const Eigen::LLT<Eigen::Matrix<double, K, K>>& llt,
                       const PinvConfig& cfg) {
  const Eigen::Matrix<double, K, K>& L = llt.matrixLLT();  // lower triangle: L
  double X[K][K] = {};                                     // L^-1, lower triangular
  double norm2 = 0.0;
  for (int c = 0; c < K; ++c) {
    X[c][c] = 1.0 / L(c, c);
    norm2 += X[c][c] * X[c][c];
    for (int i = c + 1; i < K; ++i) {
      double sum = 0.0;
      for (int k = c; k < i; ++k) sum += L(i, k) * X[k][c];
      X[i][c] = -sum / L(i, i);
      norm2 += X[i][c] * X[i][c];
    }
  }
  const double tol2 = cfg.rank_tolerance * cfg.rank_tolerance;
  return std::isfinite(norm2) && 1.0 > 2.0 * tol2 * G.trace() * norm2;
}

/// A link moved by K < 6 joints: J's other columns are zero, so J J^T has
/// rank K at most and its six eigenvalues hold 6 - K zeros in rounding.  The
/// least-norm wrench of J^T w = r is then J_K (J_K^T J_K)^-1 r_K, by a K x K
/// Cholesky instead of the 6 x 6 eigen-decomposition (the same wrench to
/// ~cond eps), where certainlyFullRank proves J_K of full column rank, i.e.
/// rank K (the structural zeros are exact; the decomposition's rounding
/// of them, ~eps^(1/2) sigma_max, is far below any rank_tolerance of use).
/// With K = 5, *null gets the unit direction spanning the null space of J^T
/// (the largest column of I - J_K G^-1 J_K^T).  False (nothing written) when
/// the rank is not certain.
template <int K>
bool gramWrench(const Mat6N& J, const VecN& r, const PinvConfig& cfg, Vec6* w, Vec6* null) {
  using MatK = Eigen::Matrix<double, K, K>;
  const Eigen::Matrix<double, 6, K> Jk = J.template leftCols<K>();
  const MatK G = Jk.transpose() * Jk;
  const Eigen::LLT<MatK> llt(G);
  if (llt.info() != Eigen::Success || !certainlyFullRank<K>(G, llt, cfg)) return false;
  *w = Jk * llt.solve(r.template head<K>());
  if (K == 5) {
    const Mat6 P = Mat6::Identity() - Jk * llt.solve(Jk.transpose());
    int c = 0;
    for (int k = 1; k < 6; ++k)
      if (P.col(k).squaredNorm() > P.col(c).squaredNorm()) c = k;
    *null = P.col(c).normalized();
  }
  return true;
}

/// gramWrench for the k joints that move the link (k < 6).
bool gramWrenchOf(int k, const Mat6N& J, const VecN& r, const PinvConfig& cfg, Vec6* w, Vec6* null) {
  switch (k) {
    case 1:
      return gramWrench<1>(J, r, cfg, w, null);
    case 2:
      return gramWrench<2>(J, r, cfg, w, null);
    case 3:
      return gramWrench<3>(J, r, cfg, w, null);
    case 4:
      return gramWrench<4>(J, r, cfg, w, null);
    case 5:
      return gramWrench<5>(J, r, cfg, w, null);
    default:
      return false;
  }
}

/// The wrench (f; m) = (J^T)^# r by J J^T: by Cholesky where the full rank
/// is certain, else by its eigen-decomposition (rank and condition number
/// from its eigenvalues); with defer_condition the certain full rank leaves
/// the condition number out (*deferred true).
void solveByDecomposition(const LinkSurfaces& surfaces, const PinvConfig& cfg, const DynamicsWorkspace& ws,
                          const Mat6N& J, const VecN& r, int link, bool defer_condition, PinvResult& out,
                          bool* deferred, Vec6* w) {
  const Mat6 A = J * J.transpose();
  const Vec6 Jr = J * r;
  // Full rank (sigma_min > rank_tolerance sigma_max, so A's condition is
  // below 1 / rank_tolerance^2): no direction is dropped and the truncated
  // pseudoinverse is A^-1 J r, by Cholesky (to ~cond(A) eps of the
  // decomposition's answer); otherwise the decomposition drops the small ones.
  const Eigen::LLT<Mat6> llt(A);
  const bool factored = llt.info() == Eigen::Success;
  if (defer_condition && factored && certainlyFullRank<6>(A, llt, cfg)) {
    out.rank = 6;
    *w = llt.solve(Jr);
    *deferred = true;
    return;
  }
  Vec6 lam;
  if (factored) {
    rankAndCondition(A, cfg, out, &lam);
    if (out.rank == 6) {
      *w = llt.solve(Jr);
      return;
    }
  }
  // Rank-deficient, or not positive definite: the decomposition answers
  // whatever the rank; rank and condition from its own eigenvalues, so that
  // the directions kept are those its vectors span.
  const Eigen::SelfAdjointEigenSolver<Mat6> es(A);
  lam = es.eigenvalues().cwiseMax(0.0);
  rankAndConditionOf(lam, cfg, out);
  const double smax = std::sqrt(lam[5]);
  const Vec6 y = es.eigenvectors().transpose() * Jr;
  Vec6 z = Vec6::Zero();
  for (int k = 0; k < 6; ++k)
    if (std::sqrt(lam[k]) > cfg.rank_tolerance * smax) z[k] = y[k] / lam[k];
  *w = es.eigenvectors() * z;
  // A one-dimensional null space (a link moved by five joints, or six at
  // a singularity): the point-force explanation, not the least-norm one.
  if (out.rank == 5 && surfaces.hasSurface(link))
    zeroPitchWrench(surfaces, link, ws.T_B_L[link], Vec6(*w), Vec6(es.eigenvectors().col(0)), w);
}

/// pseudoinverseOnLink; with defer_condition, where a full rank is certain
/// (certainlyFullRank), the eigenvalues and so the condition number are left
/// out (*deferred true): pseudoinverseEstimate needs them only for the link
/// it reports.
void onLink(const RobotModel& model, const LinkSurfaces& surfaces, const PinvConfig& cfg, const DynamicsWorkspace& ws,
            const VecN& r, int link, bool defer_condition, PinvMemory* memory, PinvResult& out, bool* deferred) {
  out = PinvResult();
  out.link = link;
  *deferred = false;
  Mat6N J;
  linkJacobian(model, ws, link, J);
  // (J^T)^# = (J J^T)^# J; the eigenvalues of J J^T are the squared singular values.
  const int k = std::min(link + 1, static_cast<int>(r.size()));  // the joints that move the link
  Vec6 w, null;
  if (k < 6 && gramWrenchOf(k, J, r, cfg, &w, &null)) {
    // Rank k beyond doubt: the least-norm wrench from the k x k system.
    out.rank = k;
    if (k == 5 && surfaces.hasSurface(link)) zeroPitchWrench(surfaces, link, ws.T_B_L[link], Vec6(w), null, &w);
  } else {
    solveByDecomposition(surfaces, cfg, ws, J, r, link, defer_condition, out, deferred, &w);
  }
  if (k < 6) out.condition_number = cfg.max_condition;  // sigma_6 of J is exactly zero
  out.f_B = w.head<3>();
  out.m_B = w.tail<3>();
  const double fn = out.f_B.norm();
  if (!(fn > cfg.min_force) || !surfaces.hasSurface(link)) return;

  out.p_line_B = out.f_B.cross(out.m_B) / (fn * fn);  // eq. 6
  const Pose& T = ws.T_B_L[link];
  const Vec3 o_L = T.R.transpose() * out.p_line_B;  // relative to the link origin = link frame
  const Vec3 d_L = T.R.transpose() * (out.f_B / fn);
  LineHit hits[kMaxHits];
  int nh = 0;
  const int pick = firstEntering(surfaces, link, o_L, d_L, hits, &nh);
  if (pick >= 0) {
    out.p_L = hits[pick].point;
    out.normal_L = hits[pick].normal;
    out.on_line = true;
  } else {
    SurfacePoint sp;
    if (!closestToLine(surfaces, link, o_L, d_L, &sp, memory)) return;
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
  onLink(model, surfaces, cfg, ws, r, link, false, nullptr, out, &deferred);
}

void pseudoinverseEstimate(const RobotModel& model, const LinkSurfaces& surfaces, const PinvConfig& cfg,
                           const DynamicsWorkspace& ws, const VecN& r, unsigned candidates, PinvResult& out,
                           PinvMemory* memory) {
  out = PinvResult();
  PinvResult results[kMaxJoints];
  bool deferred[kMaxJoints] = {};
  double best = INFINITY;
  int best_b = -1;  // the most proximal of the best fits
  for (int b = 0; b < model.n(); ++b) {
    if (!(candidates & (1u << b))) continue;
    onLink(model, surfaces, cfg, ws, r, b, true, memory, results[b], &deferred[b]);
    if (results[b].valid && results[b].fit_error < best) {
      best = results[b].fit_error;
      best_b = b;
    }
  }
  // Among the fits within the tie tolerance of the best: the surface the push
  // meets first along its line of action (a push from outside enters the
  // robot where it touches it; a hit further along the line lies behind
  // that surface, e.g. a push on the flange's face along the last axis also
  // "meets" the wrist behind it), then the most proximal link.
  const Vec3 u = best_b >= 0 ? results[best_b].f_B.normalized() : Vec3(Vec3::Zero());
  int pick = -1;
  for (int b = 0; b < model.n(); ++b) {
    if (!(candidates & (1u << b))) continue;
    const PinvResult& rb = results[b];
    if (!rb.valid || rb.fit_error > best + cfg.tie_tolerance) continue;
    if (pick < 0) {
      pick = b;
      continue;
    }
    const PinvResult& rp = results[pick];
    if (rb.on_line != rp.on_line) {
      if (rb.on_line) pick = b;
      continue;
    }
    if (!rb.on_line) continue;
    if (rb.p_B.dot(u) < rp.p_B.dot(u) - kAlongTolerance) pick = b;
  }
  // Nothing located: the most proximal candidate's wrench, invalid.
  for (int b = 0; b < model.n() && pick < 0; ++b)
    if (candidates & (1u << b)) pick = b;
  if (pick < 0) return;
  out = results[pick];
  if (deferred[pick]) {  // its condition number, as pseudoinverseOnLink gives it
    Mat6N J;
    linkJacobian(model, ws, pick, J);
    Vec6 lam;
    rankAndCondition(J * J.transpose(), cfg, out, &lam);
    out.rank = 6;  // certain (certainlyFullRank)
  }
}

}  // namespace contact
