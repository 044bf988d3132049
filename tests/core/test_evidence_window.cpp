// The evidence window on its own: the constrained force fit, the window's
// sums, the steadiness test and the Laplace extent, on exact torques J^T f.
#include "contact/evidence_window.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "contact/mesh_surface.hpp"
#include "test_support.hpp"

namespace contact {
namespace {

class EvidenceWindowTest : public ::testing::Test {
 protected:
  EvidenceWindowTest() : model_(loadUrdf(testing::kLwrUrdf)), surfaces_(model_), ws_(model_) {
    VecN q(7);
    q << 0.1, 0.2, 0.0, 1.6, 0.1, 0.1, 0.8;
    forwardKinematics(model_, q, ws_);
    surfaces_.closestTouchablePoint(kLink, Vec3(-0.043, -0.0495, -0.023), &sp_);
    n_B_ = ws_.T_B_L[kLink].R * sp_.normal;
    sigma_ = VecN::Constant(7, 0.1);
  }
  /// Exact residual of force f at the surface point.
  VecN residual(const Vec3& f) const {
    Mat3N J;
    pointJacobian(model_, ws_, kLink, ws_.T_B_L[kLink] * sp_.point, J);
    return J.transpose() * f;
  }
  static EvidenceOptions currentOnly() {
    EvidenceOptions o;
    o.window = 0.0;
    o.force_prior = 0.0;
    o.push_only = false;
    return o;
  }

  static constexpr int kLink = 5;
  RobotModel model_;
  LinkSurfaces surfaces_;
  DynamicsWorkspace ws_;
  SurfacePoint sp_;
  Vec3 n_B_;
  VecN sigma_;
};

TEST_F(EvidenceWindowTest, FitsTheForceAtTheTruePoint) {
  EvidenceWindow w(7, currentOnly());
  const Vec3 f = -20.0 * n_B_ + Vec3(2.0, -1.0, 0.5);
  w.push(ws_, 1000, residual(f), sigma_);
  Vec3 fit;
  EXPECT_LT(w.evaluate(kLink, sp_.point, sp_.normal, &fit), 1e-12);
  EXPECT_LT((fit - f).norm(), 1e-6 * f.norm());
  // 3 cm along the surface the torques are not explained.
  const Vec3 off = sp_.point + 0.03 * sp_.normal.unitOrthogonal();
  EXPECT_GT(w.evaluate(kLink, off, sp_.normal, &fit), 1.0);
}

TEST_F(EvidenceWindowTest, PushOnlyKeepsTheForceOutOfThePull) {
  const VecN r = residual(15.0 * n_B_);  // a pull: not a contact force
  EvidenceOptions o = currentOnly();
  EvidenceWindow free(7, o);
  o.push_only = true;
  EvidenceWindow push(7, o);
  o.push_only = false;
  o.friction_coefficient = 0.5;
  EvidenceWindow cone(7, o);
  Vec3 f;
  for (EvidenceWindow* w : {&free, &push, &cone}) w->push(ws_, 1000, r, sigma_);
  EXPECT_LT(free.evaluate(kLink, sp_.point, sp_.normal, &f), 1e-12);
  EXPECT_NEAR(f.dot(n_B_), 15.0, 1e-6);
  EXPECT_GT(push.evaluate(kLink, sp_.point, sp_.normal, &f), 1.0);
  EXPECT_LE(f.dot(n_B_), 1e-9);
  EXPECT_GT(cone.evaluate(kLink, sp_.point, sp_.normal, &f), 1.0);
  const double fn = -f.dot(n_B_);
  EXPECT_LE((f + fn * n_B_).norm(), 0.5 * fn + 1e-9);
}

TEST_F(EvidenceWindowTest, TheWindowSumsSteadySnapshots) {
  EvidenceOptions o = currentOnly();
  EvidenceWindow single(7, o);
  o.window = 1.0;
  o.window_samples = 10;  // one snapshot per 0.1 s
  EvidenceWindow window(7, o);
  const VecN r = residual(-20.0 * n_B_);
  for (int k = 0; k <= 500; ++k) window.push(ws_, 1000 + 1000 * k, r, sigma_);
  single.push(ws_, 1000, r, sigma_);
  // Steady from 50 ms on, then one snapshot per 100 ms: 50, 150, ..., 450.
  EXPECT_EQ(window.snapshots(), 5);
  // Constant data and no prior: the same force fit, the cost once per term.
  const Vec3 off = sp_.point + 0.02 * sp_.normal.unitOrthogonal();
  Vec3 f1, fw;
  const double h1 = single.evaluate(kLink, off, sp_.normal, &f1);
  const double hw = window.evaluate(kLink, off, sp_.normal, &fw);
  const int terms = window.snapshots() + (window.liveInWindow() ? 0 : 1);
  EXPECT_NEAR(hw, terms * h1, 1e-9 * hw);
  EXPECT_LT((fw - f1).norm(), 1e-9 * f1.norm());
}

TEST_F(EvidenceWindowTest, ARampIsLeftOut) {
  EvidenceOptions o = currentOnly();
  o.window = 1.0;
  o.window_samples = 10;
  EvidenceWindow w(7, o);
  const VecN r = residual(-20.0 * n_B_);
  // Growing 10 x per second: 5 % in 50 ms only after 1 s.
  for (int k = 1; k <= 500; ++k) w.push(ws_, 1000 * k, (k * 1e-3 / 0.1) * r, sigma_);
  EXPECT_EQ(w.snapshots(), 0);
  EXPECT_FALSE(w.liveInWindow());
  w.reset();
  EXPECT_EQ(w.snapshots(), 0);
}

TEST_F(EvidenceWindowTest, LaplaceSpreadIsBoundedByTheCap) {
  EvidenceOptions o = currentOnly();
  o.max_spread = 0.15;
  EvidenceWindow w(7, o);
  w.push(ws_, 1000, residual(-20.0 * n_B_), sigma_);
  const double s = w.laplaceSpread(kLink, sp_.point, sp_.normal);
  EXPECT_GT(s, 0.0);
  EXPECT_LT(s, 0.01);  // 20 N on the wrist at 0.1 N m noise: a few mm
  EvidenceWindow none(7, o);
  none.push(ws_, 1000, VecN::Zero(7), VecN::Constant(7, 1e3));  // no information
  EXPECT_NEAR(none.laplaceSpread(kLink, sp_.point, sp_.normal), o.max_spread, 1e-12);
}

}  // namespace
}  // namespace contact
