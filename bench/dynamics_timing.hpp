#pragma once
/// \file dynamics_timing.hpp
/// Header-only timing harness shared by bench_dynamics_loop (our library, main
/// build) and bench_pinocchio (Pinocchio from the pin wheel, bench/pinocchio/),
/// so that both read the same states file and time every quantity with the
/// same loop and the same statistics.
///
/// The two live in separate executables because the wheel bundles its own
/// urdfdom and assimp, which must not be loaded beside Debian's.
///
/// Loop: one call per state, cycling through all states of the file; a batch
/// is one pass over the states, timed with std::chrono::steady_clock; the
/// figure per batch is ns per call.  One untimed warm-up batch comes first.
/// No Eigen or project type here: both sides include it.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace bench_timing {

/// Joint states read from a states file: n_states rows of q (n values, rad)
/// then qdot (n values, rad/s).
struct States {
  int n = 0;                              ///< joints per state
  std::vector<std::vector<double>> q;     ///< n_states x n, rad
  std::vector<std::vector<double>> qdot;  ///< n_states x n, rad/s
  int size() const { return static_cast<int>(q.size()); }
};

/// Read a states file.  Format (text): a header line "n_states n", then one
/// line per state with 2 n numbers, q then qdot.  Lines starting with '#'
/// are skipped.  Throws std::runtime_error naming the file on bad input.
inline States readStates(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open states file");
  std::string line;
  auto next = [&](std::string& out) {
    while (std::getline(in, out))
      if (!out.empty() && out[0] != '#') return true;
    return false;
  };
  if (!next(line)) throw std::runtime_error(path + ": empty states file");
  States s;
  int count = 0;
  {
    std::istringstream hdr(line);
    if (!(hdr >> count >> s.n) || count <= 0 || s.n <= 0)
      throw std::runtime_error(path + ": bad header, want \"n_states n_joints\"");
  }
  for (int k = 0; k < count; ++k) {
    if (!next(line)) throw std::runtime_error(path + ": only " + std::to_string(k) + " states");
    std::istringstream row(line);
    std::vector<double> q(s.n), qd(s.n);
    for (double& x : q)
      if (!(row >> x)) throw std::runtime_error(path + ": state " + std::to_string(k) + ": short row");
    for (double& x : qd)
      if (!(row >> x)) throw std::runtime_error(path + ": state " + std::to_string(k) + ": short row");
    s.q.push_back(std::move(q));
    s.qdot.push_back(std::move(qd));
  }
  return s;
}

/// Keeps the compiler from discarding a result it can see is unused: the
/// asm may read anything through the address.
template <class T>
inline void doNotOptimize(T const& value) {
  asm volatile("" : : "g"(&value) : "memory");
}
/// Compiler barrier: memory written before must really be written.
inline void clobberMemory() { asm volatile("" : : : "memory"); }

/// Order-sensitive weighted sum of a quantity's values over all states, used
/// to check that both executables computed the same numbers on the same
/// states.  Both must feed values in the same order.
class Checksum {
 public:
  void add(double x) {
    sum_ += x * (1.0 + static_cast<double>(index_ % 13) / 13.0);
    ++index_;
  }
  double value() const { return sum_; }

 private:
  double sum_ = 0.0;
  long index_ = 0;
};

/// Times of each batch, ns per call: wall time (steady_clock) and the
/// thread's CPU time.  On a shared machine the wall time includes time the
/// thread was descheduled; the CPU time does not (it still includes cache
/// and frequency effects of the neighbours).
struct Timing {
  std::vector<double> wall_ns;
  std::vector<double> cpu_ns;
};

/// CPU time of the calling thread, ns.
inline double threadCpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e9 * static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec);
}

