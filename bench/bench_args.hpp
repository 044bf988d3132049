#pragma once
/// \file bench_args.hpp
/// The benchmarks' command-line numbers: read whole, within bounds, or a
/// message naming the tool and the option (the caller exits with 2).

#include <cstdio>
#include <cstdlib>

namespace bench_args {

/// *out = v when v is a number in [lo, hi]; else false and a message.
inline bool number(const char* tool, const char* option, const char* v, double lo, double hi, double* out) {
  char* end = nullptr;
  const double x = std::strtod(v, &end);
  if (end == v || *end != '\0' || !(x >= lo && x <= hi)) {
    std::fprintf(stderr, "%s: %s must be a number in [%g, %g], got '%s'\n", tool, option, lo, hi, v);
    return false;
  }
  *out = x;
  return true;
}

}  // namespace bench_args
