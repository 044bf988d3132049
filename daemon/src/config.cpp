#include "contactd/config.hpp"

#include <yaml-cpp/yaml.h>

#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <set>
#include <sstream>

namespace contactd {
namespace {

namespace fs = std::filesystem;

/// Reads one YAML mapping, remembering which keys were used so that unknown
/// ones are reported.
class Section {
 public:
  Section(const std::string& file, const std::string& prefix, const YAML::Node& node)
      : file_(file), prefix_(prefix), node_(node) {
    if (node_ && !node_.IsNull() && !node_.IsMap()) fail("", "must be a mapping");
    // YAML says keys are unique; yaml-cpp keeps both and reads the first.
    if (node_ && node_.IsMap()) {
      std::set<std::string> seen;
      for (const auto& kv : node_) {
        const std::string k = kv.first.Scalar();
        if (!seen.insert(k).second) fail(k, "duplicate key (line " + std::to_string(kv.first.Mark().line + 1) + ")");
      }
    }
  }

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw ConfigError(file_ + ": " + name(key) + ": " + what);
  }
  std::string name(const std::string& key) const {
    if (key.empty()) return prefix_.empty() ? "(top level)" : prefix_;
    return prefix_.empty() ? key : prefix_ + "." + key;
  }
  bool has(const std::string& key) {
    used_.insert(key);
    return node_ && node_.IsMap() && node_[key] && !node_[key].IsNull();
  }
  Section sub(const std::string& key) {
    used_.insert(key);
    return Section(file_, name(key), node_ && node_.IsMap() ? node_[key] : YAML::Node());
  }

  template <typename T>
  void get(const std::string& key, T* out) {
    if (!has(key)) return;
    try {
      *out = node_[key].as<T>();
    } catch (const YAML::Exception&) {
      fail(key, std::string("wrong type, expected ") + typeName(out));
    }
  }
  void number(const std::string& key, double* out, double lo, double hi) {
    get(key, out);
    if (!(std::isfinite(*out) && *out >= lo && *out <= hi)) {
      std::ostringstream os;
      os << "must be in [" << lo << ", " << hi << "], got " << *out;
      fail(key, os.str());
    }
  }
  void integer(const std::string& key, int* out, int lo, int hi) {
    get(key, out);
    if (*out < lo || *out > hi) {
      std::ostringstream os;
      os << "must be an integer in [" << lo << ", " << hi << "], got " << *out;
      fail(key, os.str());
    }
  }
  void flag(const std::string& key, bool* out) { get(key, out); }
  void text(const std::string& key, std::string* out, const std::set<std::string>& allowed = {}) {
    get(key, out);
    if (!allowed.empty() && !allowed.count(*out)) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      fail(key, "must be one of " + list + ", got '" + *out + "'");
    }
  }
  /// A per-joint vector: a list of n numbers, or one number for every joint.
  void vector(const std::string& key, contact::VecN* out, int n, double lo, double hi) {
    numbers(key, out, n, lo, hi, true, "one per joint");
  }
  /// A list of exactly n numbers (no scalar shorthand); `what` says what they are.
  void list(const std::string& key, contact::VecN* out, int n, double lo, double hi, const char* what) {
    numbers(key, out, n, lo, hi, false, what);
  }
  void numbers(const std::string& key, contact::VecN* out, int n, double lo, double hi, bool scalar_ok,
               const char* what) {
    if (!has(key)) return;
    const YAML::Node v = node_[key];
    contact::VecN x(n);
    try {
      if (v.IsScalar() && scalar_ok) {
        x.setConstant(v.as<double>());
      } else if (v.IsScalar()) {
        fail(key, "must be a list of " + std::to_string(n) + " numbers (" + what + ")");
      } else if (v.IsSequence()) {
        if (static_cast<int>(v.size()) != n) {
          std::ostringstream os;
          os << "needs " << n << " values (" << what << "), got " << v.size();
          fail(key, os.str());
        }
        for (int i = 0; i < n; ++i) x[i] = v[i].as<double>();
      } else {
        fail(key, "must be a number or a list of numbers");
      }
    } catch (const YAML::Exception&) {
      fail(key, "must be a number or a list of numbers");
    }
    for (int i = 0; i < n; ++i)
      if (!(std::isfinite(x[i]) && x[i] >= lo && x[i] <= hi)) {
        std::ostringstream os;
        os << "value " << i + 1 << " must be in [" << lo << ", " << hi << "], got " << x[i];
        fail(key, os.str());
      }
    *out = x;
  }
  /// Every key of this mapping must have been read.
  void finish() const {
    if (!node_ || !node_.IsMap()) return;
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      if (!used_.count(k)) fail(k, "unknown key");
    }
  }

 private:
  static const char* typeName(const double*) { return "a number"; }
  static const char* typeName(const int*) { return "an integer"; }
  static const char* typeName(const bool*) { return "true or false"; }
  static const char* typeName(const std::string*) { return "a string"; }
  static const char* typeName(const std::uint64_t*) { return "a non-negative integer"; }
  template <typename T>
  static const char* typeName(const T*) {
    return "a value of another type";
  }

  std::string file_;
  std::string prefix_;
  YAML::Node node_;
  std::set<std::string> used_;
};

}  // namespace

