// Pseudoinversion (eqs. 4-7) against exact wrenches.
#include <gtest/gtest.h>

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

TEST_F(PinvTest, NoPointForAVanishingForce) {
  PinvResult out;
  pseudoinverseOnLink(model_, surfaces_, cfg_, ws_, VecN::Constant(7, 1e-4), 5, out);
  EXPECT_FALSE(out.valid);
}

}  // namespace
}  // namespace contact
