#pragma once
/// \file momentum_observer.hpp
/// The generalized-momentum residual r (eqs. 1-3).

#include <cstdint>

#include "contact/dynamics.hpp"

namespace contact {

/// One proprioceptive sample in URDF convention, joints in chain order.
struct JointSample {
  std::int64_t utime = 0;  ///< sample time, us
  VecN q;                  ///< position, rad
  VecN qd;                 ///< velocity, rad/s
  VecN tau;                ///< measured joint torque tau_m, N m
};

/// Settings of the residual.
struct ObserverConfig {
  VecN gain;                ///< K_O diagonal, 1/s (size n); the residual's bandwidth
  FrictionConfig friction;  ///< tau_fric model inside beta (eq. 2)
  /// Time constant of a first-order low-pass on r, s (0: none).  Velocity
  /// noise reaches r as K_O M(q) n_qdot, white up to the sample rate, while
  /// a contact's torque is slow: a few ms of smoothing cut that noise by a
  /// factor sqrt((1 - b) / (1 + b)), b = exp(-dt / tau), for a few ms of lag.
  double output_filter = 0.0;
};

/// State of the residual between samples.
struct ObserverState {
  bool initialized = false;
  std::int64_t utime = 0;  ///< time of the last sample, us
  VecN p;                  ///< generalized momentum M(q) qdot at the last sample, N m s
  VecN u;                  ///< tau_m - beta at the last sample, N m
  VecN r;                  ///< residual r, N m (size n)
  VecN r_filtered;         ///< r after the output low-pass (= r when it is off), N m
  MatN M;                  ///< inertia at the last sample
  VecN beta;               ///< beta at the last sample, N m
};

/// Start the residual afresh (after a gap, or at start-up): the next sample
/// sets p(0) and r = 0.
void resetObserver(ObserverState& state);

/// One step of the discrete residual.  With p = M qdot and u = tau_m - beta,
/// the momentum balance pdot = u + tau_ext gives over the step
///   tau_ext ~ (p_k - p_{k-1}) / dt - (u_k + u_{k-1}) / 2   (trapezoid),
/// and the residual's first-order dynamics rdot = K_O (tau_ext - r) are
/// integrated exactly over the step: r_k = a r_{k-1} + (1 - a) tau_ext with
/// a = exp(-K_O dt).  Exact for a constant external torque as dt -> 0, and dt
/// comes from the samples' timestamps, so a variable rate is handled.
/// The caller rejects non-increasing timestamps; a zero dt leaves r as it is.
void observerStep(const RobotModel& model, const ObserverConfig& cfg, const JointSample& sample, DynamicsWorkspace& ws,
                  ObserverState& state);

/// How far the residual (r_filtered) trails an external torque that ramps,
/// per joint, s, at a steady sample interval dt: once the ramp's transient
/// has died out, r_filtered(t_k) = tau_ext(t_k - lag) exactly.  The trapezoid
/// puts tau_ext at the step's midpoint (dt / 2), the first-order residual
/// adds dt a / (1 - a) and the output low-pass dt b / (1 - b): about
/// 1 / K_O + output_filter - dt / 2.  lag has size n on return.
void residualRampLag(const ObserverConfig& cfg, double dt, VecN& lag);

}  // namespace contact