/// p-quantile (0..1) of xs, linear interpolation between order statistics.
inline double quantile(std::vector<double> xs, double p) {
  if (xs.empty()) return 0.0;
  std::sort(xs.begin(), xs.end());
  const double pos = p * static_cast<double>(xs.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(pos);
  const std::size_t hi = std::min(lo + 1, xs.size() - 1);
  return xs[lo] + (pos - static_cast<double>(lo)) * (xs[hi] - xs[lo]);
}

/// Time call(k) for k = 0..n_states-1, `batches` times after one warm-up
/// batch.  call must make its own result observable (doNotOptimize).
template <class Call>
Timing timeCalls(int n_states, int batches, Call&& call) {
  using Clock = std::chrono::steady_clock;
  for (int k = 0; k < n_states; ++k) call(k);  // warm-up: caches, branch predictors, page faults
  Timing t;
  t.wall_ns.reserve(static_cast<std::size_t>(batches));
  t.cpu_ns.reserve(static_cast<std::size_t>(batches));
  for (int b = 0; b < batches; ++b) {
    clobberMemory();
    const double c0 = threadCpuNs();
    const auto t0 = Clock::now();
    for (int k = 0; k < n_states; ++k) call(k);
    clobberMemory();
    const auto t1 = Clock::now();
    const double c1 = threadCpuNs();
    const double ns = static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count());
    t.wall_ns.push_back(ns / n_states);
    t.cpu_ns.push_back((c1 - c0) / n_states);
  }
  return t;
}

/// Command line shared by both executables.
struct Options {
  std::string states_path;
  std::string urdf_path;
  int batches = 20;
  std::vector<std::string> only;  ///< quantity keys to run; empty = all
  bool wants(const std::string& key) const {
    return only.empty() || std::find(only.begin(), only.end(), key) != only.end();
  }
};

inline void usage(const char* prog, const char* what) {
  std::printf(
      "usage: %s --states FILE --urdf FILE [--batches N] [--only KEY[,KEY...]]\n"
      "\n"
      "Times %s on the states in FILE (header \"n_states n\", then per line q then\n"
      "qdot) with one call per state, one pass over the states per batch, N batches\n"
      "(default 20) after a warm-up pass.  Prints one tab-separated line per quantity:\n"
      "  key label wall_median wall_p90 wall_min cpu_median checksum wall_batches cpu_batches\n"
      "(ns per call; the batch lists are comma-separated; wall = steady_clock, cpu =\n"
      "the thread's CPU time).  Rows with the same key in both executables compute the same\n"
      "or an equivalent quantity; the checksum of rows marked '=' in the label must\n"
      "agree between them.\n",
      prog, what);
}

/// Parse argv; prints usage and exits on --help or bad arguments.
inline Options parseOptions(int argc, char** argv, const char* what) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s: %s needs a value\n", argv[0], a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      usage(argv[0], what);
      std::exit(0);
    } else if (a == "--states") {
      o.states_path = value();
    } else if (a == "--urdf") {
      o.urdf_path = value();
    } else if (a == "--batches") {
      o.batches = std::atoi(value().c_str());
    } else if (a == "--only") {
      std::stringstream ss(value());
      std::string key;
      while (std::getline(ss, key, ',')) o.only.push_back(key);
    } else {
      std::fprintf(stderr, "%s: unknown argument %s (try --help)\n", argv[0], a.c_str());
      std::exit(2);
    }
  }
  if (o.states_path.empty() || o.urdf_path.empty() || o.batches <= 0) {
    usage(argv[0], what);
    std::exit(2);
  }
  return o;
}

/// Print one result line (see usage()).
inline void report(const std::string& key, const std::string& label, const Timing& t, double checksum) {
  std::printf("%s\t%s\t%.2f\t%.2f\t%.2f\t%.2f\t%.17g\t", key.c_str(), label.c_str(), quantile(t.wall_ns, 0.5),
              quantile(t.wall_ns, 0.9), quantile(t.wall_ns, 0.0), quantile(t.cpu_ns, 0.5), checksum);
  for (std::size_t i = 0; i < t.wall_ns.size(); ++i) std::printf(i ? ",%.2f" : "%.2f", t.wall_ns[i]);
  std::printf("\t");
  for (std::size_t i = 0; i < t.cpu_ns.size(); ++i) std::printf(i ? ",%.2f" : "%.2f", t.cpu_ns[i]);
  std::printf("\n");
  std::fflush(stdout);
}

}  // namespace bench_timing
