// The stage timers: with a profile installed every stage of a filter-running
// cycle is counted, the stages add up to no more than the cycles' wall time,
// nothing allocates, and the estimates are the same as without timers; with
// none installed nothing is recorded.
#include <gtest/gtest.h>

#include <chrono>

#include "contact/contact_estimator.hpp"
#include "contact/stage_profile.hpp"
#include "malloc_counter.hpp"
#include "test_support.hpp"

namespace contact {
namespace {

EstimatorConfig wristConfig() {
  EstimatorConfig cfg;
  cfg.observer.gain = VecN::Constant(7, 100.0);
  cfg.detector.base_threshold = VecN::Constant(7, 0.3);
  return cfg;
}

TEST(StageProfile, CountsEveryStageWithoutAllocatingOrChangingTheEstimate) {
  const RobotModel model = loadUrdf(testing::kLwrUrdf);
  const LinkSurfaces surfaces(model);
  ContactEstimator timed(model, surfaces, wristConfig()), plain(model, surfaces, wristConfig());
  const auto data = testing::makeSynthetic(model, testing::noisyWristPush(1.5, 4.0));
  EstimatorOutput a, b;
  StageProfile profile;
  for (int k = 0; k < 200; ++k) {
    timed.step(data.samples[k], a);
    plain.step(data.samples[k], b);
  }
  const std::size_t before = testing::allocationCount();
  double wall_ns = 0.0;
  int filter_samples = 0;
  for (std::size_t k = 200; k < data.samples.size(); ++k) {
    setStageProfile(&profile);
    const auto t0 = std::chrono::steady_clock::now();
    timed.step(data.samples[k], a);
    wall_ns += static_cast<double>(
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count());
    setStageProfile(nullptr);
    plain.step(data.samples[k], b);
    filter_samples += a.cpf.active;
    ASSERT_EQ(a.in_contact, b.in_contact) << "sample " << k;
    ASSERT_EQ(a.cpf.num_modes, b.cpf.num_modes) << "sample " << k;
    if (a.cpf.num_modes > 0) {
      ASSERT_EQ((a.cpf.modes[0].p_L - b.cpf.modes[0].p_L).norm(), 0.0) << "sample " << k;
    }
  }
  EXPECT_EQ(testing::allocationCount() - before, 0u);
  ASSERT_GT(filter_samples, 1000);
  double sum = 0.0;
  for (int i = 0; i < StageProfile::kStages; ++i) {
    EXPECT_GT(profile.calls[i], 0) << stageName(static_cast<Stage>(i));
    EXPECT_GT(profile.ns[i], 0) << stageName(static_cast<Stage>(i));
    sum += static_cast<double>(profile.ns[i]);
  }
  // Once per sample: the dynamics, the residual and the detector.
  const auto samples = static_cast<std::int64_t>(data.samples.size() - 200);
  EXPECT_EQ(profile.calls[static_cast<int>(Stage::kDynamics)], samples);
  EXPECT_EQ(profile.calls[static_cast<int>(Stage::kDetector)], samples);
  EXPECT_LE(sum, wall_ns);  // stages do not overlap and lie inside step()
}

TEST(StageProfile, NothingIsRecordedWithoutAProfile) {
  StageProfile profile;
  setStageProfile(&profile);
  setStageProfile(nullptr);
  { StageTimer t(Stage::kPinv); }
  EXPECT_EQ(profile.calls[static_cast<int>(Stage::kPinv)], 0);
  setStageProfile(&profile);
  {
    StageTimer t(Stage::kPinv);
    t.stop();
    t.stop();  // once only
  }
  setStageProfile(nullptr);
  EXPECT_EQ(profile.calls[static_cast<int>(Stage::kPinv)], 1);
}

}  // namespace
}  // namespace contact
