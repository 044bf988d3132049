#pragma once
/// \file pseudoinverse_estimator.hpp
/// Contact force and point from the residual by pseudoinversion (eqs. 4-7).

#include "contact/dynamics.hpp"
#include "contact/mesh_surface.hpp"

namespace contact {

/// Settings of the pseudoinversion stage.
struct PinvConfig {
  double rank_tolerance = 1e-3;  ///< singular values below tol * sigma_max of J_i are dropped
  double min_force = 0.5;        ///< N; below it the line of action is not located
  double max_condition = 1e15;   ///< reported condition numbers are capped here (rank-deficient)
  double tie_tolerance = 0.2;    ///< N m: fits this close to the best: first surface along the line, then proximal
};

/// Result of pseudoinversion on one link.
struct PinvResult {
  bool valid = false;            ///< a force and a point were found
  int link = -1;                 ///< 0-based link
  Vec3 f_B = Vec3::Zero();       ///< force on the link, base frame, N (eq. 4, f_i)
  Vec3 m_B = Vec3::Zero();       ///< moment about the link origin, base frame, N m (eq. 4, m_i)
  Vec3 p_line_B = Vec3::Zero();  ///< eq. 6: point of the line of action nearest the link origin,
                                 ///< relative to that origin, base coordinates, m
  Vec3 p_L = Vec3::Zero();       ///< surface point (eq. 7), link frame, m
  Vec3 p_B = Vec3::Zero();       ///< the same, base frame, m
  Vec3 normal_L = Vec3::UnitZ();
  bool on_line = false;           ///< true: the line of action meets the mesh there; false: closest point
  int rank = 0;                   ///< numerical rank of J_i
  double condition_number = 0.0;  ///< sigma_max / sigma_6 of J_i (capped)
  double fit_error = 0.0;         ///< |r - J_c^L(p)^T f|, N m, at the surface point
};

/// What pseudoinversion keeps from one sample to the next: per link, the
/// surface point its line of action last came closest to (where the line
/// misses the link, the alternating projections onto line and mesh start
/// from it and its triangle: a few steps instead of up to eight from the
/// line's point nearest the link origin).
struct PinvMemory {
  bool have[kMaxJoints] = {};
  Vec3 p_L[kMaxJoints];
  int triangle[kMaxJoints] = {};
  void reset() {
    for (bool& h : have) h = false;
  }
};

/// Eqs. 4-7 on link `link`: (f; m) = (J_i^T)^# r with a rank-revealing
/// pseudoinverse (where J_i has rank 5, e.g. a link moved by five joints,
/// the wrench of the one-parameter family explaining r that is a point force,
/// f . m = 0, whose line enters the link nearest its normal; see
/// zeroPitchWrench), p_d = (-S(f))^# m = f x m / |f|^2, then the surface point
/// on the line p_d + lambda f/|f|: the first point where the line enters the
/// mesh going along f (the force pushes into the surface there), or, if the
/// line misses, the surface point closest to the line.  Needs
/// forwardKinematics() for the sample's q.  No allocation.
void pseudoinverseOnLink(const RobotModel& model, const LinkSurfaces& surfaces, const PinvConfig& cfg,
                         const DynamicsWorkspace& ws, const VecN& r, int link, PinvResult& out);

/// Pseudoinversion over the candidate links (bit mask): the link whose
/// surface point explains r best; among fits within cfg.tie_tolerance of the
/// best, the point the push meets first along its line of action (a hit
/// further along lies behind a surface the push would touch first), then the
/// most proximal link.
/// memory (optional): kept by the caller from sample to sample, reset with
/// the estimator.
void pseudoinverseEstimate(const RobotModel& model, const LinkSurfaces& surfaces, const PinvConfig& cfg,
                           const DynamicsWorkspace& ws, const VecN& r, unsigned candidates, PinvResult& out,
                           PinvMemory* memory = nullptr);

}  // namespace contact
