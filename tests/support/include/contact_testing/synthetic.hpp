#pragma once
/// \file synthetic.hpp
/// The one generator of exact joint-state samples for the tests, benchmarks
/// and the fuzzer's seeds: the paper's trajectory (eq. 13),
///   q(t) = q0 + a (1 - cos t),  qdot = a sin t,  qddot = a cos t,
/// and an optional pure force on one link,
///   tau_m = M(q) qddot + C(q, qdot) qdot + g(q) - J_c(q)^T f,
/// from the core's own dynamics, so the momentum residual sees exactly
/// J_c^T f (plus the optional, seeded sensor noise).  Not for accuracy
/// studies: tools/contact_tools/sim.py simulates a controlled plant.

#include <cstdint>
#include <functional>
#include <vector>

#include "contact/dynamics.hpp"
#include "contact/mesh_surface.hpp"
#include "contact/momentum_observer.hpp"

namespace contact::testing {

/// The paper's start posture in the URDF's convention,
/// (0, 0, 0, pi/2, 0, 0, pi/4) for 7 joints; zeros for another count.
VecN paperStartPosture(int n);

/// How the force is given.
enum class ForceModel {
  kNone,                     ///< no force
  kFixedInBase,              ///< f_B as given, fixed in the base frame, at p_L as given
  kTiltedNormal,             ///< `magnitude` along the inward normal at the surface point nearest p_L,
                             ///< tilted by tilt_deg towards tilt_axis_L x n, fixed in the link frame
  kTiltedNormalFixedInBase,  ///< the same direction taken at the onset pose, then fixed in the base frame
};

struct SyntheticSpec {
  double duration = 3.0;                        ///< s
  double dt = 1e-3;                             ///< sample period, s (when `period` is empty)
  std::function<double(int)> period;            ///< optional: the period before sample k + 1, s
  std::int64_t start_utime = 0;                 ///< utime of sample 0, us
  VecN q0;                                      ///< start posture (empty: paperStartPosture)
  double amplitude = 0.1;                       ///< a of eq. 13, rad
  ForceModel force = ForceModel::kFixedInBase;  ///< (with f_B = 0: no force)
  int link = 5;                                 ///< 0-based link the force acts on
  Vec3 p_L = Vec3::Zero();           ///< contact point, link frame (projected on the surface for the tilted models)
  Vec3 f_B = Vec3::Zero();           ///< kFixedInBase: the full force, base frame, N
  double magnitude = 20.0;           ///< tilted models: the full force, N
  double tilt_deg = 25.0;            ///< tilted models: tilt from the inward normal, deg
  Vec3 tilt_axis_L = Vec3::UnitZ();  ///< tilted models: the tilt's axis a, link frame (t = a x n)
  double onset = 0.5;                ///< s: the force ramps up from here ...
  double ramp = 0.2;                 ///< ... over this long, s, and down over the same before `end`
  double end = 1e9;                  ///< s: the ramp-down ends here
  double torque_noise = 0.0;         ///< N m std
  double velocity_noise = 0.0;       ///< rad/s std
  std::uint64_t seed = 3;            ///< noise seed (contact::Sampler: the same numbers on every platform)
};

/// The truth for one sample.
struct SyntheticTruth {
  bool active = false;  ///< force magnitude > 0
  int link = -1;
  Vec3 p_L = Vec3::Zero();
  Vec3 p_B = Vec3::Zero();
  Vec3 f_B = Vec3::Zero();
};

struct SyntheticRun {
  std::vector<JointSample> samples;
  std::vector<double> t;      ///< s
  std::vector<VecN> tau_ext;  ///< J_c^T f, N m
  std::vector<double> scale;  ///< force profile 0..1
  std::vector<SyntheticTruth> truth;
  Vec3 point_L = Vec3::Zero();  ///< the contact point used (on the surface for the tilted models)
};

/// Generate every sample.  The tilted models need `surfaces` (the point is
/// projected on the link's touchable surface); throws std::invalid_argument
/// on a link out of range or a missing surface.
SyntheticRun makeSynthetic(const RobotModel& model, const SyntheticSpec& spec, const LinkSurfaces* surfaces = nullptr);

/// A 20 N-class push on link 6 near the paper's point, with the default
/// sensor noise, starting at `onset` s and running `duration` s.
SyntheticSpec noisyWristPush(double onset, double duration);

}  // namespace contact::testing