std::string lcmUrlProblem(const std::string& url) {
  const auto sep = url.find("://");
  if (url.empty()) return "must not be empty";
  if (sep == std::string::npos) return "'" + url + "' is not an LCM URL (PROVIDER://[ADDRESS][?OPTIONS])";
  const std::string scheme = url.substr(0, sep);
  static const std::set<std::string> kProviders = {"udpm", "memq", "file", "tcpq"};
  if (!kProviders.count(scheme))
    return "unknown LCM provider '" + scheme + "' in '" + url + "' (LCM 1.3.1 has udpm, memq, file, tcpq)";
  return "";
}

std::string channelNameProblem(const std::string& name) {
  if (name.empty()) return "must not be empty";
  // LCM's limit; longer names are refused by lcm_publish.
  if (name.size() > 63) return "at most 63 characters, got " + std::to_string(name.size());
  for (const char c : name) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
                    c == '-' || c == '/' || c == '.';
    // LCM subscribes by regular expression: a name with regex syntax
    // (".*", "A|B") would match other channels, the daemon's own outputs too.
    if (!ok)
      return "'" + name + "' has '" + std::string(1, c) +
             "': channel names are letters, digits and _ - / . (not a regular expression)";
  }
  return "";
}

std::string readKeyFile(const std::string& path, std::vector<std::uint8_t>* key) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return std::string("cannot open: ") + std::strerror(errno);
  if (!S_ISREG(st.st_mode)) return "not a regular file";
  if ((st.st_mode & 077) != 0) {
    std::ostringstream os;
    os << "readable by others (mode " << std::oct << (st.st_mode & 0777) << "): chmod 600 it";
    return os.str();
  }
  std::ifstream f(path, std::ios::binary);
  if (!f) return std::string("cannot read: ") + std::strerror(errno);
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r' || text.back() == ' ' || text.back() == '\t'))
    text.pop_back();
  if (text.size() < 16)
    return "a key needs at least 16 bytes (e.g. openssl rand -hex 32 > FILE), got " + std::to_string(text.size());
  key->assign(text.begin(), text.end());
  return "";
}

