#include "contact/contact_estimator.hpp"

#include <algorithm>
#include <cmath>

#include "contact/stage_profile.hpp"

namespace contact {

ContactEstimator::ContactEstimator(const RobotModel& model, const LinkSurfaces& surfaces, const EstimatorConfig& cfg)
    : model_(model),
      surfaces_(surfaces),
      cfg_(cfg),
      ws_(model),
      model_error_(model, cfg_.detector.model_error),
      cpf_(model, surfaces, cfg.cpf) {
  const int n = model.n();
  observer_.r.setZero(n);
  observer_.r_filtered.setZero(n);
  observer_.p.setZero(n);
  observer_.u.setZero(n);
  observer_.M.setZero(n, n);
  observer_.beta.setZero(n);
  detector_.threshold.setZero(n);
  detector_.noise.setZero(n);
  detector_.release.setZero(n);
  sigma_model_.setZero(n);
  bias_.setZero(n);
  r_.setZero(n);
  lag_.setZero(n);
  reset();
}

void ContactEstimator::reset() {
  resetObserver(observer_);
  resetDetector(detector_);
  model_error_.reset();
  cpf_.reset();
  pinv_memory_.reset();
  have_last_ = false;
  bias_.setZero();
}

void ContactEstimator::step(const JointSample& sample, EstimatorOutput& out, StepListener* listener) {
  const int n = model_.n();
  out.utime = sample.utime;
  out.restarted = false;
  double dt = 0.0;
  if (have_last_) {
    dt = 1e-6 * static_cast<double>(sample.utime - last_utime_);
    if (dt > cfg_.max_gap) {
      reset();
      ++restarts_;
    }
  }
  if (!have_last_) {
    out.restarted = true;
    start_utime_ = sample.utime;
  }
  last_utime_ = sample.utime;
  have_last_ = true;

  observerStep(model_, cfg_.observer, sample, ws_, observer_);  // leaves ws_ at this sample's q, qd
  {
    StageTimer timer(Stage::kModelError);
    model_error_.step(ws_, sample.qd, dt, cfg_.observer.gain, cfg_.observer.output_filter,
                      cfg_.detector.acceleration_filter, sigma_model_);
  }
  out.sigma_model = sigma_model_;
  const double age = 1e-6 * static_cast<double>(sample.utime - start_utime_);
  const bool warming = cfg_.bias_time_constant > 0.0 && age < cfg_.warmup;
  if (cfg_.bias_time_constant > 0.0 && !detector_.in_contact && dt > 0.0) {
    const double tau = warming ? std::max(cfg_.warmup / 5.0, 1e-3) : cfg_.bias_time_constant;
    bias_ += (1.0 - std::exp(-dt / tau)) * (observer_.r_filtered - bias_);
  }
  r_ = observer_.r_filtered - bias_;
  const VecN& r = r_;
  out.residual = r;
  out.baseline = bias_;
  if (out.restarted) {
    out.baseline = bias_;
    out.threshold = detector_.threshold;
    out.sigma.setZero(n);
    out.in_contact = false;
    out.isolated_link = -1;
    out.candidates = 0;
    out.pinv = PinvResult();
    out.cpf = CpfOutput();
    if (listener) {
      listener->onDetection(out);
      listener->onPinv(out);
    }
    return;
  }
  StageTimer detector_timer(Stage::kDetector);
  const VecN M_rows = observer_.M.rowwise().norm();
  if (warming) {
    resetDetector(detector_);
    detectorStep(cfg_.detector, VecN::Zero(n), M_rows, cfg_.observer.gain, dt, cfg_.observer.output_filter, detector_,
                 &sigma_model_);  // thresholds only
  } else {
    detectorStep(cfg_.detector, r, M_rows, cfg_.observer.gain, dt, cfg_.observer.output_filter, detector_,
                 &sigma_model_);
  }
  out.threshold = detector_.threshold;
  out.sigma = detector_.noise;
  out.in_contact = detector_.in_contact;
  out.isolated_link = detector_.isolated_link;
  out.candidates = detector_.candidates;
  detector_timer.stop();
  if (listener) listener->onDetection(out);
  if (detector_.ended) cpf_.reset();
  if (!detector_.in_contact) {
    out.pinv = PinvResult();
    out.cpf = CpfOutput();
    if (listener) listener->onPinv(out);
    return;
  }
  {
    StageTimer timer(Stage::kPinv);
    pseudoinverseEstimate(model_, surfaces_, cfg_.pinv, ws_, r, detector_.candidates, out.pinv, &pinv_memory_);
  }
  if (listener) listener->onPinv(out);
  if (!cfg_.enable_cpf) {
    out.cpf = CpfOutput();
    return;
  }
  CpfInput in;
  in.utime = sample.utime;
  in.r = &r_;
  in.sigma = &out.sigma;
  if (dt > 0.0 && dt != lag_dt_) {  // the residual's ramp lag at this sample interval
    residualRampLag(cfg_.observer, dt, lag_);
    lag_dt_ = dt;
  }
  in.lag = lag_dt_ > 0.0 ? &lag_ : nullptr;
  in.candidates = detector_.candidates;
  in.have_seed = out.pinv.valid;
  in.seed_link = out.pinv.link;
  in.seed_p_L = out.pinv.p_L;
  in.seed_f_B = out.pinv.f_B;
  in.seed_exact = out.pinv.valid && out.pinv.on_line && out.pinv.fit_error <= cfg_.pinv.tie_tolerance;
  cpf_.step(ws_, in, out.cpf);
}

}  // namespace contact
