// The pipeline facade: restarts after a gap, and the residual's baseline
// tracking against a torque-sensor offset.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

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

// The latch through the whole estimator: the samples come from a plant
// whose links 2-4 are 12 % heavier than the model, so the residual carries a
// pose-dependent gravity error.  The base threshold is set so that this
// error reaches 0.8 x the threshold contact-free; a 20 N-class push on link 6
// from 2.0 s to 5.0 s (ramps 0.2 s).  The old release rule keeps the contact
// after the force is gone, the new one ends it within 100 ms.
TEST_F(EstimatorTest, ModelErrorAboveHalfTheThresholdNoLongerLatchesAContact) {
  RobotModel plant = model_;
  for (int b = 1; b <= 3; ++b) plant.links[b].mass *= 1.12;
  testing::SyntheticSpec spec = testing::noisyWristPush(2.0, 7.0);
  spec.end = 5.0;
  spec.torque_noise = 0.02;
  spec.velocity_noise = 1e-4;
  cfg_.detector.torque_noise = 0.02;
  cfg_.detector.velocity_noise = 1e-4;
  testing::SyntheticSpec free_spec = spec;
  free_spec.f_B.setZero();
  const auto run_free = testing::makeSynthetic(plant, free_spec);
  const auto run_push = testing::makeSynthetic(plant, spec);
  const auto run = [&](const EstimatorConfig& cfg, const testing::SyntheticRun& data, std::vector<double>& starts,
                       std::vector<double>& ends, VecN* peak, VecN* sigma, VecN* after) {
    ContactEstimator est(model_, surfaces_, cfg);
    EstimatorOutput out;
    bool was = false;
    for (std::size_t k = 0; k < data.samples.size(); ++k) {
      est.step(data.samples[k], out);
      const double t = data.t[k];
      if (out.in_contact && !was) starts.push_back(t);
      if (!out.in_contact && was) ends.push_back(t);
      was = out.in_contact;
      if (peak && t > 0.3) *peak = peak->cwiseMax(out.residual.cwiseAbs());
      if (sigma && t > 0.3) *sigma = sigma->cwiseMax(out.sigma);
      if (after && t > 5.0) *after = after->cwiseMin(out.residual.cwiseAbs().cwiseQuotient(out.threshold));
    }
  };
  // The model error contact-free, with no detection possible.
  EstimatorConfig probe = cfg_;
  probe.detector.base_threshold = VecN::Constant(7, 1e3);
  VecN peak = VecN::Zero(7), sigma = VecN::Zero(7);
  std::vector<double> s0, e0;
  run(probe, run_free, s0, e0, &peak, &sigma, nullptr);
  ASSERT_GT(peak.maxCoeff(), 0.2);  // a real model error (N m)
  // base + 5 sigma = peak / 0.8: the error reaches 0.8 x the threshold.
  for (int j = 0; j < 7; ++j) cfg_.detector.base_threshold[j] = std::max(0.02, peak[j] / 0.8 - 5.0 * sigma[j]);
  // Contact-free: no detection, with either rule.
  for (const bool old_rule : {false, true}) {
    EstimatorConfig c = cfg_;
    c.detector.ratio_only_release = old_rule;
    std::vector<double> starts, ends;
    run(c, run_free, starts, ends, nullptr, nullptr, nullptr);
    EXPECT_TRUE(starts.empty()) << "false detection at " << starts[0] << " s";
  }
  // After the push the error stays above half the threshold on some joint (the
  // latch condition) for the whole remaining 2 s: min over t of |r_j| / thr_j.
  EstimatorConfig old_cfg = cfg_;
  old_cfg.detector.ratio_only_release = true;
  std::vector<double> starts, ends;
  VecN after = VecN::Constant(7, 1e9);
  run(old_cfg, run_push, starts, ends, nullptr, nullptr, &after);
  ASSERT_EQ(starts.size(), 1u);
  EXPECT_NEAR(starts[0], 2.0, 0.05);
  EXPECT_GT(after.maxCoeff(), 0.5) << "the test needs an error above half the threshold after the push";
  EXPECT_TRUE(ends.empty()) << "old rule ended at " << ends[0] << " s";
  starts.clear();
  ends.clear();
  run(cfg_, run_push, starts, ends, nullptr, nullptr, nullptr);
  ASSERT_EQ(starts.size(), 1u);
  ASSERT_EQ(ends.size(), 1u);
  EXPECT_GT(ends[0], 4.8);
  EXPECT_LE(ends[0], 5.0 + 0.1) << (ends[0] - 5.0) * 1e3 << " ms after the ramp-down";
  std::printf("estimator latch: max |r_j| / thr_j after the push %.2f; new rule released %.0f ms after the ramp-down\n",
              after.maxCoeff(), (ends[0] - 5.0) * 1e3);
}

