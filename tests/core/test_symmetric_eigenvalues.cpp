// The fixed-size 6 x 6 symmetric eigenvalue routine against Eigen's
// SelfAdjointEigenSolver: definite, indefinite, rank-deficient, repeated and
// badly scaled matrices.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdint>
#include <limits>

#include "contact/symmetric_eigenvalues.hpp"
#include "test_support.hpp"

namespace contact {
namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;

using testing::Lcg;

/// Q diag(lam) Q^T with a random orthogonal Q (QR of a random matrix).
Mat6 withEigenvalues(const Vec6& lam, Lcg& u) {
  Mat6 X;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) X(i, j) = u.symmetric();
  const Mat6 Q = Eigen::HouseholderQR<Mat6>(X).householderQ();
  const Mat6 A = Q * lam.asDiagonal() * Q.transpose();
  return 0.5 * (A + A.transpose());
}

/// Ours against Eigen's: each eigenvalue within tol |A|_F.
void expectAgrees(const Mat6& A, double tol, const char* what, int k) {
  Vec6 got;
  ASSERT_TRUE(symmetricEigenvalues6(A, &got)) << what << " " << k;
  const Vec6 ref = Eigen::SelfAdjointEigenSolver<Mat6>(A, Eigen::EigenvaluesOnly).eigenvalues();
  const double scale = A.norm();
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(got[i], ref[i], tol * scale) << what << " " << k << " eigenvalue " << i;
    if (i > 0) {
      EXPECT_LE(got[i - 1], got[i]) << what << " " << k << ": ascending";
    }
  }
}

TEST(SymmetricEigenvalues6, AgreesWithEigenOnRandomMatrices) {
  Lcg u(12345);
  for (int k = 0; k < 300; ++k) {
    Mat6 X;
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) X(i, j) = u.symmetric();
    expectAgrees(0.5 * (X + X.transpose()), 1e-14, "indefinite", k);
    expectAgrees(X * X.transpose(), 1e-14, "definite", k);
    // Gram matrices of 6 x r, as J J^T of a link moved by r joints.
    const int r = 1 + k % 6;
    const Eigen::MatrixXd J = X.leftCols(r);
    expectAgrees(J * J.transpose(), 1e-14, "rank-deficient", k);
  }
}

TEST(SymmetricEigenvalues6, RecoversPrescribedSpectra) {
  Lcg u(12345);
  const Vec6 spectra[] = {
      (Vec6() << 1, 2, 3, 4, 5, 6).finished(),
      (Vec6() << 1, 1, 1, 1, 1, 1).finished(),               // all equal
      (Vec6() << 0, 0, 0, 2, 2, 7).finished(),               // repeated, zeros
      (Vec6() << -3, -3, 1e-9, 1, 1, 1).finished(),          // clustered, indefinite
      (Vec6() << 1e-12, 1e-6, 1, 1e3, 1e6, 1e9).finished(),  // graded
  };
  for (int s = 0; s < 5; ++s)
    for (double scale : {1e-8, 1.0, 1e8})
      for (int k = 0; k < 20; ++k) {
        const Vec6 lam = scale * spectra[s];
        const Mat6 A = withEigenvalues(lam, u);
        Vec6 got;
        ASSERT_TRUE(symmetricEigenvalues6(A, &got));
        const double tol = 1e-14 * A.norm();
        for (int i = 0; i < 6; ++i)
          EXPECT_NEAR(got[i], lam[i], tol + 1e-15 * lam.cwiseAbs().maxCoeff()) << s << " " << i;
        expectAgrees(A, 1e-14, "prescribed", s);
      }
}

TEST(SymmetricEigenvalues6, DiagonalZeroAndNonFinite) {
  Mat6 D = Mat6::Zero();
  D.diagonal() << 5, -1, 3, 0, 2, 2;
  Vec6 got;
  ASSERT_TRUE(symmetricEigenvalues6(D, &got));
  EXPECT_EQ(got, (Vec6() << -1, 0, 2, 2, 3, 5).finished());
  ASSERT_TRUE(symmetricEigenvalues6(Mat6::Zero(), &got));
  EXPECT_EQ(got, Vec6::Zero());
  Mat6 bad = Mat6::Identity();
  bad(4, 1) = std::numeric_limits<double>::quiet_NaN();
  got.setConstant(7.0);
  EXPECT_FALSE(symmetricEigenvalues6(bad, &got));
  EXPECT_EQ(got, Vec6::Constant(7.0));  // untouched
  bad(4, 1) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(symmetricEigenvalues6(bad, &got));
}

}  // namespace
}  // namespace contact
