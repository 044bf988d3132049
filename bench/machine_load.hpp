#pragma once
/// \file machine_load.hpp
/// What the machine did beside a benchmark: the steal time of /proc/stat
/// (time a hypervisor gave this VM's CPUs to someone else) over a run, and a
/// fixed-work loop to time beside a measured routine with the same clock, so
/// that a spike both see is the machine's, not the routine's.

#include <time.h>

#include <cstdint>
#include <cstdio>
#include <vector>

namespace bench_load {

/// Aggregate jiffies of the first line of /proc/stat.
struct CpuStat {
  std::uint64_t steal = 0;
  std::uint64_t total = 0;  ///< user + nice + system + idle + iowait + irq + softirq + steal
  bool valid = false;
};

inline CpuStat readCpuStat() {
  CpuStat s;
  std::FILE* f = std::fopen("/proc/stat", "r");
  if (!f) return s;
  unsigned long long v[8] = {};
  const int got = std::fscanf(f, "cpu %llu %llu %llu %llu %llu %llu %llu %llu", &v[0], &v[1], &v[2], &v[3], &v[4],
                              &v[5], &v[6], &v[7]);
  std::fclose(f);
  if (got < 4) return s;
  for (int i = 0; i < 8; ++i) s.total += v[i];
  s.steal = got >= 8 ? v[7] : 0;
  s.valid = true;
  return s;
}

/// Steal over [a, b] as a percentage of all CPU time, -1 when unknown.
inline double stealPercent(const CpuStat& a, const CpuStat& b) {
  if (!a.valid || !b.valid || b.total <= a.total) return -1.0;
  return 100.0 * static_cast<double>(b.steal - a.steal) / static_cast<double>(b.total - a.total);
}

/// A fixed amount of work that no compiler can remove or shorten: a
/// dependent chain of multiply-adds (one at a time), `iterations` long.
inline double fixedWork(long iterations, double seed) {
  volatile double sink = seed;
  double x = sink;
  for (long i = 0; i < iterations; ++i) x = x * 0.999999 + 1e-9;
  sink = x;
  return sink;
}

inline std::int64_t monotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

/// Iterations of fixedWork that take about `target_us` on this machine now
/// (the median of 201 timed runs of a trial length, scaled).
inline long calibrateFixedWork(double target_us) {
  const long trial = 20000;
  double t[201];
  for (double& x : t) {
    const std::int64_t t0 = monotonicNs();
    fixedWork(trial, 1.0);
    x = 1e-3 * static_cast<double>(monotonicNs() - t0);
  }
  // median by partial selection sort (201 values, start-up only)
  for (int i = 0; i <= 100; ++i)
    for (int j = i + 1; j < 201; ++j)
      if (t[j] < t[i]) {
        const double tmp = t[i];
        t[i] = t[j];
        t[j] = tmp;
      }
  const double per_iteration = t[100] / static_cast<double>(trial);
  return per_iteration > 0 ? static_cast<long>(target_us / per_iteration) : trial;
}

/// The machine's interruptions of this thread: for `seconds` it reads the
/// monotonic clock back to back, and a step over `gap_ns` between two reads
/// (one read takes about 30 ns here) is time the thread did not run: a timer
/// tick, an interrupt, the hypervisor.  Steal (/proc/stat) counts only what
/// the hypervisor reports; this counts every stop.  The gaps are appended
/// (us) so that several scans spread over a run can be pooled.
inline double scanInterruptions(double seconds, std::vector<double>* gaps_us, std::int64_t gap_ns = 2000) {
  const std::int64_t start = monotonicNs();
  const std::int64_t end = start + static_cast<std::int64_t>(seconds * 1e9);
  std::int64_t prev = start;
  for (;;) {
    const std::int64_t t = monotonicNs();
    if (t - prev > gap_ns) gaps_us->push_back(1e-3 * static_cast<double>(t - prev));
    prev = t;
    if (t >= end) break;
  }
  return 1e-9 * static_cast<double>(prev - start);
}

}  // namespace bench_load
