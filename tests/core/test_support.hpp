#pragma once
// What the core's tests share: the reference robot's URDF and the one
// synthetic joint-state generator (tests/support/, contact_testing/synthetic.hpp).
#include <string>

#include "contact_testing/synthetic.hpp"

namespace contact::testing {
inline const std::string kLwrUrdf = std::string(CONTACT_SOURCE_DIR) + "/config/lwr4plus/lwr4plus.urdf";
}  // namespace contact::testing
