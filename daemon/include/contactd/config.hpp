#pragma once
/// \file config.hpp
/// contactd's configuration: the YAML file, loaded strictly.  Unknown keys,
/// wrong types and out-of-range values stop start-up with a ConfigError that
/// names the file and the key.  Paths inside the file are relative to it.

#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "contact/contact_estimator.hpp"
#include "contact/mesh_surface.hpp"
#include "contact/robot_model.hpp"
#include "contactd/contract.hpp"

namespace contactd {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// LCM channel names and output rates.
struct Channels {
  std::string joint_state = contract::kJointStateChannel;
  std::string residual = contract::kResidualChannel;
  std::string pinv = contract::kPinvChannel;
  std::string cpf = contract::kCpfChannel;
  std::string particles = contract::kParticlesChannel;
  std::string status = contract::kStatusChannel;
  int particles_decimation = 50;  ///< publish the particles every this many samples (0: never)
  double status_rate = 5.0;       ///< status messages per second of sample time, Hz
};

/// Mapping from the message's joint convention to the URDF's:
/// q_urdf = sign * q_msg + offset, qdot_urdf = sign * qdot_msg, tau_urdf = sign * tau_msg.
struct JointMapping {
  contact::VecN sign;
  contact::VecN offset;         ///< rad
  contact::VecN torque_offset;  ///< N m, URDF convention: tau_urdf = sign * tau_msg - torque_offset
};

/// Input checks.
struct InputConfig {
  double limit_margin = 0.2;           ///< rad beyond the URDF limits before a sample is rejected
  double max_velocity = 10.0;          ///< rad/s, |qdot| above it is rejected
  double max_torque = 1000.0;          ///< N m, |tau| above it is rejected
  int queue_capacity = 1000;           ///< LCM subscription queue, messages
  bool require_source = false;         ///< refuse joint_state_t: only joint_state_v2_t (source id, sequence)
  double max_lead = 0.005;             ///< s a sample's clock may run ahead of its arrival, beyond the stream's so far
  int timeline_confirm = 20;           ///< consecutive consistent samples that confirm a new timeline or source
  std::string auth_key_file;           ///< HMAC-SHA256 key file (owner-only permissions), empty: no authentication
  std::vector<std::uint8_t> auth_key;  ///< its content, trailing white space removed
};

/// What the live loop does with its real-time settings: nothing (off), apply
/// them and warn about those refused (try), or refuse to start without them (enforce).
enum class RealtimeMode { kOff, kTry, kEnforce };
inline constexpr RealtimeMode kRealtimeModes[] = {RealtimeMode::kOff, RealtimeMode::kTry, RealtimeMode::kEnforce};
/// "off", "try" or "enforce": the word in the YAML and on the command line.
const char* realtimeModeName(RealtimeMode mode);
/// The mode named by text; false (and *mode untouched) when it names none.
bool parseRealtimeMode(const std::string& text, RealtimeMode* mode);

/// Real-time settings of the live loop.
struct RealtimeConfig {
  RealtimeMode mode = RealtimeMode::kOff;
  bool lock_memory = true;  ///< mlockall
  int priority = 0;         ///< SCHED_FIFO priority, 0 = leave the scheduler alone
  int cpu = -1;             ///< pin to this CPU, -1 = any
};

/// Everything contactd needs, with the model built.
struct DaemonConfig {
  std::string path;                                           ///< the YAML file
  std::string urdf;                                           ///< robot.urdf, resolved against the file's folder
  contact::PackageMap packages;                               ///< robot.packages, folders resolved likewise
  std::string geometry = "collision";                         ///< robot.geometry: collision | visual
  std::string tip_link;                                       ///< robot.tip_link ("": the chain's single leaf)
  std::map<std::string, double> fixed_positions;              ///< robot.fixed_positions, rad or m
  std::vector<std::string> no_surface;                        ///< robot.no_surface: moving links without a surface
  contact::Vec3 gravity_B = contact::RobotModel().gravity_B;  ///< robot.gravity, m/s^2, copied into model
  std::string lcm_url = contract::kDefaultLcmUrl;
  Channels channels;
  JointMapping mapping;
  InputConfig input;
  RealtimeConfig realtime;
  contact::EstimatorConfig estimator;
  std::string model_error_file;  ///< detector.model_error, resolved against the file's folder ("" none)
  std::shared_ptr<const contact::RobotModel> model;
  std::shared_ptr<const contact::LinkSurfaces> surfaces;
};

/// Load and validate the file, the URDF and the meshes it names.
DaemonConfig loadConfig(const std::string& path);

/// What is wrong with an LCM URL (empty: nothing): a provider LCM 1.3.1 has.
std::string lcmUrlProblem(const std::string& url);
/// What is wrong with a channel name (empty: nothing): letters, digits,
/// _ - / . and at most 63 characters, so that subscribing to it matches it alone.
std::string channelNameProblem(const std::string& name);
/// Read an authentication key file into *key; returns what is wrong (empty:
/// nothing): the file must be regular, owner-only (mode & 077 == 0), and
/// hold at least 16 bytes once trailing white space is removed.
std::string readKeyFile(const std::string& path, std::vector<std::uint8_t>* key);

/// Read contact-identify's model_error.yaml for this model.  Throws
/// ConfigError naming the file and the field: unknown or missing fields,
/// another format, joints that are not the model's, columns out of range, a
/// factor that is not p x p lower triangular with finite values.
contact::ModelErrorConfig readModelError(const std::string& path, const contact::RobotModel& model);

}  // namespace contactd
