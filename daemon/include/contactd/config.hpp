#pragma once
/// \file config.hpp
/// contactd's configuration: the YAML file, loaded strictly.  Unknown keys,
/// wrong types and out-of-range values stop start-up with a ConfigError that
/// names the file and the key.  Paths inside the file are relative to it.

#include <memory>
#include <stdexcept>
#include <string>

#include "contact/contact_estimator.hpp"
#include "contact/mesh_surface.hpp"
#include "contact/robot_model.hpp"

namespace contactd {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// LCM channel names and output rates.
struct Channels {
  std::string joint_state = "JOINT_STATE";
  std::string residual = "CONTACT_RESIDUAL";
  std::string pinv = "CONTACT_PINV";
  std::string cpf = "CONTACT_CPF";
  std::string particles = "CONTACT_PARTICLES";
  std::string status = "CONTACT_STATUS";
  int particles_decimation = 50;   ///< publish the particles every this many samples (0: never)
  double status_rate = 5.0;        ///< status messages per second of sample time, Hz
};

/// Mapping from the message's joint convention to the URDF's:
/// q_urdf = sign * q_msg + offset, qdot_urdf = sign * qdot_msg, tau_urdf = sign * tau_msg.
struct JointMapping {
  contact::VecN sign;
  contact::VecN offset;  ///< rad
};

/// Input checks.
struct InputConfig {
  double limit_margin = 0.2;       ///< rad beyond the URDF limits before a sample is rejected
  double max_velocity = 10.0;      ///< rad/s, |qdot| above it is rejected
  double max_torque = 1000.0;      ///< N m, |tau| above it is rejected
  int queue_capacity = 1000;       ///< LCM subscription queue, messages
};

/// Real-time settings of the live loop.
struct RealtimeConfig {
  std::string mode = "off";        ///< off | try | enforce
  bool lock_memory = true;         ///< mlockall
  int priority = 0;                ///< SCHED_FIFO priority, 0 = leave the scheduler alone
  int cpu = -1;                    ///< pin to this CPU, -1 = any
};

/// Everything contactd needs, with the model built.
struct DaemonConfig {
  std::string path;                ///< the YAML file
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  Channels channels;
  JointMapping mapping;
  InputConfig input;
  RealtimeConfig realtime;
  contact::EstimatorConfig estimator;
  std::shared_ptr<const contact::RobotModel> model;
  std::shared_ptr<const contact::LinkSurfaces> surfaces;
};

/// Load and validate the file, the URDF and the meshes it names.
DaemonConfig loadConfig(const std::string& path);

}  // namespace contactd