/// Records, at each StepListener call, the order and what out and the
/// filter hold then.
class RecordingListener : public StepListener {
 public:
  explicit RecordingListener(const ContactEstimator& est) : est_(est) {}
  void onDetection(const EstimatorOutput& out) override {
    calls.push_back('d');
    detection = out;
    filter_active_at_detection = est_.filter().active();
  }
  void onPinv(const EstimatorOutput& out) override {
    calls.push_back('p');
    pinv = out.pinv;
    filter_active_at_pinv = est_.filter().active();
  }
  std::string calls;
  EstimatorOutput detection;
  PinvResult pinv;
  bool filter_active_at_detection = false, filter_active_at_pinv = false;

 private:
  const ContactEstimator& est_;
};

bool sameBits(const VecN& a, const VecN& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

bool sameBits(const Vec3& a, const Vec3& b) { return std::memcmp(a.data(), b.data(), sizeof(double) * 3) == 0; }

TEST_F(EstimatorTest, TheListenerHearsTheDetectionAndPinvFinalBeforeTheFilterRuns) {
  // A wrist push with the filter on, and a gap in the middle of the contact
  // (a restart: the path that returns early), then the push again.
  EstimatorConfig cfg = cfg_;
  cfg.enable_cpf = true;
  const testing::SyntheticSpec spec = testing::noisyWristPush(0.5, 2.0);
  auto data = testing::makeSynthetic(model_, spec);
  for (std::size_t k = 1200; k < data.samples.size(); ++k) data.samples[k].utime += 200000;  // 0.2 s gap
  ContactEstimator with(model_, surfaces_, cfg), without(model_, surfaces_, cfg);
  RecordingListener rec(with);
  EstimatorOutput a, b;
  int onsets = 0, contact_samples = 0, restarts = 0;
  bool was_active = false;
  for (std::size_t k = 0; k < data.samples.size(); ++k) {
    rec.calls.clear();
    with.step(data.samples[k], a, &rec);
    without.step(data.samples[k], b);
    ASSERT_EQ(rec.calls, "dp") << "sample " << k;
    // What the listener saw is what the step left.
    ASSERT_EQ(rec.detection.in_contact, a.in_contact) << k;
    ASSERT_EQ(rec.detection.isolated_link, a.isolated_link) << k;
    ASSERT_EQ(rec.detection.candidates, a.candidates) << k;
    ASSERT_TRUE(sameBits(rec.detection.residual, a.residual)) << k;
    ASSERT_TRUE(sameBits(rec.detection.threshold, a.threshold)) << k;
    ASSERT_EQ(rec.pinv.valid, a.pinv.valid) << k;
    ASSERT_EQ(rec.pinv.link, a.pinv.link) << k;
    ASSERT_TRUE(sameBits(rec.pinv.p_B, a.pinv.p_B)) << k;
    ASSERT_TRUE(sameBits(rec.pinv.f_B, a.pinv.f_B)) << k;
    // And the step's output is that of a step without a listener, bit for bit.
    ASSERT_EQ(a.in_contact, b.in_contact) << k;
    ASSERT_TRUE(sameBits(a.residual, b.residual)) << k;
    ASSERT_EQ(a.cpf.active, b.cpf.active) << k;
    ASSERT_EQ(a.cpf.num_modes, b.cpf.num_modes) << k;
    for (int m = 0; m < a.cpf.num_modes; ++m) ASSERT_TRUE(sameBits(a.cpf.modes[m].p_B, b.cpf.modes[m].p_B)) << k;
    restarts += a.restarted ? 1 : 0;
    contact_samples += a.in_contact ? 1 : 0;
    // The filter's start: the detection and pinv were told before it ran.
    if (a.cpf.active && !was_active) {
      ++onsets;
      EXPECT_FALSE(rec.filter_active_at_detection) << k;
      EXPECT_FALSE(rec.filter_active_at_pinv) << k;
      EXPECT_TRUE(rec.pinv.valid) << k;
    }
    was_active = a.cpf.active;
  }
  EXPECT_EQ(restarts, 2);            // the first sample and the gap
  EXPECT_EQ(onsets, 2);              // the push, and the push again after the gap
  EXPECT_GT(contact_samples, 1200);  // 1.5 s of push, less the detection delays and the warm-up after the gap
}

}  // namespace
}  // namespace contact
