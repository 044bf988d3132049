#include "contact/collision_detector.hpp"

#include <algorithm>
#include <cmath>

namespace contact {

void resetDetector(DetectorState& state) {
  state.in_contact = false;
  state.on_count = 0;
  state.off_count = 0;
  state.last_significant = -1;
  state.isolated_link = -1;
  state.candidates = 0;
  state.started = false;
  state.ended = false;
}

void detectorStep(const DetectorConfig& cfg, const VecN& r, const VecN& M_rows, const VecN& gain, double dt,
                  double output_filter, DetectorState& state, const VecN* sigma_model) {
  const double b = output_filter > 0.0 ? std::exp(-dt / output_filter) : 0.0;
  const double white = std::sqrt((1.0 - b) / (1.0 + b));
  const int n = static_cast<int>(r.size());
  state.threshold.resize(n);
  state.noise.resize(n);
  state.release.resize(n);
  bool over = false, all_released = true;
  int last = -1;
  for (int j = 0; j < n; ++j) {
    const double s_tau = cfg.torque_noise * std::sqrt(0.5 * gain[j] * dt);
    const double s_qd = white * gain[j] * M_rows[j] * cfg.velocity_noise;
    state.noise[j] = std::sqrt(s_tau * s_tau + s_qd * s_qd);
    const double allowance = cfg.base_threshold[j] + (sigma_model ? cfg.k_model * (*sigma_model)[j] : 0.0);
    const double thr = allowance + cfg.k_sigma * state.noise[j];
    state.threshold[j] = thr;
    state.release[j] = cfg.ratio_only_release
                           ? cfg.release_ratio * thr
                           : std::max(cfg.release_ratio * thr, allowance + cfg.release_sigma * state.noise[j]);
    const double a = std::abs(r[j]);
    if (a > thr) over = true;
    if (a >= state.release[j]) all_released = false;
    if (a > cfg.significance * thr) last = j;
  }
  state.started = state.ended = false;
  if (!state.in_contact) {
    state.on_count = over ? state.on_count + 1 : 0;
    if (state.on_count >= cfg.min_on_samples) {
      state.in_contact = true;
      state.started = true;
      state.off_count = 0;
    }
  } else {
    state.off_count = all_released ? state.off_count + 1 : 0;
    if (state.off_count >= cfg.min_off_samples) {
      state.in_contact = false;
      state.ended = true;
      state.on_count = 0;
    }
  }
  if (last >= 0) state.last_significant = last;
  if (state.in_contact && state.last_significant >= 0) {
    state.isolated_link = state.last_significant;
    state.candidates = 0;
    for (int link = state.last_significant; link < n; ++link) state.candidates |= (1u << link);
  } else if (!state.in_contact) {
    state.isolated_link = -1;
    state.candidates = 0;
    state.last_significant = -1;
  }
}

}  // namespace contact
