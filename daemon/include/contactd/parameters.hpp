#pragma once
/// \file parameters.hpp
/// The one table of contactd's configuration parameters: for every YAML key
/// the member of DaemonConfig it sets, its kind (how it is read and checked),
/// range, unit, meaning and default.  The loader (config.cpp) reads the file
/// from it, `contactd --check-config` prints every value from it, and
/// `contactd --print-parameters` writes config/lwr4plus.yaml and the README's
/// configuration section from it (tests/daemon/test_parameters.sh fails when
/// either has drifted).  Adding a key is one line in parameters.cpp.
///
/// Defaults are not in the table but in the struct members it points to
/// (a default-constructed DaemonConfig), except per-joint vectors, which are
/// sized once the URDF is read: their value for every joint is in the table.

#include <cstdint>
#include <map>
#include <string>
#include <variant>
#include <vector>

#include "contactd/config.hpp"

namespace contactd {

/// How a parameter's YAML value is read and checked.
enum class ParamKind {
  kNumber,          ///< a number in [lo, hi]
  kInteger,         ///< an integer in [lo, hi]
  kSeed,            ///< a non-negative 64-bit integer
  kFlag,            ///< true or false
  kMode,            ///< off | try | enforce (RealtimeMode)
  kPerJoint,        ///< one number in [lo, hi] per joint, or one for every joint
  kSign,            ///< kPerJoint whose values are 1 or -1
  kVector3,         ///< exactly three numbers in [lo, hi]
  kUrdf,            ///< required path, relative to the file
  kPackages,        ///< mapping of package names to folders (relative to the file)
  kGeometry,        ///< collision | visual
  kForceFrame,      ///< base | link | auto
  kLinkName,        ///< a URDF link name, or empty
  kNames,           ///< a list of URDF link names
  kPositions,       ///< mapping of URDF joint names to numbers
  kLcmUrl,          ///< PROVIDER://[ADDRESS][?OPTIONS], lcmUrlProblem
  kChannel,         ///< LCM channel name (channelNameProblem), unique among the kChannel keys
  kKeyFile,         ///< empty or a key file (relative to the file), readKeyFile
  kModelErrorFile,  ///< empty or contact-identify's model_error.yaml (relative to the file), readModelError
};

/// Where a parameter's value lives: a function giving the member of a DaemonConfig.
template <typename T>
using Field = T* (*)(DaemonConfig&);
using ParamTarget =
    std::variant<Field<double>, Field<int>, Field<std::uint64_t>, Field<bool>, Field<RealtimeMode>,
                 Field<contact::VecN>, Field<contact::Vec3>, Field<std::string>, Field<contact::PackageMap>,
                 Field<std::vector<std::string>>, Field<std::map<std::string, double>>>;

struct Parameter {
  const char* key;     ///< YAML key path, e.g. "detector.base_threshold"
  ParamKind kind;      ///< how it is read and checked
  ParamTarget target;  ///< the member it sets
  double lo;           ///< range (kNumber, kInteger, kPerJoint, kSign, kVector3)
  double hi;
  const char* unit;      ///< SI unit, "" for a count, a ratio, a name or a switch
  const char* meaning;   ///< one sentence
  double joint_default;  ///< kPerJoint and kSign: the value for every joint (NaN: none, the vector stays empty)
  const char* example;   ///< YAML text config/lwr4plus.yaml gives instead of the default (nullptr: the default)
  const char* note;      ///< comment lines the YAML has above the key (nullptr: none)

  /// The section's key path ("observer.friction") and the last key ("viscous").
  std::string section() const;
  std::string leaf() const;
  /// The member in cfg (the type must be the one target holds).
  template <typename T>
  T* field(DaemonConfig& cfg) const {
    return std::get<Field<T>>(target)(cfg);
  }
};

/// Every parameter, in the file's order (sections together).
const std::vector<Parameter>& parameters();
/// The parameter with this key path, nullptr if none.
const Parameter* findParameter(const std::string& key);
/// The comment beside a section's key in the YAML ("" if none).
const char* sectionComment(const std::string& section);

/// The default as YAML text ("null" for a per-joint vector without one).
std::string defaultText(const Parameter& p);
/// The value cfg holds, as YAML text.
std::string valueText(const Parameter& p, const DaemonConfig& cfg);
/// The range, e.g. "[0, 10]", "true | false", "off | try | enforce".
std::string rangeText(const Parameter& p);

/// config/lwr4plus.yaml as the table writes it.
std::string parametersYaml();
/// The README's configuration table (between its parameters:begin and parameters:end markers).
std::string parametersMarkdown();
/// One line per parameter: "key = value unit" (for --check-config).
std::string parameterValues(const DaemonConfig& cfg);

}  // namespace contactd
