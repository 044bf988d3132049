#include "contact/symmetric_eigenvalues.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace contact {

bool symmetricEigenvalues6(const Eigen::Matrix<double, 6, 6>& A, Vec6* lam) {
  constexpr int n = 6;
  double m[n][n];
  for (int j = 0; j < n; ++j)
    for (int i = j; i < n; ++i) {
      if (!std::isfinite(A(i, j))) return false;
      m[i][j] = m[j][i] = A(i, j);
    }

  // 1. Householder: for column k, H = I - beta v v^T on rows and columns
  // k+1.. maps the column's part below the diagonal onto alpha e_1; the
  // trailing block becomes H B H = B - v w^T - w v^T with p = beta B v,
  // w = p - (beta / 2) (v . p) v.
  double diag[n], off[n] = {};  // off[k]: entry (k+1, k)
  for (int k = 0; k + 2 < n; ++k) {
    double norm2 = 0.0;
    for (int i = k + 1; i < n; ++i) norm2 += m[i][k] * m[i][k];
    if (norm2 == 0.0) {
      off[k] = 0.0;
      continue;
    }
    const double x0 = m[k + 1][k];
    const double alpha = x0 >= 0.0 ? -std::sqrt(norm2) : std::sqrt(norm2);
    double v[n] = {};
    for (int i = k + 1; i < n; ++i) v[i] = m[i][k];
    v[k + 1] -= alpha;
    const double vv = norm2 - 2.0 * alpha * x0 + alpha * alpha;  // |x - alpha e_1|^2
    const double beta = 2.0 / vv;
    double p[n] = {};
    double vp = 0.0;
    for (int i = k + 1; i < n; ++i) {
      double s = 0.0;
      for (int j = k + 1; j < n; ++j) s += m[i][j] * v[j];
      p[i] = beta * s;
      vp += v[i] * p[i];
    }
    const double half = 0.5 * beta * vp;
    for (int i = k + 1; i < n; ++i) p[i] -= half * v[i];  // w
    for (int i = k + 1; i < n; ++i)
      for (int j = k + 1; j <= i; ++j) m[i][j] = m[j][i] = m[i][j] - v[i] * p[j] - p[i] * v[j];
    off[k] = alpha;
  }
  off[n - 2] = m[n - 1][n - 2];
  for (int i = 0; i < n; ++i) diag[i] = m[i][i];

  // 2. Implicit QR steps on the unreduced block [lo, hi], Wilkinson's shift
  // (the eigenvalue of the trailing 2 x 2 nearer its last entry); an
  // off-diagonal entry below eps times its neighbours is a split.
  constexpr double eps = std::numeric_limits<double>::epsilon();
  int hi = n - 1, steps = 0;
  while (hi > 0) {
    if (std::abs(off[hi - 1]) <= eps * (std::abs(diag[hi - 1]) + std::abs(diag[hi]))) {
      off[hi - 1] = 0.0;
      --hi;
      continue;
    }
    if (++steps > 30 * n) return false;
    int lo = hi - 1;
    while (lo > 0 && std::abs(off[lo - 1]) > eps * (std::abs(diag[lo - 1]) + std::abs(diag[lo]))) --lo;
    const double d = 0.5 * (diag[hi - 1] - diag[hi]);
    const double b2 = off[hi - 1] * off[hi - 1];
    const double root = std::sqrt(d * d + b2);
    const double mu = diag[hi] - b2 / (d + (d >= 0.0 ? root : -root));
    // The rotation in the plane (k, k+1) that zeroes z against x (at k = lo
    // the shifted first column, after that the bulge at (k+1, k-1)).
    double x = diag[lo] - mu, z = off[lo];
    for (int k = lo; k < hi; ++k) {
      const double r = std::sqrt(x * x + z * z);
      const double c = r > 0.0 ? x / r : 1.0, s = r > 0.0 ? z / r : 0.0;
      if (k > lo) off[k - 1] = r;
      const double a0 = diag[k], a1 = diag[k + 1], t = off[k];
      diag[k] = c * c * a0 + 2.0 * c * s * t + s * s * a1;
      diag[k + 1] = s * s * a0 - 2.0 * c * s * t + c * c * a1;
      off[k] = c * s * (a1 - a0) + (c * c - s * s) * t;
      if (k + 1 < hi) {
        x = off[k];
        z = s * off[k + 1];  // the bulge at (k+2, k)
        off[k + 1] *= c;
      }
    }
  }
  std::sort(diag, diag + n);
  for (int i = 0; i < n; ++i) (*lam)[i] = diag[i];
  return true;
}

}  // namespace contact
