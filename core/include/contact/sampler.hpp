#pragma once
/// \file sampler.hpp
/// The filter's random numbers, with outputs defined here rather than left to
/// the standard library: std::normal_distribution and
/// std::uniform_real_distribution are implementation-defined, std::mt19937_64
/// is fully specified by the standard.
///
///   uniform(): (x >> 11) * 2^-53 for the next 64-bit output x, on [0, 1).
///   normal():  Marsaglia's polar method on pairs of uniforms,
///              u = 2 U1 - 1, v = 2 U2 - 1, s = u^2 + v^2, retried until
///              0 < s < 1; then u m and v m with m = sqrt(-2 ln s / s) are
///              two independent standard normals: u m is returned, v m kept
///              for the next call.
/// The only libm dependence is std::log (std::sqrt is exact under IEEE 754).

#include <cstdint>
#include <random>

namespace contact {

class Sampler {
 public:
  explicit Sampler(std::uint64_t seed) : rng_(seed) {}
  /// Uniform on [0, 1): the top 53 bits of one generator output.
  double uniform() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }
  /// Standard normal (polar method; every second call uses the kept value).
  double normal();

 private:
  std::mt19937_64 rng_;
  double spare_ = 0.0;
  bool have_spare_ = false;
};

}  // namespace contact
