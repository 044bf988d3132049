// No heap use in any per-cycle call: the dynamics, the residual, detection,
// pseudoinversion, the surface queries and the particle filter, through the
// whole estimator over thousands of samples with and without contact.
// Counted with the global operator new of malloc_counter.cpp, and Eigen's own
// check (EIGEN_RUNTIME_NO_MALLOC is defined for core_tests).
#include <gtest/gtest.h>

#include "contact/contact_estimator.hpp"
#include "malloc_counter.hpp"
#include "test_support.hpp"

namespace contact {
namespace {

TEST(NoAllocation, EstimatorStepWithAndWithoutContact) {
  const RobotModel model = loadUrdf(testing::kLwrUrdf);
  const LinkSurfaces surfaces(model);
  EstimatorConfig cfg;
  cfg.observer.gain = VecN::Constant(7, 100.0);
  cfg.detector.base_threshold = VecN::Constant(7, 0.3);
  ContactEstimator est(model, surfaces, cfg);
  const testing::SyntheticSpec spec = testing::noisyWristPush(1.5, 5.0);
  const auto data = testing::makeSynthetic(model, spec);  // allocates: before counting
  EstimatorOutput out;
  // Warm-up: the first samples, and one whole contact to size everything.
  for (int k = 0; k < 200; ++k) est.step(data.samples[k], out);
  const std::size_t before = testing::allocationCount();
  Eigen::internal::set_is_malloc_allowed(false);
  int contact_samples = 0, filter_samples = 0;
  for (std::size_t k = 200; k < data.samples.size(); ++k) {
    est.step(data.samples[k], out);
    contact_samples += out.in_contact;
    filter_samples += out.cpf.active;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  const std::size_t after = testing::allocationCount();
  EXPECT_GT(contact_samples, 2500);  // the contact really was there ...
  EXPECT_GT(filter_samples, 2500);   // ... and the filter ran
  EXPECT_EQ(after - before, 0u) << "heap allocations in the per-cycle path";
}

TEST(NoAllocation, EstimatorStepWithTheModelErrorTerm) {
  const RobotModel model = loadUrdf(testing::kLwrUrdf);
  const LinkSurfaces surfaces(model);
  EstimatorConfig cfg;
  cfg.observer.gain = VecN::Constant(7, 100.0);
  cfg.observer.output_filter = 0.005;
  cfg.detector.base_threshold = VecN::Constant(7, 0.3);
  ModelErrorConfig& me = cfg.detector.model_error;
  for (int c = 0; c < 70; c += 2) me.columns.push_back(c);
  me.friction = me.offsets = true;
  const int p = me.size(7);
  me.factor = Eigen::MatrixXd::Identity(p, p) * 1e-4;
  me.factor(p - 1, 0) = 1e-5;
  ContactEstimator est(model, surfaces, cfg);
  const testing::SyntheticSpec spec = testing::noisyWristPush(1.5, 5.0);
  const auto data = testing::makeSynthetic(model, spec);
  EstimatorOutput out;
  for (int k = 0; k < 200; ++k) est.step(data.samples[k], out);
  const std::size_t before = testing::allocationCount();
  Eigen::internal::set_is_malloc_allowed(false);
  int contact_samples = 0, term_samples = 0;
  for (std::size_t k = 200; k < data.samples.size(); ++k) {
    est.step(data.samples[k], out);
    contact_samples += out.in_contact;
    term_samples += out.sigma_model.minCoeff() > 0.0;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(testing::allocationCount() - before, 0u) << "heap allocations in the per-cycle path";
  EXPECT_GT(contact_samples, 2500);
  EXPECT_GT(term_samples, 4000);
}

TEST(NoAllocation, TheCounterCounts) {
  // A new-expression may be elided; an explicit call to operator new may not.
  const std::size_t before = testing::allocationCount();
  void* p = ::operator new(64);
  ::operator delete(p);
  EXPECT_EQ(testing::allocationCount() - before, 1u);
}

}  // namespace
}  // namespace contact
