#pragma once
/// \file collision_detector.hpp
/// Collision detection and link isolation from the residual.

#include <cstdint>

#include "contact/model_error.hpp"
#include "contact/types.hpp"

namespace contact {

/// Detection settings.  The threshold of joint j for one sample is
///   thr_j = allowance_j + k_sigma * sigma_j,  allowance_j = base_j + k_model * sigma_model_j,
///   sigma_j^2 = (K_j dt / 2) sigma_tau^2 + c (K_j |M_j,:| sigma_qd)^2,
/// the residual's noise from white torque noise (low-passed by the residual)
/// plus velocity noise, which enters r through p = M qdot as K_j times row j
/// of M times the (white) velocity noise, reduced by c = (1 - b) / (1 + b)
/// when r is low-passed (b = exp(-dt / tau), ObserverConfig::output_filter).
/// sigma_model_j is the identified model's torque error std as r sees it
/// (ModelErrorTerm; 0 without an identified covariance).
///
/// Release: joint j counts as released when
///   |r_j| < max(release_ratio * thr_j, allowance_j + release_sigma * sigma_j),
/// and a contact ends after min_off_samples samples with every joint released.
/// The hysteresis is in the noise part (release_sigma < k_sigma): a residual
/// that stays inside the model-error allowance plus release_sigma noise
/// standard deviations is evidence that the force is gone, however large the
/// allowance; release_ratio alone (the old rule) latched a contact for ever
/// when a pose-dependent model error stayed above half the threshold.
struct DetectorConfig {
  VecN base_threshold;           ///< base_j, N m (size n): model error allowance
  double k_sigma = 5.0;          ///< noise multiple
  double torque_noise = 0.1;     ///< sigma_tau, N m
  double velocity_noise = 1e-3;  ///< sigma_qd, rad/s
  double k_model = 3.0;          ///< multiple of sigma_model in the allowance
  double release_sigma = 3.0;    ///< released below allowance + release_sigma * sigma_j (< k_sigma) ...
  double release_ratio = 0.5;    ///< ... or below release_ratio * thr_j, the larger ...
  int min_on_samples = 3;        ///< ... consecutive samples over threshold to start a contact
  int min_off_samples = 50;      ///< ... for this many consecutive samples to end a contact
  double significance = 1.0;     ///< isolation: |r_j| > significance * thr_j is significant
  /// true: the rule before issue 8, released only below release_ratio * thr_j
  /// (for comparisons; not a daemon key).
  bool ratio_only_release = false;
  ModelErrorConfig model_error;       ///< identified parameter covariance (empty: sigma_model = 0)
  double acceleration_filter = 0.01;  ///< s, low-pass on qd before differentiating it (sigma_model's qdd)
};

/// Detector state and its output for the last sample.
struct DetectorState {
  bool in_contact = false;
  int on_count = 0;
  int off_count = 0;
  VecN threshold;                ///< thr_j for the last sample, N m
  VecN noise;                    ///< sigma_j, the residual's predicted noise std for the last sample, N m
  VecN release;                  ///< the release level of each joint for the last sample, N m
  int last_significant = -1;     ///< 0-based joint, -1 none (the paper's isolation rule)
  int isolated_link = -1;        ///< 0-based link, -1 when not in contact
  std::uint32_t candidates = 0;  ///< bit b set: link b cannot be ruled out
  bool started = false;          ///< a contact began at this sample
  bool ended = false;            ///< a contact ended at this sample
};

void resetDetector(DetectorState& state);

/// Update detection and isolation for one residual sample.  r: residual, N m;
/// M_rows: norms of the rows of M(q); gain: K_O; dt: sample period, s;
/// output_filter: the residual's low-pass time constant, s (0: none);
/// sigma_model: the model error's std in r per joint (nullptr: 0).  A contact on
/// link i moves only joints 1..i, so the last joint k with a significant
/// residual bounds the contact link from below; links k..n stay candidates
/// (a push with little moment about the distal axes leaves their residuals in
/// the noise, so "k" alone can be too proximal).
void detectorStep(const DetectorConfig& cfg, const VecN& r, const VecN& M_rows, const VecN& gain, double dt,
                  double output_filter, DetectorState& state, const VecN* sigma_model = nullptr);

}  // namespace contact
