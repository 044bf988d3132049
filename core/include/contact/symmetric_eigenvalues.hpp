#pragma once
/// \file symmetric_eigenvalues.hpp
/// Eigenvalues of a symmetric 6 x 6 matrix, for the condition number that
/// pseudoinversion reports every sample: Householder reduction to
/// tridiagonal form, then implicit symmetric QR steps with Wilkinson's shift
/// (Golub and Van Loan, Matrix Computations, 8.3), values only.  A fixed-size
/// routine of about 2,000 instructions where Eigen's SelfAdjointEigenSolver
/// takes about 9,000; the test checks it against Eigen.  Both are backward
/// stable: each eigenvalue within a few eps |A|_F of the exact one.

#include "contact/types.hpp"

namespace contact {

/// The eigenvalues of the symmetric A (its lower triangle is read),
/// ascending, in *lam.  False (nothing written) if A is not finite or the
/// iteration does not converge in 30 steps per eigenvalue (not seen).
bool symmetricEigenvalues6(const Eigen::Matrix<double, 6, 6>& A, Vec6* lam);

}  // namespace contact
