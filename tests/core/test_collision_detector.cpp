// Detection thresholds, hysteresis and candidate links.
#include <gtest/gtest.h>

#include <cmath>

#include "contact/collision_detector.hpp"

namespace contact {
namespace {

class DetectorTest : public ::testing::Test {
 protected:
  DetectorTest() {
    cfg_.base_threshold = VecN::Constant(7, 0.3);
    cfg_.min_on_samples = 3;
    cfg_.min_off_samples = 5;
    M_ = VecN::Constant(7, 0.5);
    K_ = VecN::Constant(7, 100.0);
  }
  void step(const VecN& r) { detectorStep(cfg_, r, M_, K_, 1e-3, 0.0, st_); }
  DetectorConfig cfg_;
  DetectorState st_;
  VecN M_, K_;
};

TEST_F(DetectorTest, ThresholdFollowsTheNoiseModel) {
  step(VecN::Zero(7));
  const double s_tau = 0.1 * std::sqrt(0.5 * 100.0 * 1e-3);
  const double s_qd = 100.0 * 0.5 * 1e-3;
  EXPECT_NEAR(st_.noise[0], std::hypot(s_tau, s_qd), 1e-15);
  EXPECT_NEAR(st_.threshold[0], 0.3 + 5.0 * std::hypot(s_tau, s_qd), 1e-15);
}

TEST_F(DetectorTest, ALowPassedResidualHasLessVelocityNoise) {
  detectorStep(cfg_, VecN::Zero(7), M_, K_, 1e-3, 3e-3, st_);
  const double b = std::exp(-1.0 / 3.0);
  const double s_tau = 0.1 * std::sqrt(0.5 * 100.0 * 1e-3);
  const double s_qd = std::sqrt((1 - b) / (1 + b)) * 100.0 * 0.5 * 1e-3;
  EXPECT_NEAR(st_.noise[0], std::hypot(s_tau, s_qd), 1e-15);
}

TEST_F(DetectorTest, NeedsConsecutiveSamplesToStartAndToEnd) {
  VecN r = VecN::Zero(7);
  r[1] = 2.0;
  step(r);
  step(r);
  EXPECT_FALSE(st_.in_contact);
  step(VecN::Zero(7));  // a dip resets the count
  step(r);
  step(r);
  EXPECT_FALSE(st_.in_contact);
  step(r);
  EXPECT_TRUE(st_.in_contact);
  EXPECT_TRUE(st_.started);
  // Between release (0.5 thr) and the threshold: stays in contact.
  VecN mid = VecN::Zero(7);
  mid[1] = 0.7 * st_.threshold[1];
  for (int k = 0; k < 20; ++k) step(mid);
  EXPECT_TRUE(st_.in_contact);
  for (int k = 0; k < 4; ++k) step(VecN::Zero(7));
  EXPECT_TRUE(st_.in_contact);
  step(VecN::Zero(7));
  EXPECT_FALSE(st_.in_contact);
  EXPECT_TRUE(st_.ended);
}

TEST_F(DetectorTest, CandidatesStartAtTheLastSignificantJoint) {
  VecN r = VecN::Zero(7);
  r[0] = 3.0;
  r[3] = 1.5;
  for (int k = 0; k < 3; ++k) step(r);
  ASSERT_TRUE(st_.in_contact);
  EXPECT_EQ(st_.isolated_link, 3);
  EXPECT_EQ(st_.candidates, 0b1111000u);  // links 4..7 (0-based 3..6)
}

}  // namespace
}  // namespace contact
