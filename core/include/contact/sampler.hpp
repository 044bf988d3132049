#pragma once
/// \file sampler.hpp
/// The filter's random numbers: one generator, uniform and standard normal
/// draws.  Deterministic for a given seed.

#include <cstdint>
#include <random>

namespace contact {

class Sampler {
 public:
  explicit Sampler(std::uint64_t seed) : rng_(seed) {}
  /// Uniform on [0, 1).
  double uniform() { return uniform_(rng_); }
  /// Standard normal.
  double normal() { return normal_(rng_); }

 private:
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
};

}  // namespace contact
