#pragma once
// What the core's tests share: the reference robot's URDF, the one
// synthetic joint-state generator (tests/support/, contact_testing/synthetic.hpp)
// and a small fixed pseudo-random sequence.
#include <cstdint>
#include <string>

#include "contact_testing/synthetic.hpp"

namespace contact::testing {
inline const std::string kLwrUrdf = std::string(CONTACT_SOURCE_DIR) + "/config/lwr4plus/lwr4plus.urdf";

/// Knuth's MMIX linear congruential generator: the same numbers on every
/// platform, from a seed.
class Lcg {
 public:
  explicit Lcg(std::uint64_t seed) : state_(seed) {}
  /// Uniform on [0, 1): the top 53 bits of the next state.
  double unit() {
    state_ = state_ * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state_ >> 11) * (1.0 / 9007199254740992.0);
  }
  /// Uniform on [-1, 1).
  double symmetric() { return unit() * 2.0 - 1.0; }

 private:
  std::uint64_t state_;
};
}  // namespace contact::testing
