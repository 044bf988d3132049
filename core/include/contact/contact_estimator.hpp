#pragma once
/// \file contact_estimator.hpp
/// The estimation pipeline, one step per sample, in the paper's order:
/// residual -> detection and isolation -> pseudoinversion -> particle filter.

#include "contact/collision_detector.hpp"
#include "contact/contact_particle_filter.hpp"
#include "contact/momentum_observer.hpp"
#include "contact/pseudoinverse_estimator.hpp"

namespace contact {

/// Settings of the whole pipeline.
struct EstimatorConfig {
  ObserverConfig observer;
  DetectorConfig detector;
  PinvConfig pinv;
  CpfConfig cpf;
  bool enable_cpf = true;
  double max_gap = 0.05;   ///< s; a longer gap between samples restarts the residual and the filter
};

/// Everything one sample produces.
struct EstimatorOutput {
  std::int64_t utime = 0;
  bool restarted = false;  ///< residual re-initialised at this sample (first sample or gap)
  VecN residual;           ///< r after the output low-pass (ObserverConfig::output_filter), N m
  VecN threshold;          ///< detection threshold for this sample, N m
  VecN sigma;              ///< residual's predicted noise std (detector's noise model), N m
  bool in_contact = false;
  int isolated_link = -1;  ///< 0-based, -1 none
  unsigned candidates = 0;
  PinvResult pinv;         ///< valid only in contact
  CpfOutput cpf;
};

/// Owns the per-stage states and workspaces, all sized at construction.
class ContactEstimator {
 public:
  ContactEstimator(const RobotModel& model, const LinkSurfaces& surfaces, const EstimatorConfig& cfg);

  /// Forget everything (next sample starts the residual afresh).
  void reset();
  /// Process one validated sample (timestamps increasing).  No allocation.
  void step(const JointSample& sample, EstimatorOutput& out);

  const RobotModel& model() const { return model_; }
  const EstimatorConfig& config() const { return cfg_; }
  const ContactParticleFilter& filter() const { return cpf_; }
  const DynamicsWorkspace& workspace() const { return ws_; }
  std::int64_t restarts() const { return restarts_; }

 private:
  const RobotModel& model_;
  const LinkSurfaces& surfaces_;
  EstimatorConfig cfg_;
  DynamicsWorkspace ws_;
  ObserverState observer_;
  DetectorState detector_;
  ContactParticleFilter cpf_;
  std::int64_t last_utime_ = 0;
  bool have_last_ = false;
  std::int64_t restarts_ = 0;
};

}  // namespace contact
