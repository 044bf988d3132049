// Pseudoinversion (eqs. 4-7) against exact wrenches.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>
#include <cstdint>

#include "contact/pseudoinverse_estimator.hpp"
#include "test_support.hpp"

namespace contact {
namespace {

class PinvTest : public ::testing::Test {
 protected:
  PinvTest() : model_(loadUrdf(testing::kLwrUrdf)), surfaces_(model_), ws_(model_) {
    VecN q(7);
    q << 0.1, 0.3, -0.2, 1.6, 0.2, 0.4, 0.8;
    forwardKinematics(model_, q, ws_);
  }
  /// Exact residual for a force pushing into the surface at the point
  /// nearest p_L on link b; returns the surface point.
  VecN torques(int b, const Vec3& p_L, double tilt, SurfacePoint* sp, Vec3* f_B) {
    surfaces_.closestTouchablePoint(b, p_L, sp);
    const Mat3& R = ws_.T_B_L[b].R;
    const Vec3 n_B = R * sp->normal;
    const Vec3 side = n_B.unitOrthogonal();
    *f_B = 20.0 * (-n_B * std::cos(tilt) + side * std::sin(tilt));
    Mat3N J;
    pointJacobian(model_, ws_, b, ws_.T_B_L[b] * sp->point, J);
    return J.transpose() * *f_B;
  }
  RobotModel model_;
  LinkSurfaces surfaces_;
  DynamicsWorkspace ws_;
  PinvConfig cfg_;
};

TEST_F(PinvTest, RecoversPointAndForceOnTheFullRankWrist) {
  for (int b : {5, 6}) {
    SurfacePoint sp;
    Vec3 f;
    const VecN r = torques(b, Vec3(-0.05, -0.05, -0.02), 0.4, &sp, &f);
    PinvResult out;
    pseudoinverseOnLink(model_, surfaces_, cfg_, ws_, r, b, out);
    ASSERT_TRUE(out.valid) << "link " << b + 1;
    EXPECT_TRUE(out.on_line);
    EXPECT_LT((out.f_B - f).norm(), 1e-9 * f.norm());
    EXPECT_LT((out.p_L - sp.point).norm(), 1e-9);
    EXPECT_LT(out.fit_error, 1e-9);
    EXPECT_EQ(out.rank, 6);
    EXPECT_LT(out.condition_number, 1e3);
  }
}

// The wrench against a truncated SVD pseudoinverse of J^T (Eigen's
// JacobiSVD, the definition): the Cholesky path on full-rank links and the
// eigen-decomposition on the rank-deficient ones give it to 1e-9, with the
// same rank and condition number, over poses and random residuals.
TEST_F(PinvTest, TheWrenchIsTheTruncatedSvdPseudoinverse) {
  testing::Lcg lcg(99);
  auto uniform = [&lcg]() { return lcg.symmetric(); };
  int full = 0, deficient = 0;
  for (int pose = 0; pose < 20; ++pose) {
    VecN q(7);
    for (int j = 0; j < 7; ++j) q[j] = 2.0 * uniform();
    forwardKinematics(model_, q, ws_);
    for (int b = 0; b < 7; ++b) {
      VecN r(7);
      for (int j = 0; j < 7; ++j) r[j] = 10.0 * uniform();
      PinvResult out;
      pseudoinverseOnLink(model_, surfaces_, cfg_, ws_, r, b, out);
      Mat6N J;
      linkJacobian(model_, ws_, b, J);
      const Eigen::MatrixXd Jt = J.transpose();
      Eigen::JacobiSVD<Eigen::MatrixXd> svd(Jt, Eigen::ComputeThinU | Eigen::ComputeThinV);
      const Eigen::VectorXd sv = svd.singularValues();  // descending
      Eigen::VectorXd inv = Eigen::VectorXd::Zero(sv.size());
      int rank = 0;
      for (int k = 0; k < sv.size(); ++k)
        if (sv[k] > cfg_.rank_tolerance * sv[0]) {
          inv[k] = 1.0 / sv[k];
          ++rank;
        }
      const Eigen::VectorXd w = svd.matrixV() * inv.asDiagonal() * svd.matrixU().transpose() * r;
      Vec6 got;
      got << out.f_B, out.m_B;
      if (rank == 5) {
        // A one-dimensional family explains r; the estimate may be its
        // point force (zero pitch) instead of the least-norm member: the same
        // torques, and at least the least-norm wrench's size.
        EXPECT_LT((Jt * got - Jt * w).norm(), 1e-9 * std::max(1.0, (Jt * w).norm()))
            << "pose " << pose << " link " << b + 1;
        EXPECT_GE(got.norm(), w.norm() * (1.0 - 1e-12)) << "pose " << pose << " link " << b + 1;
      } else {
        EXPECT_LT((got - w).norm(), 1e-9 * std::max(1.0, w.norm())) << "pose " << pose << " link " << b + 1;
      }
      EXPECT_EQ(out.rank, rank) << "pose " << pose << " link " << b + 1;
      // The condition from J J^T's eigenvalues: sigma_min to about eps
      // cond^2 of the SVD's, and bit for bit the full decomposition's.
      const double cond = sv[0] / sv[sv.size() - 1];
      if (sv[sv.size() - 1] > 1e-6 * sv[0]) {
        EXPECT_NEAR(out.condition_number, cond, (1e-9 + 1e-14 * cond * cond) * cond);
      }
      if (b + 1 < 6) {
        // Fewer than six joints: sigma_6 is exactly zero, the cap.
        EXPECT_EQ(out.condition_number, cfg_.max_condition) << "pose " << pose << " link " << b + 1;
      } else {
        // J J^T's eigenvalues (the fixed-size routine) to about eps |A| of Eigen's.
        const Eigen::Matrix<double, 6, 6> A = J * J.transpose();
        const Vec6 lam = Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>>(A).eigenvalues().cwiseMax(0.0);
        const double smax = std::sqrt(lam[5]), smin = std::sqrt(lam[0]);
        const double ref = smin > smax / cfg_.max_condition ? smax / smin : cfg_.max_condition;
        EXPECT_NEAR(out.condition_number, ref, 1e-12 * ref * ref * ref) << "pose " << pose << " link " << b + 1;
      }
      (rank == 6 ? full : deficient) += 1;
    }
    // Over candidate sets, the estimate is its link's pseudoinverseOnLink
    // (the condition number of a full-rank link is computed only there).
    VecN r(7);
    for (int j = 0; j < 7; ++j) r[j] = 10.0 * uniform();
    for (unsigned candidates : {0x60u, 0x70u, 0x7fu, 0x40u}) {
      PinvResult est, one;
      pseudoinverseEstimate(model_, surfaces_, cfg_, ws_, r, candidates, est);
      ASSERT_GE(est.link, 0);
      pseudoinverseOnLink(model_, surfaces_, cfg_, ws_, r, est.link, one);
      EXPECT_EQ(est.condition_number, one.condition_number);
      EXPECT_EQ(est.rank, one.rank);
      EXPECT_EQ(est.f_B, one.f_B);
      EXPECT_EQ(est.p_L, one.p_L);
      EXPECT_EQ(est.valid, one.valid);
      EXPECT_EQ(est.fit_error, one.fit_error);
    }
  }
  EXPECT_GT(full, 20);
  EXPECT_GT(deficient, 20);
}

TEST_F(PinvTest, ReportsTheRankDeficiencyOfProximalLinks) {
  SurfacePoint sp;
  Vec3 f;
  const VecN r = torques(2, Vec3(-0.032, -0.052, 0.061), 0.4, &sp, &f);
  PinvResult out;
  pseudoinverseOnLink(model_, surfaces_, cfg_, ws_, r, 2, out);
  EXPECT_EQ(out.rank, 3);  // three joint columns
  EXPECT_GE(out.condition_number, cfg_.max_condition);
  // The least-norm wrench explains r but is not the applied force (as in the paper).
  EXPECT_LT(out.f_B.norm(), 0.9 * f.norm());
}

TEST_F(PinvTest, RecoversAPointForceOnTheFiveJointLink) {
  // Link 5 is moved by five joints: r leaves one wrench direction free, and
  // the least-norm wrench is no point force (its line misses the truth by
  // centimetres). The zero-pitch wrench of that family is.
  int located = 0;
  for (const Vec3& p : {Vec3(0.06, 0.0, 0.03), Vec3(-0.05, 0.03, 0.08), Vec3(0.0, -0.07, 0.1)}) {
    for (double tilt : {0.0, 0.3, -0.5}) {
      SurfacePoint sp;
      Vec3 f;
      const VecN r = torques(4, p, tilt, &sp, &f);
      PinvResult out;
      pseudoinverseOnLink(model_, surfaces_, cfg_, ws_, r, 4, out);
      ASSERT_TRUE(out.valid);
      EXPECT_EQ(out.rank, 5);
      EXPECT_LT(out.fit_error, 1e-6) << p.transpose() << " tilt " << tilt;
      if ((out.p_L - sp.point).norm() < 1e-6 && (out.f_B - f).norm() < 1e-6 * f.norm()) ++located;
    }
  }
  // The other root of the quadratic may also enter the link; the nearer-normal
  // push is the truth in all of these (at most 0.5 rad off the normal).
  EXPECT_EQ(located, 9);
}

// A line of action that misses the link: the surface point nearest it by
// alternating projections, from the last sample's answer where a memory is
// kept (the same point for the same sample, to the iteration's tolerance).
TEST_F(PinvTest, TheLineMissingTheLinkStartsFromTheLastAnswer) {
  SurfacePoint sp;
  Vec3 f;
  const VecN r = torques(5, Vec3(-0.05, -0.05, -0.02), 0.4, &sp, &f);  // a push on link 6 ...
  PinvResult cold;
  pseudoinverseEstimate(model_, surfaces_, cfg_, ws_, r, 0b1000000u, cold);  // ... explained on link 7
  ASSERT_TRUE(cold.valid);
  ASSERT_FALSE(cold.on_line);  // the case: no entering hit on link 7
  PinvMemory memory;
  PinvResult first, again;
  pseudoinverseEstimate(model_, surfaces_, cfg_, ws_, r, 0b1000000u, first, &memory);
  EXPECT_EQ(first.p_L, cold.p_L);  // nothing kept yet: the cold start
  ASSERT_TRUE(memory.have[6]);
  EXPECT_EQ(memory.p_L[6], first.p_L);
  pseudoinverseEstimate(model_, surfaces_, cfg_, ws_, r, 0b1000000u, again, &memory);
  EXPECT_LT((again.p_L - first.p_L).norm(), 1e-6);
  EXPECT_NEAR(again.fit_error, first.fit_error, 1e-6);
  memory.reset();
  EXPECT_FALSE(memory.have[6]);
}

TEST_F(PinvTest, PicksTheProximalLinkAmongEqualFits) {
  SurfacePoint sp;
  Vec3 f;
  const VecN r = torques(5, Vec3(-0.05, -0.05, -0.02), 0.4, &sp, &f);
  PinvResult out;
  pseudoinverseEstimate(model_, surfaces_, cfg_, ws_, r, 0b1100000u, out);  // links 6, 7
  ASSERT_TRUE(out.valid);
  EXPECT_EQ(out.link, 5);
  EXPECT_LT((out.p_L - sp.point).norm(), 1e-9);
}

TEST_F(PinvTest, PicksTheSurfaceThePushMeetsFirst) {
  // A push on the flange's face along the last axis: joint 7 feels nothing,
  // and the wrist's wrench explains r as well as the flange's, its line
  // entering the wrist behind the flange. The push meets the flange first.
  SurfacePoint sp;
  Vec3 f;
  const VecN r = torques(6, Vec3(0.01, 0.005, 0.2), 0.0, &sp, &f);
  ASSERT_GT(std::abs(sp.normal.z()), 0.99);  // the face, normal along the axis
  EXPECT_LT(std::abs(r[6]), 1e-9);
  PinvResult wrist;
  pseudoinverseOnLink(model_, surfaces_, cfg_, ws_, r, 5, wrist);
  ASSERT_TRUE(wrist.valid);
  ASSERT_TRUE(wrist.on_line);  // an equal fit on link 6: the case the rule decides
  EXPECT_LT(wrist.fit_error, cfg_.tie_tolerance);
  PinvResult out;
  pseudoinverseEstimate(model_, surfaces_, cfg_, ws_, r, 0b1100000u, out);  // links 6, 7
  ASSERT_TRUE(out.valid);
  EXPECT_EQ(out.link, 6);
  EXPECT_LT((out.p_L - sp.point).norm(), 1e-9);
}

TEST_F(PinvTest, NoPointForAVanishingForce) {
  PinvResult out;
  pseudoinverseOnLink(model_, surfaces_, cfg_, ws_, VecN::Constant(7, 1e-4), 5, out);
  EXPECT_FALSE(out.valid);
}

}  // namespace
}  // namespace contact
