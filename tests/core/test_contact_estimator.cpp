// The pipeline facade: restarts after a gap, and the residual's baseline
// tracking against a torque-sensor offset.
#include <gtest/gtest.h>

#include "contact/contact_estimator.hpp"
#include "test_support.hpp"

namespace contact {
namespace {

class EstimatorTest : public ::testing::Test {
 protected:
  EstimatorTest() : model_(loadUrdf(testing::kLwrUrdf)), surfaces_(model_) {
    cfg_.observer.gain = VecN::Constant(7, 100.0);
    cfg_.observer.output_filter = 0.005;
    cfg_.detector.base_threshold = VecN::Constant(7, 0.05);
    cfg_.enable_cpf = false;
  }
  RobotModel model_;
  LinkSurfaces surfaces_;
  EstimatorConfig cfg_;
};

TEST_F(EstimatorTest, AGapRestartsTheResidual) {
  testing::SyntheticSpec spec;
  spec.f_B.setZero();
  spec.duration = 1.0;
  auto data = testing::makeSynthetic(model_, spec);
  ContactEstimator est(model_, surfaces_, cfg_);
  EstimatorOutput out;
  for (int k = 0; k < 500; ++k) est.step(data.samples[k], out);
  EXPECT_FALSE(out.restarted);
  JointSample late = data.samples[600];
  late.utime += 100000;  // 100 ms after the previous sample: longer than max_gap
  est.step(late, out);
  EXPECT_TRUE(out.restarted);
  EXPECT_EQ(est.restarts(), 1);
  EXPECT_EQ(out.residual.norm(), 0.0);
}

TEST_F(EstimatorTest, BaselineTrackingAbsorbsASensorOffsetButNotAContact) {
  const testing::SyntheticSpec spec = testing::noisyWristPush(4.0, 5.0);
  auto data = testing::makeSynthetic(model_, spec);
  for (auto& s : data.samples) s.tau[1] += 0.3;  // joint 2's sensor reads 0.3 N m high
  for (double tau_b : {0.0, 2.0}) {
    EstimatorConfig cfg = cfg_;
    cfg.bias_time_constant = tau_b;
    ContactEstimator est(model_, surfaces_, cfg);
    EstimatorOutput out;
    int alarms = 0, detected_after_onset = -1;
    for (std::size_t k = 0; k < data.samples.size(); ++k) {
      est.step(data.samples[k], out);
      if (data.t[k] < spec.onset) alarms += out.in_contact;
      if (data.t[k] >= spec.onset && out.in_contact && detected_after_onset < 0)
        detected_after_onset = static_cast<int>(k);
    }
    if (tau_b == 0.0) {
      EXPECT_GT(alarms, 1000) << "without tracking the offset reads as a contact";
    } else {
      EXPECT_EQ(alarms, 0) << "with tracking the offset is absorbed";
      ASSERT_GE(detected_after_onset, 0);
      EXPECT_LT(data.t[detected_after_onset] - spec.onset, 0.1) << "and the push is still seen";
      EXPECT_NEAR(out.baseline[1], -0.3, 0.05);  // the offset shows with the residual's sign
    }
  }
}

}  // namespace
}  // namespace contact
