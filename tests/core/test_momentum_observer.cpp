// The momentum residual (eqs. 1-3) on exact data from the core's dynamics.
#include <gtest/gtest.h>

#include <cmath>

#include "contact/momentum_observer.hpp"
#include "test_support.hpp"

namespace contact {
namespace {

using testing::makeSynthetic;
using testing::SyntheticSpec;

class ObserverTest : public ::testing::Test {
 protected:
  ObserverTest() : model_(loadUrdf(testing::kLwrUrdf)), ws_(model_) { cfg_.gain = VecN::Constant(7, 100.0); }
  RobotModel model_;
  DynamicsWorkspace ws_;
  ObserverConfig cfg_;
};

TEST_F(ObserverTest, StaysAtZeroWithoutContactOnTheMovingArm) {
  SyntheticSpec spec;
  spec.f_B.setZero();
  const auto run = makeSynthetic(model_, spec);
  ObserverState st;
  double worst = 0.0;
  for (const auto& s : run.samples) {
    observerStep(model_, cfg_, s, ws_, st);
    worst = std::max(worst, st.r.cwiseAbs().maxCoeff());
  }
  // Only the trapezoid rule's O(dt^2) error remains: far below any noise.
  EXPECT_LT(worst, 1e-4);
}

TEST_F(ObserverTest, ConvergesToTheExternalTorqueWithFirstOrderDynamics) {
  SyntheticSpec spec;
  spec.link = 5;
  spec.p_L = Vec3(-0.05, -0.05, -0.02);
  spec.f_B = Vec3(8.0, 12.0, -13.0);
  spec.ramp = 1e-9;  // a step at the onset
  const auto run = makeSynthetic(model_, spec);
  ObserverState st;
  for (std::size_t k = 0; k < run.samples.size(); ++k) {
    observerStep(model_, cfg_, run.samples[k], ws_, st);
    const double since = run.t[k] - spec.onset;
    if (since > 0.0 && since < 0.1) {
      // r(t) = (1 - exp(-K t)) tau_ext for a step (tau_ext varies slowly
      // here); a step between samples reaches the trapezoid rule as half a
      // step, so the discrete response lags the continuous one by dt / 2.
      const VecN expect = (1.0 - std::exp(-100.0 * (since - 0.5e-3))) * run.tau_ext[k];
      EXPECT_LT((st.r - expect).norm(), 0.02 * run.tau_ext[k].norm() + 1e-3) << "t = " << run.t[k];
    }
    if (since > 0.1) {
      EXPECT_LT((st.r - run.tau_ext[k]).norm(), 0.01 * run.tau_ext[k].norm()) << "t = " << run.t[k];
    }
  }
}

TEST_F(ObserverTest, TrailsARampByItsRampLag) {
  // A still arm under an external torque that ramps at a different rate on
  // every joint: once the start has died out, r_filtered(t) = tau_ext(t - lag)
  // with lag from residualRampLag (the published force's lead relies on it).
  cfg_.gain << 100.0, 100.0, 50.0, 200.0, 100.0, 30.0, 100.0;
  cfg_.output_filter = 0.005;
  const double dt = 1e-3;
  VecN lag;
  residualRampLag(cfg_, dt, lag);
  ASSERT_EQ(lag.size(), 7);
  for (int j = 0; j < 7; ++j) EXPECT_NEAR(lag[j], 1.0 / cfg_.gain[j] + 0.005 - dt / 2, 5e-5) << j;
  JointSample s;
  s.q = VecN::Constant(7, 0.3);
  s.qd = VecN::Zero(7);
  s.tau = VecN::Zero(7);
  ObserverState st;
  observerStep(model_, cfg_, s, ws_, st);
  const VecN g = st.beta;  // the still arm's gravity
  VecN slope(7);
  slope << 2.0, -3.0, 4.0, 1.0, -5.0, 6.0, 0.5;  // N m / s
  resetObserver(st);
  double worst = 0.0;
  for (int k = 0; k <= 1500; ++k) {
    const double t = k * dt;
    s.utime = 1000 * k;
    s.tau = g - t * slope;  // tau_ext = g - tau on the still arm
    observerStep(model_, cfg_, s, ws_, st);
    if (t >= 1.0)
      worst = std::max(worst, (st.r_filtered - (t * slope - slope.cwiseProduct(lag))).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-9);
  // Without the output filter, only the trapezoid's and the residual's part.
  cfg_.output_filter = 0.0;
  residualRampLag(cfg_, dt, lag);
  EXPECT_NEAR(lag[0], 0.01, 1e-5);  // 1 / K + K dt^2 / 12
}

TEST_F(ObserverTest, HandlesAVariableSampleRate) {
  SyntheticSpec spec;
  spec.link = 3;
  spec.p_L = Vec3(0.06, 0.0, 0.1);
  spec.f_B = Vec3(-10.0, 5.0, 3.0);
  spec.period = [](int k) { return 1e-3 * (0.5 + 1.5 * ((k * 7919) % 100) / 100.0); };  // 0.5-2 ms
  const auto run = makeSynthetic(model_, spec);
  ObserverState st;
  for (std::size_t k = 0; k < run.samples.size(); ++k) {
    observerStep(model_, cfg_, run.samples[k], ws_, st);
    if (run.t[k] > spec.onset + spec.ramp + 0.1) {
      EXPECT_LT((st.r - run.tau_ext[k]).norm(), 0.01 * run.tau_ext[k].norm()) << "t = " << run.t[k];
    }
  }
}

TEST_F(ObserverTest, ResetRestartsTheIntegral) {
  SyntheticSpec spec;
  spec.link = 5;
  spec.p_L = Vec3(-0.05, -0.05, -0.02);
  spec.f_B = Vec3(8.0, 12.0, -13.0);
  const auto run = makeSynthetic(model_, spec);
  ObserverState st;
  for (const auto& s : run.samples) observerStep(model_, cfg_, s, ws_, st);
  EXPECT_GT(st.r.norm(), 1.0);
  resetObserver(st);
  observerStep(model_, cfg_, run.samples.back(), ws_, st);
  EXPECT_EQ(st.r.norm(), 0.0);
}

}  // namespace
}  // namespace contact
