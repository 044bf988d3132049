// The parameter table (daemon/src/parameters.cpp) against the loader: keys
// are unique and well formed, defaults are in range, a file with only
// robot.urdf loads to the table's defaults, the reference file reads back as
// written, and every range, section and kind is enforced with the key named.
// test_parameters.sh checks config/lwr4plus.yaml and README.md against it.
#include "contactd/parameters.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "daemon_test_support.hpp"

namespace {

using contactd::Parameter;
using contactd::parameters;
using contactd::ParamKind;
using contactd_test::sourcePath;

std::string writeConfig(const std::string& name, const std::string& body) {
  const std::string path = ::testing::TempDir() + "contactd_param_" + name + ".yaml";
  std::ofstream f(path);
  f << "robot:\n  urdf: " << sourcePath("config/lwr4plus/lwr4plus.urdf") << "\n" << body;
  return path;
}

/// The message loadConfig throws for the file, "" if it loads.
std::string loadError(const std::string& path) {
  try {
    contactd::loadConfig(path);
  } catch (const contactd::ConfigError& e) {
    return e.what();
  }
  return "";
}

/// "section:\n  sub:\n    key: value\n" for p's key path (robot.* is already open).
std::string yamlFor(const Parameter& p, const std::string& value) {
  std::string out, indent;
  std::string key = p.key;
  for (auto dot = key.find('.'); dot != std::string::npos; dot = key.find('.')) {
    const std::string s = key.substr(0, dot);
    if (!(indent.empty() && s == "robot")) out += indent + s + ":\n";
    indent += "  ";
    key = key.substr(dot + 1);
  }
  return out + indent + key + ": " + value + "\n";
}

bool perJoint(const Parameter& p) { return p.kind == ParamKind::kPerJoint || p.kind == ParamKind::kSign; }

std::string repeated(const std::string& v, int n) {
  std::string s = "[";
  for (int i = 0; i < n; ++i) s += (i ? ", " : "") + v;
  return s + "]";
}

TEST(Parameters, KeysAreUniqueAndEachHasAMeaningAndAType) {
  std::set<std::string> keys;
  for (const Parameter& p : parameters()) {
    EXPECT_TRUE(keys.insert(p.key).second) << "duplicate " << p.key;
    EXPECT_FALSE(p.section().empty()) << p.key;
    EXPECT_NE(std::string(p.key).find('.'), std::string::npos) << p.key << ": no section";
    EXPECT_GT(std::string(p.meaning).size(), 2u) << p.key;
    EXPECT_NO_THROW(contactd::defaultText(p)) << p.key << ": its kind does not match its member's type";
    EXPECT_EQ(&p, contactd::findParameter(p.key));
  }
  EXPECT_EQ(nullptr, contactd::findParameter("cpf.no_such_key"));
}

TEST(Parameters, DefaultsAreInTheirRanges) {
  const contactd::DaemonConfig d;
  for (const Parameter& p : parameters()) {
    double v = NAN;
    if (p.kind == ParamKind::kNumber) v = *p.field<double>(const_cast<contactd::DaemonConfig&>(d));
    if (p.kind == ParamKind::kInteger) v = *p.field<int>(const_cast<contactd::DaemonConfig&>(d));
    if (perJoint(p)) v = p.joint_default;
    if (std::isnan(v)) continue;
    EXPECT_LE(p.lo, v) << p.key;
    EXPECT_GE(p.hi, v) << p.key;
  }
}

TEST(Parameters, AFileWithOnlyTheUrdfLoadsToTheTablesDefaults) {
  const contactd::DaemonConfig cfg = contactd::loadConfig(writeConfig("minimal", ""));
  const int n = cfg.model->n();
  for (const Parameter& p : parameters()) {
    if (p.kind == ParamKind::kUrdf) continue;
    std::string expected = contactd::defaultText(p);
    if (perJoint(p) && expected != "null") expected = repeated(expected, n);
    EXPECT_EQ(expected, contactd::valueText(p, cfg)) << p.key;
  }
  EXPECT_EQ(0.05, cfg.estimator.detector.base_threshold[0]) << "the documented default, N m";
}

TEST(Parameters, TheReferenceFileReadsBackAsTheTableWritesIt) {
  const contactd::DaemonConfig& cfg = contactd_test::defaultConfig();
  const int n = cfg.model->n();
  for (const Parameter& p : parameters()) {
    if (p.example) continue;  // the file's own value
    std::string expected = contactd::defaultText(p);
    if (perJoint(p) && expected != "null") expected = repeated(expected, n);
    EXPECT_EQ(expected, contactd::valueText(p, cfg)) << p.key;
  }
  EXPECT_EQ(0.005, cfg.estimator.observer.output_filter);
}

TEST(Parameters, EveryRangeIsEnforcedAndNamesTheKey) {
  for (const Parameter& p : parameters()) {
    if (p.kind != ParamKind::kNumber && p.kind != ParamKind::kInteger && p.kind != ParamKind::kPerJoint &&
        p.kind != ParamKind::kVector3)
      continue;
    std::ostringstream above, below;
    above.precision(17);
    below.precision(17);
    above << (p.kind == ParamKind::kInteger ? p.hi + 1 : p.hi + 1 + std::fabs(p.hi));
    below << (p.kind == ParamKind::kInteger ? p.lo - 1 : p.lo - 1 - std::fabs(p.lo));
    for (std::string v : {above.str(), below.str()}) {
      if (p.kind == ParamKind::kVector3) v = "[" + v + ", 0, 0]";
      const std::string path = writeConfig("range", yamlFor(p, v));
      const std::string err = loadError(path);
      EXPECT_NE(std::string::npos, err.find(path + ": " + p.key + ": ")) << p.key << " = " << v << ": " << err;
      EXPECT_NE(std::string::npos, err.find("must be")) << p.key << " = " << v << ": " << err;
    }
  }
}

TEST(Parameters, WrongTypesAndUnknownKeysNameTheKey) {
  std::set<std::string> sections;
  for (const Parameter& p : parameters()) {
    sections.insert(p.section());
    if (p.kind == ParamKind::kFlag || p.kind == ParamKind::kNumber || p.kind == ParamKind::kInteger) {
      const std::string path = writeConfig("type", yamlFor(p, "lots"));
      const std::string err = loadError(path);
      EXPECT_NE(std::string::npos, err.find(p.key + std::string(": wrong type"))) << p.key << ": " << err;
    }
  }
  for (const std::string& s : sections) {
    Parameter probe = parameters().front();
    const std::string key = s + ".no_such_key";
    probe.key = key.c_str();
    const std::string err = loadError(writeConfig("unknown", yamlFor(probe, "1")));
    EXPECT_NE(std::string::npos, err.find(key + ": unknown key")) << err;
  }
  const std::string err = loadError(writeConfig("unknown_top", "no_such_section: {}\n"));
  EXPECT_NE(std::string::npos, err.find("no_such_section: unknown key")) << err;
}

TEST(Parameters, RealtimeModeIsParsedOnce) {
  for (const contactd::RealtimeMode m : contactd::kRealtimeModes) {
    contactd::RealtimeMode got = contactd::RealtimeMode::kOff;
    EXPECT_TRUE(contactd::parseRealtimeMode(contactd::realtimeModeName(m), &got));
    EXPECT_EQ(m, got);
  }
  contactd::RealtimeMode got = contactd::RealtimeMode::kTry;
  EXPECT_FALSE(contactd::parseRealtimeMode("sometimes", &got));
  EXPECT_EQ(contactd::RealtimeMode::kTry, got);
  const contactd::DaemonConfig cfg = contactd::loadConfig(writeConfig("mode", "realtime:\n  mode: enforce\n"));
  EXPECT_EQ(contactd::RealtimeMode::kEnforce, cfg.realtime.mode);
  const std::string err = loadError(writeConfig("mode_bad", "realtime:\n  mode: sometimes\n"));
  EXPECT_NE(std::string::npos, err.find("realtime.mode: must be one of")) << err;
}

}  // namespace