DaemonConfig loadConfig(const std::string& path) {
  DaemonConfig cfg;
  cfg.path = path;
  YAML::Node root;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw ConfigError(path + ": file not found");
  if (!fs::is_regular_file(path, ec)) throw ConfigError(path + ": not a regular file");
  std::ifstream file(path, std::ios::binary);
  if (!file) throw ConfigError(path + ": cannot read: " + std::strerror(errno));
  const std::string text((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  if (file.bad()) throw ConfigError(path + ": cannot read: " + std::strerror(errno));
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ": not valid YAML: " + e.what());
  }
  Section top(path, "", root);
  const fs::path dir = fs::absolute(path).parent_path();

  // --- robot ---
  Section robot = top.sub("robot");
  std::string urdf;
  robot.text("urdf", &urdf);
  if (urdf.empty()) robot.fail("urdf", "required: the robot's URDF (relative to this file)");
  contact::PackageMap packages;
  if (robot.has("packages")) {
    Section pk = robot.sub("packages");
    try {
      for (const auto& kv : root["robot"]["packages"]) {
        const std::string name = kv.first.as<std::string>();
        std::string p;
        pk.text(name, &p);
        packages[name] = (fs::path(p).is_relative() ? dir / p : fs::path(p)).string();
      }
    } catch (const YAML::Exception&) {
      robot.fail("packages", "must map package names to folders");
    }
    pk.finish();
  }
  const std::string urdf_path =
      (fs::path(urdf).is_relative() ? dir / urdf : fs::path(urdf)).lexically_normal().string();
  auto model = std::make_shared<contact::RobotModel>();
  try {
    *model = contact::loadUrdf(urdf_path, packages);
  } catch (const contact::ModelError& e) {
    throw ConfigError(path + ": robot.urdf: " + e.what());
  }
  const int n = model->n();
  contact::VecN gravity(3);
  gravity << 0.0, 0.0, -9.81;
  robot.list("gravity", &gravity, 3, -100.0, 100.0, "x, y, z in m/s^2, base frame");
  model->gravity_B = gravity.head<3>();
  cfg.mapping.sign = contact::VecN::Ones(n);
  cfg.mapping.offset = contact::VecN::Zero(n);
  robot.vector("joint_sign", &cfg.mapping.sign, n, -1.0, 1.0);
  for (int i = 0; i < n; ++i)
    if (cfg.mapping.sign[i] != 1.0 && cfg.mapping.sign[i] != -1.0)
      robot.fail("joint_sign", "each value must be 1 or -1");
  robot.vector("joint_offset", &cfg.mapping.offset, n, -2 * M_PI, 2 * M_PI);
  robot.finish();
  cfg.model = model;
  try {
    cfg.surfaces = std::make_shared<contact::LinkSurfaces>(*model);
  } catch (const contact::ModelError& e) {
    throw ConfigError(path + ": robot.urdf: " + e.what());
  }

  // --- lcm, channels, input, realtime ---
  Section lcm = top.sub("lcm");
  lcm.text("url", &cfg.lcm_url);
  const std::string url_problem = lcmUrlProblem(cfg.lcm_url);
  if (!url_problem.empty()) lcm.fail("url", url_problem);
  lcm.integer("queue_capacity", &cfg.input.queue_capacity, 1, 1000000);
  lcm.finish();
  Section ch = top.sub("channels");
  struct NamedChannel {
    const char* key;
    std::string* name;
  };
  const NamedChannel channels[] = {{"joint_state", &cfg.channels.joint_state},
                                   {"residual", &cfg.channels.residual},
                                   {"pinv", &cfg.channels.pinv},
                                   {"cpf", &cfg.channels.cpf},
                                   {"particles", &cfg.channels.particles},
                                   {"status", &cfg.channels.status}};
  for (const NamedChannel& c : channels) {
    ch.text(c.key, c.name);
    const std::string problem = channelNameProblem(*c.name);
    if (!problem.empty()) ch.fail(c.key, problem);
  }
  // The outputs on channels of their own: none on the input (the daemon
  // would hear itself), no two on one channel (a reader could not tell them apart).
  for (std::size_t i = 0; i < std::size(channels); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (*channels[i].name == *channels[j].name)
        ch.fail(channels[i].key, "'" + *channels[i].name + "' is also channels." + channels[j].key +
                                     ": every channel needs a name of its own");
  ch.integer("particles_decimation", &cfg.channels.particles_decimation, 0, 1000000);
  ch.number("status_rate", &cfg.channels.status_rate, 0.01, 1000.0);
  ch.finish();
  Section in = top.sub("input");
  in.number("limit_margin", &cfg.input.limit_margin, 0.0, 10.0);
  in.number("max_velocity", &cfg.input.max_velocity, 0.0, 1e3);
  in.number("max_torque", &cfg.input.max_torque, 0.0, 1e6);
  in.number("max_gap", &cfg.estimator.max_gap, 1e-4, 10.0);
  in.flag("require_source", &cfg.input.require_source);
  in.number("max_lead", &cfg.input.max_lead, 1e-4, 10.0);
  in.integer("timeline_confirm", &cfg.input.timeline_confirm, 1, 100000);
  in.text("auth_key_file", &cfg.input.auth_key_file);
  if (!cfg.input.auth_key_file.empty()) {
    const fs::path key_path = fs::path(cfg.input.auth_key_file).is_relative() ? dir / cfg.input.auth_key_file
                                                                              : fs::path(cfg.input.auth_key_file);
    cfg.input.auth_key_file = key_path.lexically_normal().string();
    const std::string problem = readKeyFile(cfg.input.auth_key_file, &cfg.input.auth_key);
    if (!problem.empty()) in.fail("auth_key_file", cfg.input.auth_key_file + ": " + problem);
  }
  in.finish();
  Section rt = top.sub("realtime");
  rt.text("mode", &cfg.realtime.mode, {"off", "try", "enforce"});
  rt.flag("lock_memory", &cfg.realtime.lock_memory);
  rt.integer("priority", &cfg.realtime.priority, 0, 99);
  rt.integer("cpu", &cfg.realtime.cpu, -1, 4095);
  rt.finish();

  // --- estimation stages ---
  contact::EstimatorConfig& e = cfg.estimator;
  Section ob = top.sub("observer");
  e.observer.gain = contact::VecN::Constant(n, 100.0);
  ob.vector("gain", &e.observer.gain, n, 1e-3, 1e5);
  ob.number("output_filter", &e.observer.output_filter, 0.0, 1.0);
  ob.number("bias_time_constant", &e.bias_time_constant, 0.0, 1e4);
  ob.number("warmup", &e.warmup, 0.0, 60.0);
  Section fr = ob.sub("friction");
  fr.vector("viscous", &e.observer.friction.viscous, n, 0.0, 1e4);
  fr.vector("coulomb", &e.observer.friction.coulomb, n, 0.0, 1e4);
  fr.number("smoothing_velocity", &e.observer.friction.smoothing_velocity, 1e-6, 10.0);
  fr.finish();
  ob.finish();

  Section de = top.sub("detector");
  e.detector.base_threshold = contact::VecN::Constant(n, 0.3);
  de.vector("base_threshold", &e.detector.base_threshold, n, 0.0, 1e4);
  de.number("k_sigma", &e.detector.k_sigma, 0.1, 100.0);
  de.number("torque_noise", &e.detector.torque_noise, 0.0, 100.0);
  de.number("velocity_noise", &e.detector.velocity_noise, 0.0, 10.0);
  de.number("release_ratio", &e.detector.release_ratio, 0.0, 1.0);
  de.integer("min_on_samples", &e.detector.min_on_samples, 1, 100000);
  de.integer("min_off_samples", &e.detector.min_off_samples, 1, 100000);
  de.number("significance", &e.detector.significance, 0.01, 100.0);
  de.finish();

  Section pv = top.sub("pinv");
  pv.number("rank_tolerance", &e.pinv.rank_tolerance, 1e-12, 1.0);
  pv.number("min_force", &e.pinv.min_force, 0.0, 1e4);
  pv.number("tie_tolerance", &e.pinv.tie_tolerance, 0.0, 1e4);
  pv.finish();

  Section cp = top.sub("cpf");
  contact::CpfConfig& c = e.cpf;
  cp.flag("enabled", &e.enable_cpf);
  cp.integer("num_particles", &c.num_particles, 1, 100000);
  cp.integer("particles_per_cycle", &c.particles_per_cycle, 1, 100000);
  cp.number("init_std", &c.init_std, 0.0, 1.0);
  cp.number("motion_std", &c.motion_std, 0.0, 1.0);
  cp.number("meas_scale", &c.meas_scale, 1e-3, 1e3);
  cp.number("model_error", &c.model_error, 0.0, 1e3);
  cp.number("force_prior", &c.force_prior, 0.0, 1e6);
  cp.number("window", &c.window, 0.0, 60.0);
  cp.integer("window_samples", &c.window_samples, 1, 1000);
  cp.number("steady_interval", &c.steady_interval, 0.0, 10.0);
  cp.number("steady_tolerance", &c.steady_tolerance, 0.0, 100.0);
  cp.flag("push_only", &c.push_only);
  cp.number("friction_coefficient", &c.friction_coefficient, 0.0, 10.0);
  cp.flag("neighbour_links", &c.neighbour_links);
  cp.number("uniform_share", &c.uniform_share, 0.0, 0.9);
  cp.flag("structure_hypotheses", &c.structure_hypotheses);
  cp.number("hypothesis_share", &c.hypothesis_share, 0.0, 0.5);
  cp.flag("mode_preserving", &c.mode_preserving);
  cp.number("min_mode_share", &c.min_mode_share, 0.0, 0.5);
  cp.number("keep_probability", &c.keep_probability, 0.0, 0.5);
  cp.number("cluster_radius", &c.cluster_radius, 1e-4, 1.0);
  cp.number("laplace_step", &c.laplace_step, 1e-5, 0.1);
  cp.number("max_spread", &c.max_spread, 1e-3, 10.0);
  cp.number("probability_smoothing", &c.probability_smoothing, 0.0, 100.0);
  cp.number("switch_ratio", &c.switch_ratio, 1.0, 100.0);
  cp.flag("paper_mode", &c.paper_mode);
  cp.get("seed", &c.seed);
  cp.finish();
  if (c.uniform_share + c.hypothesis_share > 0.9)
    cp.fail("hypothesis_share", "uniform_share + hypothesis_share must be <= 0.9");

  top.finish();
  return cfg;
}

}  // namespace contactd
