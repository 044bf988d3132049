#include "contactd/config.hpp"

#include "contactd/parameters.hpp"
#include "contactd/startup_threads.hpp"

#include <yaml-cpp/yaml.h>

#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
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
  const YAML::Node& node() const { return node_; }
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
  void list(const std::string& key, contact::VecN* out, int n, double lo, double hi, const std::string& what) {
    numbers(key, out, n, lo, hi, false, what);
  }
  void numbers(const std::string& key, contact::VecN* out, int n, double lo, double hi, bool scalar_ok,
               const std::string& what) {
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

namespace {

/// The file's sections, made on first use from the table's key paths; each
/// marks its key used in its parent.
class Sections {
 public:
  Sections(const std::string& file, const YAML::Node& root) {
    order_.push_back(&map_.emplace("", Section(file, "", root)).first->second);
  }
  Section& operator[](const std::string& path) {
    const auto it = map_.find(path);
    if (it != map_.end()) return it->second;
    const auto dot = path.rfind('.');
    Section& parent = (*this)[dot == std::string::npos ? "" : path.substr(0, dot)];
    Section& s = map_.emplace(path, parent.sub(dot == std::string::npos ? path : path.substr(dot + 1))).first->second;
    order_.push_back(&s);
    return s;
  }
  /// Unknown keys: innermost sections first, the top level last.
  void finish() const {
    for (auto it = order_.rbegin(); it != order_.rend(); ++it) (*it)->finish();
  }

 private:
  std::map<std::string, Section> map_;  // node-based: references stay valid
  std::vector<Section*> order_;
};

/// Read one parameter from its section into cfg.  n: the joint count (0
/// while the URDF is not read); dir: the file's folder.
void readParameter(const Parameter& p, Section& s, DaemonConfig& cfg, int n, const fs::path& dir) {
  const std::string key = p.leaf();
  const auto resolve = [&dir](const std::string& f) {
    return (fs::path(f).is_relative() ? dir / f : fs::path(f)).lexically_normal().string();
  };
  switch (p.kind) {
    case ParamKind::kNumber:
      s.number(key, p.field<double>(cfg), p.lo, p.hi);
      break;
    case ParamKind::kInteger:
      s.integer(key, p.field<int>(cfg), static_cast<int>(p.lo), static_cast<int>(p.hi));
      break;
    case ParamKind::kSeed:
      s.get(key, p.field<std::uint64_t>(cfg));
      break;
    case ParamKind::kFlag:
      s.flag(key, p.field<bool>(cfg));
      break;
    case ParamKind::kMode: {
      std::string text = realtimeModeName(*p.field<RealtimeMode>(cfg));
      std::set<std::string> names;
      for (const RealtimeMode m : kRealtimeModes) names.insert(realtimeModeName(m));
      s.text(key, &text, names);
      parseRealtimeMode(text, p.field<RealtimeMode>(cfg));
      break;
    }
    case ParamKind::kPerJoint:
    case ParamKind::kSign: {
      contact::VecN* v = p.field<contact::VecN>(cfg);
      if (std::isnan(p.joint_default))
        v->resize(0);
      else
        *v = contact::VecN::Constant(n, p.joint_default);
      s.vector(key, v, n, p.lo, p.hi);
      if (p.kind == ParamKind::kSign)
        for (int i = 0; i < v->size(); ++i)
          if ((*v)[i] != 1.0 && (*v)[i] != -1.0) s.fail(key, "each value must be 1 or -1");
      break;
    }
    case ParamKind::kVector3: {
      contact::VecN v = *p.field<contact::Vec3>(cfg);
      s.list(key, &v, 3, p.lo, p.hi, (std::string("x, y, z in ") + p.unit + ", base frame").c_str());
      *p.field<contact::Vec3>(cfg) = v.head<3>();
      break;
    }
    case ParamKind::kUrdf: {
      std::string* urdf = p.field<std::string>(cfg);
      s.text(key, urdf);
      if (urdf->empty()) s.fail(key, "required: the robot's URDF (relative to this file)");
      *urdf = resolve(*urdf);
      break;
    }
    case ParamKind::kPackages: {
      if (!s.has(key)) break;
      Section pk = s.sub(key);
      contact::PackageMap* packages = p.field<contact::PackageMap>(cfg);
      try {
        for (const auto& kv : pk.node()) {
          const std::string name = kv.first.as<std::string>();
          std::string folder;
          pk.text(name, &folder);
          (*packages)[name] = (fs::path(folder).is_relative() ? dir / folder : fs::path(folder)).string();
        }
      } catch (const YAML::Exception&) {
        s.fail(key, "must map package names to folders");
      }
      pk.finish();
      break;
    }
    case ParamKind::kGeometry:
      s.text(key, p.field<std::string>(cfg), {"collision", "visual"});
      break;
    case ParamKind::kForceFrame:
      s.text(key, p.field<std::string>(cfg), {"base", "link", "auto"});
      break;
    case ParamKind::kLinkName:
      s.text(key, p.field<std::string>(cfg));
      break;
    case ParamKind::kNames: {
      if (!s.has(key)) break;
      auto* names = p.field<std::vector<std::string>>(cfg);
      const YAML::Node v = s.node()[key];
      if (!v.IsSequence()) s.fail(key, "must be a list of link names");
      for (const auto& item : v) {
        if (!item.IsScalar() || item.Scalar().empty()) s.fail(key, "must be a list of link names");
        names->push_back(item.Scalar());
      }
      break;
    }
    case ParamKind::kPositions: {
      if (!s.has(key)) break;
      Section pk = s.sub(key);
      if (!pk.node().IsMap()) s.fail(key, "must map joint names to positions (rad or m)");
      auto* positions = p.field<std::map<std::string, double>>(cfg);
      for (const auto& kv : pk.node()) {
        const std::string name = kv.first.as<std::string>();
        double q = 0.0;
        pk.number(name, &q, p.lo, p.hi);
        (*positions)[name] = q;
      }
      pk.finish();
      break;
    }
    case ParamKind::kLcmUrl:
    case ParamKind::kChannel: {
      std::string* text = p.field<std::string>(cfg);
      s.text(key, text);
      const std::string problem = p.kind == ParamKind::kLcmUrl ? lcmUrlProblem(*text) : channelNameProblem(*text);
      if (!problem.empty()) s.fail(key, problem);
      break;
    }
    case ParamKind::kModelErrorFile: {
      std::string* file = p.field<std::string>(cfg);
      s.text(key, file);
      if (!file->empty()) *file = resolve(*file);  // read once the model is built (loadConfig)
      break;
    }
    case ParamKind::kKeyFile: {
      std::string* file = p.field<std::string>(cfg);
      s.text(key, file);
      if (file->empty()) break;
      *file = resolve(*file);
      const std::string problem = readKeyFile(*file, &cfg.input.auth_key);
      if (!problem.empty()) s.fail(key, *file + ": " + problem);
      break;
    }
  }
}

}  // namespace

contact::ModelErrorConfig readModelError(const std::string& path, const contact::RobotModel& model) {
  const auto fail = [&path](const std::string& field, const std::string& what) -> void {
    throw ConfigError(path + ": " + field + ": " + what);
  };
  YAML::Node root;
  {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) throw ConfigError(path + ": not found (or not a regular file)");
    try {
      root = YAML::LoadFile(path);
    } catch (const YAML::Exception& e) {
      throw ConfigError(path + ": not valid YAML: " + e.what());
    }
  }
  if (!root.IsMap()) throw ConfigError(path + ": (top level): must be a mapping");
  static const std::set<std::string> kFields = {
      "format", "joints", "columns", "friction", "offsets", "smoothing_velocity", "cholesky", "names"};
  for (const auto& kv : root)
    if (!kFields.count(kv.first.Scalar())) fail(kv.first.Scalar(), "unknown field");
  for (const char* f : {"format", "joints", "columns", "friction", "offsets", "smoothing_velocity", "cholesky"})
    if (!root[f]) fail(f, "missing");
  const int n = model.n();
  contact::ModelErrorConfig me;
  try {
    if (root["format"].as<std::string>() != "contactd-model-error-1")
      fail("format", "must be contactd-model-error-1, got '" + root["format"].as<std::string>() + "'");
  } catch (const YAML::Exception&) {
    fail("format", "must be a string");
  }
  const YAML::Node joints = root["joints"];
  if (!joints.IsSequence() || static_cast<int>(joints.size()) != n)
    fail("joints", "must list the model's " + std::to_string(n) + " joints, got " +
                       (joints.IsSequence() ? std::to_string(joints.size()) : std::string("no list")));
  for (int j = 0; j < n; ++j)
    if (joints[j].Scalar() != model.links[j].joint_name)
      fail("joints", "joint " + std::to_string(j + 1) + " is '" + joints[j].Scalar() + "', the URDF's is '" +
                         model.links[j].joint_name + "': written for another robot");
  try {
    for (const auto& c : root["columns"]) me.columns.push_back(c.as<int>());
  } catch (const YAML::Exception&) {
    fail("columns", "must be a list of integers");
  }
  for (const int c : me.columns)
    if (c < 0 || c >= contact::kLinkParameters * n)
      fail("columns", std::to_string(c) + " is not a regressor column (0.." +
                          std::to_string(contact::kLinkParameters * n - 1) + ")");
  try {
    me.friction = root["friction"].as<bool>();
  } catch (const YAML::Exception&) {
    fail("friction", "must be true or false");
  }
  try {
    me.offsets = root["offsets"].as<bool>();
  } catch (const YAML::Exception&) {
    fail("offsets", "must be true or false");
  }
  try {
    me.smoothing_velocity = root["smoothing_velocity"].as<double>();
  } catch (const YAML::Exception&) {
    fail("smoothing_velocity", "must be a number");
  }
  if (!(std::isfinite(me.smoothing_velocity) && me.smoothing_velocity > 0.0)) fail("smoothing_velocity", "must be > 0");
  const int p = me.size(n);
  if (p > contact::kMaxRegressorColumns) fail("columns", "too many parameters (" + std::to_string(p) + ")");
  const YAML::Node chol = root["cholesky"];
  if (!chol.IsSequence() || static_cast<int>(chol.size()) != p)
    fail("cholesky", "must have " + std::to_string(p) + " rows (the parameters: columns, friction, offsets), got " +
                         (chol.IsSequence() ? std::to_string(chol.size()) : std::string("no list")));
  me.factor = Eigen::MatrixXd::Zero(p, p);
  for (int r = 0; r < p; ++r) {
    const YAML::Node row = chol[r];
    if (!row.IsSequence() || static_cast<int>(row.size()) != r + 1)
      fail("cholesky",
           "row " + std::to_string(r + 1) + " must have " + std::to_string(r + 1) + " values (lower triangle)");
    for (int c = 0; c <= r; ++c) {
      double x = 0.0;
      try {
        x = row[c].as<double>();
      } catch (const YAML::Exception&) {
        fail("cholesky", "row " + std::to_string(r + 1) + ": not a number");
      }
      if (!std::isfinite(x)) fail("cholesky", "row " + std::to_string(r + 1) + ": not finite");
      me.factor(r, c) = x;
    }
  }
  return me;
}

