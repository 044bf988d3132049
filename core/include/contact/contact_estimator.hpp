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
  double max_gap = 0.05;  ///< s; a longer gap between samples restarts the residual and the filter
  /// Baseline tracking: while there is no contact the residual's slow mean
  /// (a torque-sensor offset, slowly varying model error) is followed with
  /// this time constant and subtracted; it is frozen during a contact.  0: off.
  double bias_time_constant = 0.0;
  /// s after a (re)start during which the baseline settles fast (time
  /// constant warmup / 5) and no contact is declared.
  double warmup = 0.2;
};

/// Everything one sample produces.
struct EstimatorOutput {
  std::int64_t utime = 0;
  bool restarted = false;  ///< residual re-initialised at this sample (first sample or gap)
  VecN residual;           ///< r after the output low-pass (ObserverConfig::output_filter), less
                           ///< the tracked baseline, N m
  VecN baseline;           ///< the baseline subtracted, N m
  VecN threshold;          ///< detection threshold for this sample, N m
  VecN sigma;              ///< residual's predicted noise std (detector's noise model), N m
  VecN sigma_model;        ///< identified model's error std as r sees it, N m (0 without detector.model_error)
  bool in_contact = false;
  int isolated_link = -1;  ///< 0-based, -1 none
  unsigned candidates = 0;
  PinvResult pinv;  ///< valid only in contact
  CpfOutput cpf;
};

/// Told by ContactEstimator::step, within the step, as soon as a part of the
/// output is final, so that a caller can publish it before the rest is
/// computed: the detection (residual, threshold, sigma, in_contact,
/// isolated_link, candidates) before pseudoinversion, pseudoinversion
/// (pinv) before the particle filter.  Each is called exactly once per step,
/// detection first, whatever the path (a restart or no contact included);
/// what they see of out is what step leaves in it.
class StepListener {
 public:
  virtual ~StepListener() = default;
  virtual void onDetection(const EstimatorOutput& out) = 0;
  virtual void onPinv(const EstimatorOutput& out) = 0;
};

/// Owns the per-stage states and workspaces, all sized at construction.
class ContactEstimator {
 public:
  ContactEstimator(const RobotModel& model, const LinkSurfaces& surfaces, const EstimatorConfig& cfg);

  /// Forget everything (next sample starts the residual afresh).
  void reset();
  /// Process one validated sample (timestamps increasing).  No allocation.
  /// A listener, if given, hears of the detection and of pseudoinversion as
  /// each is final (StepListener); the outputs are the same with or without.
  void step(const JointSample& sample, EstimatorOutput& out, StepListener* listener = nullptr);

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
  ModelErrorTerm model_error_;
  VecN sigma_model_;
  ContactParticleFilter cpf_;
  PinvMemory pinv_memory_;  ///< pseudoinversion's answers of the last sample, per link
  std::int64_t last_utime_ = 0;
  std::int64_t start_utime_ = 0;
  bool have_last_ = false;
  VecN bias_;
  VecN r_;
  VecN lag_;             ///< residualRampLag at lag_dt_
  double lag_dt_ = 0.0;  ///< s (0: not yet computed)
  std::int64_t restarts_ = 0;
};

}  // namespace contact
