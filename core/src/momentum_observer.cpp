#include "contact/momentum_observer.hpp"

#include <cmath>

#include "contact/stage_profile.hpp"

namespace contact {

void resetObserver(ObserverState& state) { state.initialized = false; }

void observerStep(const RobotModel& model, const ObserverConfig& cfg, const JointSample& sample, DynamicsWorkspace& ws,
                  ObserverState& state) {
  const int n = model.n();
  {
    StageTimer timer(Stage::kDynamics);
    residualTerms(model, cfg.friction, sample.q, sample.qd, ws, state.M, state.beta);
  }
  StageTimer timer(Stage::kResidual);
  VecN p = state.M * sample.qd;
  VecN u = sample.tau - state.beta;
  if (!state.initialized) {
    state.initialized = true;
    state.r.setZero(n);
    state.r_filtered.setZero(n);
  } else {
    const double dt = 1e-6 * static_cast<double>(sample.utime - state.utime);
    if (dt > 0.0) {
      for (int j = 0; j < n; ++j) {
        const double tau_ext = (p[j] - state.p[j]) / dt - 0.5 * (u[j] + state.u[j]);
        const double a = std::exp(-cfg.gain[j] * dt);
        state.r[j] = a * state.r[j] + (1.0 - a) * tau_ext;
      }
      const double b = cfg.output_filter > 0.0 ? std::exp(-dt / cfg.output_filter) : 0.0;
      state.r_filtered = b * state.r_filtered + (1.0 - b) * state.r;
    }
  }
  state.p = p;
  state.u = u;
  state.utime = sample.utime;
}

void residualRampLag(const ObserverConfig& cfg, double dt, VecN& lag) {
  const int n = static_cast<int>(cfg.gain.size());
  lag.setZero(n);
  if (!(dt > 0.0)) return;
  const double b = cfg.output_filter > 0.0 ? std::exp(-dt / cfg.output_filter) : 0.0;
  const double filter_lag = dt * b / (1.0 - b);
  for (int j = 0; j < n; ++j) {
    const double a = std::exp(-cfg.gain[j] * dt);
    lag[j] = dt * (0.5 + a / (1.0 - a)) + filter_lag;
  }
}

}  // namespace contact
