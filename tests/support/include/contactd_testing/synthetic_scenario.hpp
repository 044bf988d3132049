#pragma once
/// \file synthetic_scenario.hpp
/// The daemon tests' view of the one generator (contact_testing/synthetic.hpp):
/// a push along the tilted inward normal, fixed in the link frame, with the
/// daemon tests' defaults (noise on, utime from 1 s), and every sample also as
/// joint_state_t / joint_state_v2_t bytes.

#include <cstdint>
#include <vector>

#include "contact/dynamics.hpp"
#include "contact/mesh_surface.hpp"
#include "contact/momentum_observer.hpp"
#include "contact_testing/synthetic.hpp"
#include "contactd/input.hpp"

namespace contactd_testing {

struct SyntheticConfig {
  double duration = 5.0;               ///< s
  double sample_period = 1e-3;         ///< s
  std::int64_t start_utime = 1000000;  ///< utime of sample 0, us
  /// Trajectory (eq. 13): q0 and amplitude a, rad (size n; empty: the paper's
  /// q0 = (0, 0, 0, pi/2, 0, 0, pi/4) for 7 joints, zeros otherwise; a = 0.1).
  contact::VecN q0;
  double amplitude = 0.1;
  // The force: none when magnitude is 0.
  int link = 5;                                    ///< 0-based link (5 = link 6)
  contact::Vec3 point_L{-0.043, -0.0495, -0.023};  ///< m, projected to the surface
  double magnitude = 20.0;                         ///< N
  /// Direction, fixed in the link frame: the inward surface normal n tilted
  /// by this angle towards t = a x n (with a = tilt_axis_L: as the simulator's normal_tilt; an
  /// untilted push on the wrist housing points at the wrist centre, where
  /// the joint axes meet, and cannot be told from a link-4 contact), deg.
  double tilt_deg = 25.0;
  /// The tilt's axis a, link frame: t = a x n (z as the simulator).
  contact::Vec3 tilt_axis_L = contact::Vec3::UnitZ();
  double onset = 1.0;  ///< s, ramp up from here ...
  double ramp = 0.2;   ///< ... over this long, s
  double end = 1e9;    ///< s, ramp down ends here
  // Sensor noise (seeded, deterministic).
  double torque_noise = 0.1;      ///< N m std
  double velocity_noise = 0.001;  ///< rad/s std
  std::uint64_t seed = 7;
};

/// The truth for one sample (the generator's).
using SyntheticTruth = contact::testing::SyntheticTruth;

/// All samples, generated at construction.
class SyntheticScenario {
 public:
  SyntheticScenario(const contact::RobotModel& model, const contact::LinkSurfaces& surfaces,
                    const SyntheticConfig& cfg);

  int size() const { return static_cast<int>(samples_.size()); }
  const contact::JointSample& sample(int k) const { return samples_[static_cast<std::size_t>(k)]; }
  const SyntheticTruth& truth(int k) const { return truth_[static_cast<std::size_t>(k)]; }
  /// joint_state_t bytes of sample k (message convention = URDF convention).
  const std::vector<std::uint8_t>& encoded(int k) const { return encoded_[static_cast<std::size_t>(k)]; }
  /// The contact point actually used (on the surface), link frame, m.
  const contact::Vec3& surfacePoint() const { return p_L_; }

 private:
  std::vector<contact::JointSample> samples_;
  std::vector<SyntheticTruth> truth_;
  std::vector<std::vector<std::uint8_t>> encoded_;
  contact::Vec3 p_L_ = contact::Vec3::Zero();
};

/// joint_state_t bytes for one sample.
std::vector<std::uint8_t> encodeJointState(std::int64_t utime, const contact::VecN& q, const contact::VecN& qd,
                                           const contact::VecN& tau);

/// joint_state_v2_t bytes for one sample; with `auth` enabled, the MAC it computes.
std::vector<std::uint8_t> encodeJointStateV2(std::int64_t utime, const contact::VecN& q, const contact::VecN& qd,
                                             const contact::VecN& tau, std::int64_t source_id, std::int64_t sequence,
                                             const contactd::MessageAuthenticator* auth = nullptr);

/// Sample k of a scenario as joint_state_v2_t.
inline std::vector<std::uint8_t> encodedV2(const SyntheticScenario& s, int k, std::int64_t source_id,
                                           std::int64_t sequence,
                                           const contactd::MessageAuthenticator* auth = nullptr) {
  const contact::JointSample& x = s.sample(k);
  return encodeJointStateV2(x.utime, x.q, x.qd, x.tau, source_id, sequence, auth);
}

}  // namespace contactd_testing