DaemonConfig loadConfig(const std::string& path) {
  DaemonConfig cfg;
  cfg.path = path;
  YAML::Node root;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  // "Not found" only when it is not there: a folder on the way that may not
  // be entered is "permission denied", not a missing file.
  if (status.type() == fs::file_type::not_found) throw ConfigError(path + ": file not found");
  if (ec) throw ConfigError(path + ": cannot read: " + ec.message());
  if (!fs::is_regular_file(status)) throw ConfigError(path + ": not a regular file");
  std::ifstream file(path, std::ios::binary);
  if (!file) throw ConfigError(path + ": cannot read: " + std::strerror(errno));
  const std::string text((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  if (file.bad()) throw ConfigError(path + ": cannot read: " + std::strerror(errno));
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ": not valid YAML: " + e.what());
  }
  Sections sections(path, root);
  const fs::path dir = fs::absolute(path).parent_path();
  const auto isRobotFile = [](const Parameter& p) {
    return p.kind == ParamKind::kUrdf || p.kind == ParamKind::kPackages || p.kind == ParamKind::kGeometry ||
           p.kind == ParamKind::kLinkName || p.kind == ParamKind::kNames || p.kind == ParamKind::kPositions;
  };

  // The URDF first: the per-joint values need the joint count.
  for (const Parameter& p : parameters())
    if (isRobotFile(p)) readParameter(p, sections[p.section()], cfg, 0, dir);
  auto model = std::make_shared<contact::RobotModel>();
  try {
    contact::LoadOptions options;
    options.packages = cfg.packages;
    options.geometry =
        cfg.geometry == "visual" ? contact::GeometryPreference::kVisual : contact::GeometryPreference::kCollision;
    options.strict = true;
    options.no_surface = cfg.no_surface;
    options.tip_link = cfg.tip_link;
    options.fixed_positions = cfg.fixed_positions;
    *model = contact::loadUrdf(cfg.urdf, options);
  } catch (const contact::ModelError& e) {
    throw ConfigError(path + ": robot.urdf: " + e.what());
  }
  const int n = model->n();
  for (const Parameter& p : parameters())
    if (!isRobotFile(p)) readParameter(p, sections[p.section()], cfg, n, dir);

  // Checks across keys.  The outputs on channels of their own: none on the
  // input (the daemon would hear itself), no two on one channel (a reader
  // could not tell them apart).
  std::vector<const Parameter*> channels;
  for (const Parameter& p : parameters()) {
    if (p.kind != ParamKind::kChannel) continue;
    const std::string& name = *p.field<std::string>(cfg);
    for (const Parameter* q : channels)
      if (*q->field<std::string>(cfg) == name)
        sections[p.section()].fail(p.leaf(),
                                   "'" + name + "' is also " + q->key + ": every channel needs a name of its own");
    channels.push_back(&p);
  }
  const contact::DetectorConfig& d = cfg.estimator.detector;
  if (!(d.release_sigma < d.k_sigma))
    sections["detector"].fail("release_sigma",
                              "must be < detector.k_sigma (the release level lies below the threshold)");
  const contact::CpfConfig& c = cfg.estimator.cpf;
  if (c.uniform_share + c.hypothesis_share > 0.9)
    sections["cpf"].fail("hypothesis_share", "uniform_share + hypothesis_share must be <= 0.9");
  sections.finish();

  if (!cfg.model_error_file.empty()) {
    try {
      cfg.estimator.detector.model_error = readModelError(cfg.model_error_file, *model);
    } catch (const ConfigError& e) {
      throw ConfigError(path + ": detector.model_error: " + e.what());
    }
  }
  model->gravity_B = cfg.gravity_B;
  cfg.model = model;
  try {
    contact::SurfaceOptions surface_options;
    surface_options.for_each = threadedForEach(std::min(availableCpus(), kMaxStartupThreads));
    cfg.surfaces = std::make_shared<contact::LinkSurfaces>(*model, surface_options);
  } catch (const contact::ModelError& e) {
    throw ConfigError(path + ": robot.urdf: " + e.what());
  }
  return cfg;
}

}  // namespace contactd
