// Test and tuning helper: runs the core estimator over the JOINT_STATE events
// of an LCM log, without LCM publishing, and prints one line per sample:
//   utime in_contact isolated(1-based) | pinv: valid link px py pz fx fy fz cond fit |
//   cpf: num_modes, then per mode: link px py pz fx fy fz prob spread
// (points in the link frame, forces in the base frame).
//   estimate_log CONFIG.yaml IN.lcmlog [key=value ...]   (cpf.* / detector.* overrides)
#include <lcm/lcm-cpp.hpp>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "contact_estimation/joint_state_t.hpp"
#include "contactd/config.hpp"

namespace {

bool override(contact::EstimatorConfig& e, const std::string& kv) {
  const auto eq = kv.find('=');
  if (eq == std::string::npos) return false;
  const std::string k = kv.substr(0, eq);
  const double v = std::atof(kv.c_str() + eq + 1);
  contact::CpfConfig& c = e.cpf;
  if (k == "cpf.num_particles")
    c.num_particles = static_cast<int>(v);
  else if (k == "cpf.particles_per_cycle")
    c.particles_per_cycle = static_cast<int>(v);
  else if (k == "cpf.motion_std")
    c.motion_std = v;
  else if (k == "cpf.init_std")
    c.init_std = v;
  else if (k == "cpf.meas_scale")
    c.meas_scale = v;
  else if (k == "cpf.window")
    c.window = v;
  else if (k == "cpf.model_error")
    c.model_error = v;
  else if (k == "cpf.window_samples")
    c.window_samples = static_cast<int>(v);
  else if (k == "cpf.push_only")
    c.push_only = v != 0.0;
  else if (k == "cpf.friction_coefficient")
    c.friction_coefficient = v;
  else if (k == "cpf.neighbour_links")
    c.neighbour_links = v != 0.0;
  else if (k == "cpf.uniform_share")
    c.uniform_share = v;
  else if (k == "cpf.structure_hypotheses")
    c.structure_hypotheses = v != 0.0;
  else if (k == "cpf.mode_preserving")
    c.mode_preserving = v != 0.0;
  else if (k == "cpf.paper_mode")
    c.paper_mode = v != 0.0;
  else if (k == "cpf.cluster_radius")
    c.cluster_radius = v;
  else if (k == "cpf.seed")
    c.seed = static_cast<std::uint64_t>(v);
  else if (k == "cpf.enabled")
    e.enable_cpf = v != 0.0;
  else if (k == "detector.k_sigma")
    e.detector.k_sigma = v;
  else if (k == "detector.base_threshold")
    e.detector.base_threshold.setConstant(v);
  else if (k == "detector.min_on_samples")
    e.detector.min_on_samples = static_cast<int>(v);
  else if (k == "observer.gain")
    e.observer.gain.setConstant(v);
  else if (k == "observer.output_filter")
    e.observer.output_filter = v;
  else if (k == "observer.bias_time_constant")
    e.bias_time_constant = v;
  else
    return false;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: estimate_log CONFIG.yaml IN.lcmlog [key=value ...]\n");
    return 2;
  }
  try {
    contactd::DaemonConfig cfg = contactd::loadConfig(argv[1]);
    for (int i = 3; i < argc; ++i)
      if (!override(cfg.estimator, argv[i])) {
        std::fprintf(stderr, "estimate_log: unknown override %s\n", argv[i]);
        return 2;
      }
    contact::ContactEstimator est(*cfg.model, *cfg.surfaces, cfg.estimator);
    lcm::LogFile log(argv[2], "r");
    if (!log.good()) {
      std::fprintf(stderr, "estimate_log: cannot read %s\n", argv[2]);
      return 1;
    }
    const int n = cfg.model->n();
    contact::JointSample s;
    s.q.resize(n);
    s.qd.resize(n);
    s.tau.resize(n);
    contact::EstimatorOutput out;
    contact_estimation::joint_state_t msg;
    while (const lcm::LogEvent* ev = log.readNextEvent()) {
      if (ev->channel != cfg.channels.joint_state) continue;
      if (msg.decode(ev->data, 0, ev->datalen) < 0 || msg.num_joints != n) continue;
      s.utime = msg.utime;
      for (int j = 0; j < n; ++j) {
        s.q[j] = cfg.mapping.sign[j] * msg.position[j] + cfg.mapping.offset[j];
        s.qd[j] = cfg.mapping.sign[j] * msg.velocity[j];
        s.tau[j] = cfg.mapping.sign[j] * msg.torque[j];
      }
      est.step(s, out);
      const contact::PinvResult& p = out.pinv;
      std::printf("%lld %d %d | %d %d %.6g %.6g %.6g %.6g %.6g %.6g %.4g %.4g |", static_cast<long long>(msg.utime),
                  out.in_contact ? 1 : 0, out.isolated_link + 1, p.valid ? 1 : 0, p.link + 1, p.p_L.x(), p.p_L.y(),
                  p.p_L.z(), p.f_B.x(), p.f_B.y(), p.f_B.z(), p.condition_number, p.fit_error);
      std::printf(" %d", out.cpf.num_modes);
      for (int k = 0; k < out.cpf.num_modes; ++k) {
        const contact::ContactMode& m = out.cpf.modes[k];
        std::printf(" %d %.6g %.6g %.6g %.6g %.6g %.6g %.4g %.4g", m.link + 1, m.p_L.x(), m.p_L.y(), m.p_L.z(),
                    m.f_B.x(), m.f_B.y(), m.f_B.z(), m.probability, m.spread);
      }
      std::printf("\n");
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "estimate_log: %s\n", e.what());
    return 1;
  }
  return 0;
}
