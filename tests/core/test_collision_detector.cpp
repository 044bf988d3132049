// Detection thresholds, hysteresis and candidate links.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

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
  // Between the release level and the threshold: stays in contact.
  const double release = std::max(0.5 * st_.threshold[1], 0.3 + 3.0 * st_.noise[1]);
  EXPECT_NEAR(st_.release[1], release, 1e-15);
  VecN mid = VecN::Zero(7);
  mid[1] = 0.5 * (release + st_.threshold[1]);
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

// The latch (issue 8): synthetic residuals through the real detector.  A
// real arm's threshold is mostly its model-error allowance (base 0.3 N m
// here, sensor noise sigma 0.014 N m); the residual carries a pose-dependent
// model error of 0.70-0.80 x the threshold all the time, and a contact adds
// a force that brings it to 1.3 x the threshold from 2.1 s to 6.0 s (ramps of
// 0.1 s), noise as the residual's: white noise through the 5 ms output
// low-pass, scaled to the predicted sigma_j.
struct LatchRun {
  std::vector<double> starts, ends;  // s
};

LatchRun runLatch(DetectorConfig cfg, bool with_contact, const VecN* sigma_model = nullptr, double error_scale = 1.0,
                  std::uint32_t seed = 7) {
  const double dt = 1e-3, tau = 5e-3;
  const VecN M = VecN::Constant(7, 0.5), K = VecN::Constant(7, 100.0);
  DetectorState st;
  // The thresholds do not depend on r: one step gives thr_j and sigma_j.
  detectorStep(cfg, VecN::Zero(7), M, K, dt, tau, st, sigma_model);
  resetDetector(st);
  const VecN thr = st.threshold, sigma = st.noise;
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  const double b = std::exp(-dt / tau);
  const double gain = std::sqrt((1.0 + b) / (1.0 - b));  // white -> std 1 after the low-pass
  VecN noise = VecN::Zero(7);
  LatchRun out;
  for (int k = 0; k < 10000; ++k) {
    const double t = k * dt;
    double force = 0.0;  // share of the way to the plateau
    if (with_contact) {
      if (t >= 2.0 && t < 2.1) force = (t - 2.0) / 0.1;
      if (t >= 2.1 && t < 6.0) force = 1.0;
      if (t >= 6.0 && t < 6.1) force = (6.1 - t) / 0.1;
    }
    VecN r(7);
    for (int j = 0; j < 7; ++j) {
      noise[j] = b * noise[j] + (1.0 - b) * gain * g(rng);
      const double error = error_scale * thr[j] * (0.75 + 0.05 * std::sin(2.0 * M_PI * (0.7 + 0.1 * j) * t + j));
      const double contact = j < 4 ? force * (1.3 * thr[j] - error) : 0.0;
      r[j] = error + contact + sigma[j] * noise[j];
    }
    detectorStep(cfg, r, M, K, dt, tau, st, sigma_model);
    if (st.started) out.starts.push_back(t);
    if (st.ended) out.ends.push_back(t);
  }
  return out;
}

DetectorConfig latchConfig() {
  DetectorConfig cfg;
  cfg.base_threshold = VecN::Constant(7, 0.3);
  cfg.torque_noise = 0.05;
  cfg.velocity_noise = 5e-4;
  return cfg;  // defaults otherwise: k_sigma 5, release_sigma 3, release_ratio 0.5, 3 on, 50 off
}

TEST(DetectorLatch, OldRuleNeverReleasesAPoseDependentModelErrorAboveHalfTheThreshold) {
  DetectorConfig cfg = latchConfig();
  cfg.ratio_only_release = true;
  const LatchRun run = runLatch(cfg, true);
  ASSERT_EQ(run.starts.size(), 1u);
  EXPECT_NEAR(run.starts[0], 2.05, 0.05);
  EXPECT_TRUE(run.ends.empty()) << "ended at " << run.ends[0] << " s";  // latched for the remaining 3.9 s
}

TEST(DetectorLatch, NewRuleReleasesWithin100msOfTheEndOfTheRampDown) {
  const LatchRun run = runLatch(latchConfig(), true);
  ASSERT_EQ(run.starts.size(), 1u);  // one start, no chatter on the 1.3 x threshold plateau
  EXPECT_NEAR(run.starts[0], 2.05, 0.05);
  ASSERT_EQ(run.ends.size(), 1u);
  EXPECT_GT(run.ends[0], 6.0);  // not during the contact
  EXPECT_LE(run.ends[0], 6.1 + 0.1) << "ended " << (run.ends[0] - 6.1) * 1e3 << " ms after the ramp-down";
  std::printf("released %.0f ms after the end of the ramp-down\n", (run.ends[0] - 6.1) * 1e3);
}

TEST(DetectorLatch, SteadyContactAtOnePointThreeThresholdsDoesNotChatterOverSeeds) {
  for (std::uint32_t seed = 1; seed <= 5; ++seed) {
    const LatchRun run = runLatch(latchConfig(), true, nullptr, 1.0, seed);
    ASSERT_EQ(run.starts.size(), 1u) << "seed " << seed;
    ASSERT_EQ(run.ends.size(), 1u) << "seed " << seed;
    EXPECT_GT(run.ends[0], 6.0) << "seed " << seed;
    EXPECT_LE(run.ends[0], 6.2) << "seed " << seed;
  }
}

TEST(DetectorLatch, ContactFreeRunWithTheModelErrorHasNoDetection) {
  for (const bool old_rule : {false, true}) {
    DetectorConfig cfg = latchConfig();
    cfg.ratio_only_release = old_rule;
    const LatchRun run = runLatch(cfg, false);
    EXPECT_TRUE(run.starts.empty()) << "detection at " << run.starts[0] << " s";
  }
}

TEST(DetectorLatch, KnownModelErrorRaisesTheAllowanceAndTheReleaseLevel) {
  // The same error, now covered by sigma_model: base 0.05 N m plus k_model
  // (3) x sigma_model 0.1 N m makes the allowance 0.35 N m.
  DetectorConfig cfg = latchConfig();
  cfg.base_threshold = VecN::Constant(7, 0.05);
  const VecN sm = VecN::Constant(7, 0.1);
  DetectorState st;
  detectorStep(cfg, VecN::Zero(7), VecN::Constant(7, 0.5), VecN::Constant(7, 100.0), 1e-3, 5e-3, st, &sm);
  EXPECT_NEAR(st.threshold[0], 0.05 + 3.0 * 0.1 + 5.0 * st.noise[0], 1e-15);
  EXPECT_NEAR(st.release[0], 0.05 + 3.0 * 0.1 + 3.0 * st.noise[0], 1e-15);
  const LatchRun run = runLatch(cfg, true, &sm);
  ASSERT_EQ(run.starts.size(), 1u);
  ASSERT_EQ(run.ends.size(), 1u);
  EXPECT_LE(run.ends[0], 6.2);
  cfg.ratio_only_release = true;
  EXPECT_TRUE(runLatch(cfg, true, &sm).ends.empty());
}

}  // namespace
}  // namespace contact
