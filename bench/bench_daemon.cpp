// contactd's per-cycle compute and replay throughput (no timing asserts).
//
//   bench_daemon [--config FILE] [--seconds S] [--joints-config FILE] [--least-dump FILE] [--sections LIST]
//   valgrind --tool=callgrind --collect-atstart=no bench_daemon --collect heavy|light [--seconds S] [--config FILE]
//
// --collect: instructions per filter-running cycle, heavy (ends an iteration
// or starts the filter) and light apart, deterministic where time is not.  A
// first pass over the synthetic link-6 scenario (0.5 s contact-free, S s of
// contact) records which cycles are heavy; a second pipeline on the same
// samples (the same cycles: everything is deterministic) collects only the
// asked-for kind (CALLGRIND_TOGGLE_COLLECT around each; a no-op outside
// valgrind).  Instructions per cycle = callgrind's total / the count printed.
//
// 1. Pipeline::onJointState per sample with the default config on the
//    synthetic link-6 scenario (paper trajectory, 20 N push): contact-free
//    samples, and S seconds (default 60 = 60,000 samples) with the particle
//    filter running: median, p90, p99, p99.9 and max, us.  Beside it, in the
//    same loop (one after each cycle), a fixed-work baseline of about the
//    filter cycle's median length, timed with the same clock: its tail is
//    the machine's (preemption, steal, frequency), so the cycle's p99 is
//    printed beside the baseline's and as a ratio to it.  The steal time of
//    /proc/stat over the run is printed too.
//    1a. The same cycles in 5 runs (section 1's first), each followed by a
//    1 s scan of the machine's stops of this thread (the monotonic clock
//    read back to back: steps over 2 us): every run's distribution, steal
//    and fixed-work tail, the median of the runs' p99, and per cycle the
//    least of the runs (the work is deterministic, so that is the cycle's
//    own cost where the machine left it alone at least once), beside the
//    stops per second and their lengths.  A stop of ~20 us in 0.5-1 % of
//    the cycles is what moves a p99; the fixed-work loop's p99 misses it
//    when fewer than 1 % of its cycles are hit.  --least-dump FILE writes
//    1a's per-cycle times (cycle, least, each run's), to see which cycles
//    of the work are the slow ones.
//    1b. Contact-free cycles with the detector's model-error term off and on
//    (a dense 64 x 64 factor: 43 regressor columns, friction and offsets,
//    the size contact-identify --friction --offsets writes for the LWR4+),
//    alternating runs in the same process.
// 2. The same with 50/100/200/500/1000 particles: with the configured
//    particles_per_cycle, and with every particle moved every sample.
//    Then where the filter-running cycle goes, per stage (dynamics, residual,
//    detector, pseudoinversion, evidence window, particle closest-point
//    queries, particle likelihoods, mode tracking, resampling, reported
//    modes; "other": decode, checks, encode), mean us per cycle, for each
//    particle count (contact/stage_profile.hpp; timers on in this run only).
// 3. Replay throughput: a log of the scenario through contactd's replay
//    (log read, pipeline, log write), samples per second of wall and CPU time.
// 4. Cost against joint count: the LWR4+ (7 joints, --config) and a
//    generated 12-joint arm (--joints-config, default config/serial12/contactd.yaml,
//    written by config/generate/make_serial12.py), the same defaults, the same
//    scenario shape (trajectory (13) about a bent pose, a 20 N push tilted
//    25 deg on the second-to-last link from 0.5 s, 10 s of contact), run
//    alternately 3 times each: contact-free and filter-running cycles.
// Times come from CLOCK_MONOTONIC (wall): on a loaded machine they include
// preemption; the CPU-time figure of the replay does not.
// --sections LIST runs only the sections named (e.g. --sections 1 for the
// filter cycle's p99 alone, about 7 x S s); an unknown option, a missing
// value or a --seconds outside [0.1, 3600] stops with a message (exit 2).

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <random>

#include <valgrind/callgrind.h>
#include <lcm/lcm-cpp.hpp>

#include "bench_args.hpp"
#include "contact/stage_profile.hpp"
#include "contactd/config.hpp"
#include "contactd/pipeline.hpp"
#include "contactd/replay.hpp"
#include "contactd_testing/synthetic_scenario.hpp"
#include "machine_load.hpp"

namespace {

std::int64_t nowNs(clockid_t clock = CLOCK_MONOTONIC) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

class NullSink : public contactd::Sink {
 public:
  void publish(const std::string&, const std::uint8_t*, int size, std::int64_t) override { bytes += size; }
  long bytes = 0;
};

struct Stats {
  std::size_t n = 0;
  double p50 = 0, p90 = 0, p99 = 0, p999 = 0, max = 0, mean = 0;
};

Stats stats(std::vector<double> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  const auto at = [&](double p) {
    const auto r = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, r == 0 ? 0 : r - 1)];
  };
  s.p50 = at(0.5);
  s.p90 = at(0.9);
  s.p99 = at(0.99);
  s.p999 = at(0.999);
  s.max = v.back();
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  return s;
}

void printStats(const char* what, const Stats& s) {
  std::printf("  %-34s n=%6zu  p50 %7.1f  p90 %7.1f  p99 %7.1f  p99.9 %7.1f  max %8.1f  mean %7.1f us\n", what, s.n,
              s.p50, s.p90, s.p99, s.p999, s.max, s.mean);
}

/// The kind of each cycle from the pipeline's output: 0 the filter not
/// running, 1 light (a share of the particles moved and weighed), 2 heavy
/// (the cycle that ends an iteration or starts the filter).
class CycleKind {
 public:
  int next(const contact::EstimatorOutput& out) {
    const int kind = !out.cpf.active ? 0 : (!was_active_ || out.cpf.iteration != last_iteration_) ? 2 : 1;
    was_active_ = out.cpf.active;
    last_iteration_ = out.cpf.iteration;
    return kind;
  }

 private:
  bool was_active_ = false;
  int last_iteration_ = 0;
};

/// The synthetic link-6 scenario: `onset` s contact-free, then `seconds` of contact.
contactd_testing::SyntheticConfig link6Scenario(double onset, double seconds) {
  contactd_testing::SyntheticConfig sc;
  sc.onset = onset;
  sc.duration = sc.onset + seconds + 0.5;
  sc.tilt_axis_L = contact::Vec3::UnitY();
  return sc;
}

/// Per-sample times (us) of a run, split by the filter's state.
struct Run {
  std::vector<double> contact_free, filter_active, other;
  std::vector<double> baseline;  ///< fixed work after each filter-running cycle, us (when asked for)
  double steal_pct = -1.0;       ///< /proc/stat steal over the run
  contact::StageProfile stages;  ///< filter-running cycles only (when profiled)
  double active_ns = 0.0;        ///< their total wall time
  /// The same split by kind of filter-running cycle: light (a share of the
  /// particles moved and weighed) and heavy (the cycle that ends an
  /// iteration: weights, modes, the window's reference, resampling; or the
  /// one that starts the filter).
  std::vector<double> light, heavy;
  /// Per cycle (when profiled): us per stage, then "other" (the cycle's
  /// time outside every stage).  Kept per cycle for the medians: on a loaded
  /// machine a single preempted cycle moves a stage's mean by microseconds.
  using StageTimes = std::array<double, contact::StageProfile::kStages + 1>;
  std::vector<StageTimes> light_stages, heavy_stages;
};

Run runPipeline(const contactd::DaemonConfig& cfg, const contactd_testing::SyntheticScenario& s,
                long baseline_iterations = 0, bool profile = false) {
  NullSink sink;
  contactd::Pipeline p(cfg, sink);
  Run r;
  r.contact_free.reserve(static_cast<std::size_t>(s.size()));
  r.filter_active.reserve(static_cast<std::size_t>(s.size()));
  if (baseline_iterations > 0) r.baseline.reserve(static_cast<std::size_t>(s.size()));
  const bench_load::CpuStat stat0 = bench_load::readCpuStat();
  contact::StageProfile running, before;
  if (profile) contact::setStageProfile(&running);
  CycleKind kinds;
  for (int k = 0; k < s.size(); ++k) {
    const auto& m = s.encoded(k);
    before = running;
    const std::int64_t t0 = nowNs();
    p.onJointState(m.data(), static_cast<int>(m.size()));
    const double us = 1e-3 * static_cast<double>(nowNs() - t0);
    const auto& out = p.lastOutput();
    const int kind = kinds.next(out);
    if (out.cpf.active) {
      r.filter_active.push_back(us);
      const bool heavy = kind == 2;
      (heavy ? r.heavy : r.light).push_back(us);
      Run::StageTimes st{};
      st.back() = us;
      for (int i = 0; i < contact::StageProfile::kStages; ++i) {
        r.stages.ns[i] += running.ns[i] - before.ns[i];
        r.stages.calls[i] += running.calls[i] - before.calls[i];
        st[static_cast<std::size_t>(i)] = 1e-3 * static_cast<double>(running.ns[i] - before.ns[i]);
        st.back() -= st[static_cast<std::size_t>(i)];
      }
      if (profile) (heavy ? r.heavy_stages : r.light_stages).push_back(st);
      r.active_ns += 1e3 * us;
      if (baseline_iterations > 0) {
        const std::int64_t b0 = nowNs();
        bench_load::fixedWork(baseline_iterations, us);
        r.baseline.push_back(1e-3 * static_cast<double>(nowNs() - b0));
      }
    } else if (!out.in_contact && !s.truth(k).active)
      r.contact_free.push_back(us);
    else
      r.other.push_back(us);
  }
  contact::setStageProfile(nullptr);
  r.steal_pct = bench_load::stealPercent(stat0, bench_load::readCpuStat());
  return r;
}

/// 1a. The same cycles in kRepeats runs (the first is section 1's), with a
/// scan of the machine's interruptions after each.  Everything is
/// deterministic, so cycle k does the same work in every run: per cycle the
/// least of the runs is its cost where the machine left it alone at least
/// once, the work's own distribution; a run's excess over it is the
/// machine's.  A cycle slowed by 5 us or more over its least is counted per
/// second of filter time, beside the scans' stops of 5 us or more per
/// second: if the machine's stops are what slows the cycles, the two agree.
void repeatedRuns(const contactd::DaemonConfig& cfg, const contactd_testing::SyntheticScenario& scen,
                  long baseline_iterations, const Run& first, const std::string& least_dump) {
  constexpr int kRepeats = 5;
  constexpr double kScanSeconds = 1.0;
  std::vector<Run> runs;
  runs.push_back(first);
  std::vector<double> gaps;
  double scanned = bench_load::scanInterruptions(kScanSeconds, &gaps);
  for (int k = 1; k < kRepeats; ++k) {
    runs.push_back(runPipeline(cfg, scen, baseline_iterations));
    scanned += bench_load::scanInterruptions(kScanSeconds, &gaps);
  }
  std::printf(
      "\n1a. the same cycles in %d runs (run 1 is the one above), each followed by a %.0f s scan of the\n"
      "    machine's stops of this thread (clock read back to back, steps over 2 us):\n",
      kRepeats, kScanSeconds);
  const std::size_t n = runs[0].filter_active.size();
  std::vector<double> least = runs[0].filter_active;
  bool same = true;
  for (const Run& r : runs) {
    same = same && r.filter_active.size() == n;
    if (!same) break;
    for (std::size_t i = 0; i < n; ++i) least[i] = std::min(least[i], r.filter_active[i]);
  }
  std::vector<double> p99s;
  for (int k = 0; k < kRepeats; ++k) {
    const Run& r = runs[static_cast<std::size_t>(k)];
    char label[64];
    std::snprintf(label, sizeof label, "filter running, run %d of %d", k + 1, kRepeats);
    const Stats f = stats(r.filter_active), b = stats(r.baseline);
    printStats(label, f);
    p99s.push_back(f.p99);
    long slowed = 0;
    double busy_s = 0.0;
    for (std::size_t i = 0; same && i < n; ++i) {
      slowed += r.filter_active[i] >= least[i] + 5.0 ? 1 : 0;
      busy_s += 1e-6 * r.filter_active[i];
    }
    std::printf(
        "    run %d: steal %.2f %%, fixed work p50 %.1f p99 %.1f us; cycles slowed >= 5 us over their least "
        "%.2f %% (%.0f per s of filter time)\n",
        k + 1, r.steal_pct, b.p50, b.p99, same ? 100.0 * static_cast<double>(slowed) / static_cast<double>(n) : -1.0,
        same && busy_s > 0 ? static_cast<double>(slowed) / busy_s : -1.0);
  }
  std::sort(p99s.begin(), p99s.end());
  std::printf("  filter p99, median of the %d runs: %.1f us (runs %.1f-%.1f)\n", kRepeats, p99s[kRepeats / 2],
              p99s.front(), p99s.back());
  if (same) {
    printStats("the work's own: least of the runs", stats(least));
    if (!least_dump.empty()) {
      FILE* f = std::fopen(least_dump.c_str(), "w");
      if (f == nullptr) {
        std::fprintf(stderr, "bench_daemon: cannot write %s\n", least_dump.c_str());
      } else {
        std::fprintf(f, "# filter-running cycle, its least over the runs (us), then each run's (us)\n");
        for (std::size_t i = 0; i < n; ++i) {
          std::fprintf(f, "%zu %.3f", i, least[i]);
          for (const Run& r : runs) std::fprintf(f, " %.3f", r.filter_active[i]);
          std::fprintf(f, "\n");
        }
        std::fclose(f);
        std::printf("  per-cycle times written to %s\n", least_dump.c_str());
      }
    }
  } else
    std::printf("  the runs' filter cycles differ in number: no per-cycle least\n");
  const long over5 = std::count_if(gaps.begin(), gaps.end(), [](double g) { return g >= 5.0; });
  const Stats g = stats(gaps);  // the same percentiles as every other line
  std::printf(
      "  machine: %.0f stops per s (%.0f of 5 us or more), p50 %.1f p90 %.1f p99 %.1f max %.1f us, %.2f %% of "
      "the time (%.1f s scanned)\n",
      static_cast<double>(g.n) / scanned, static_cast<double>(over5) / scanned, g.p50, g.p90, g.p99, g.max,
      100.0 * 1e-6 * g.mean * static_cast<double>(g.n) / scanned, scanned);
}

/// --collect: callgrind collects only the heavy (or light) filter cycles.
int collectCycles(const contactd::DaemonConfig& cfg, double seconds, bool want_heavy) {
  const contactd_testing::SyntheticScenario scen(*cfg.model, *cfg.surfaces, link6Scenario(0.5, seconds));
  std::vector<int> kind(static_cast<std::size_t>(scen.size()), 0);
  {
    NullSink sink;
    contactd::Pipeline p(cfg, sink);
    CycleKind kinds;
    for (int k = 0; k < scen.size(); ++k) {
      const auto& m = scen.encoded(k);
      p.onJointState(m.data(), static_cast<int>(m.size()));
      kind[static_cast<std::size_t>(k)] = kinds.next(p.lastOutput());
    }
  }
  NullSink sink;
  contactd::Pipeline p(cfg, sink);
  const int want = want_heavy ? 2 : 1;
  long count = 0, heavy = 0, light = 0;
  for (int k = 0; k < scen.size(); ++k) {
    const auto& m = scen.encoded(k);
    const int kd = kind[static_cast<std::size_t>(k)];
    if (kd == want) CALLGRIND_TOGGLE_COLLECT;
    p.onJointState(m.data(), static_cast<int>(m.size()));
    if (kd == want) CALLGRIND_TOGGLE_COLLECT;
    count += kd == want ? 1 : 0;
    heavy += kd == 2 ? 1 : 0;
    light += kd == 1 ? 1 : 0;
  }
  std::printf("collected %s cycles: %ld (heavy %ld, light %ld)\n", want_heavy ? "heavy" : "light", count, heavy, light);
  return 0;
}

}  // namespace

constexpr const char* kUsage =
    "usage: bench_daemon [--config FILE] [--seconds S] [--joints-config FILE] [--least-dump FILE]\n"
    "                    [--sections LIST]\n"
    "       bench_daemon --collect heavy|light [--seconds S] [--config FILE]   (under callgrind)\n"
    "  --config FILE         contactd configuration (default: config/lwr4plus.yaml)\n"
    "  --seconds S           seconds of contact in sections 1 and 1a (default 60; 0.1-3600)\n"
    "  --joints-config FILE  the second arm of section 4 (default: config/serial12/contactd.yaml)\n"
    "  --least-dump FILE     section 1a's per-cycle times, one line per cycle\n"
    "  --sections LIST       the sections to run, comma-separated, of 1 (with 1a), 1b, 2, 3, 4 (default: all)\n";

int main(int argc, char** argv) {
  std::string config = std::string(CONTACT_SOURCE_DIR) + "/config/lwr4plus.yaml";
  double seconds = 60.0;
  std::string joints_config = std::string(CONTACT_SOURCE_DIR) + "/config/serial12/contactd.yaml";
  std::string collect;     // heavy | light: callgrind instructions per cycle of that kind (collectCycles)
  std::string least_dump;  // section 1a's per-cycle times (the least and every run's), one line per cycle
  std::string sections = "1,1b,2,3,4";
  bool sections_given = false;
  for (int i = 1; i < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    }
    if (a != "--config" && a != "--seconds" && a != "--joints-config" && a != "--collect" && a != "--least-dump" &&
        a != "--sections") {
      std::fprintf(stderr, "bench_daemon: unknown option '%s'\n%s", a.c_str(), kUsage);
      return 2;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "bench_daemon: %s needs a value\n%s", a.c_str(), kUsage);
      return 2;
    }
    const std::string v = argv[i + 1];
    if (a == "--config") {
      config = v;
    } else if (a == "--seconds") {
      if (!bench_args::number("bench_daemon", "--seconds", v.c_str(), 0.1, 3600.0, &seconds)) return 2;
    } else if (a == "--joints-config") {
      joints_config = v;
    } else if (a == "--collect") {
      collect = v;
    } else if (a == "--least-dump") {
      least_dump = v;
    } else {
      sections = v;
      sections_given = true;
    }
  }
  bool run_section[5] = {false, false, false, false, false};  // 1, 1b, 2, 3, 4
  {
    static const char* const kNames[5] = {"1", "1b", "2", "3", "4"};
    std::size_t from = 0;
    while (from <= sections.size()) {
      const std::size_t comma = std::min(sections.find(',', from), sections.size());
      const std::string name = sections.substr(from, comma - from);
      const int k =
          static_cast<int>(std::find_if(kNames, kNames + 5, [&](const char* n) { return name == n; }) - kNames);
      if (k == 5) {
        std::fprintf(stderr, "bench_daemon: --sections: unknown section '%s' (of 1, 1b, 2, 3, 4, comma-separated)\n",
                     name.c_str());
        return 2;
      }
      run_section[k] = true;
      from = comma + 1;
    }
  }
  if (!least_dump.empty() && !run_section[0]) {
    std::fprintf(stderr, "bench_daemon: --least-dump writes section 1a's times, but --sections '%s' leaves out 1\n",
                 sections.c_str());
    return 2;
  }
  if (!collect.empty() && sections_given) {
    std::fprintf(stderr, "bench_daemon: --collect runs no section; leave out --sections '%s'\n", sections.c_str());
    return 2;
  }
  if (!collect.empty() && collect != "heavy" && collect != "light") {
    std::fprintf(stderr, "bench_daemon: --collect must be heavy or light, got '%s'\n", collect.c_str());
    return 2;
  }
  const contactd::DaemonConfig cfg = contactd::loadConfig(config);
  if (!collect.empty()) return collectCycles(cfg, seconds, collect == "heavy");
  std::printf("bench_daemon: %s, %d particles (%d per cycle), 1 kHz synthetic link-6 scenario\n", config.c_str(),
              cfg.estimator.cpf.num_particles, cfg.estimator.cpf.particles_per_cycle);

  // 1. Default config: 5 s contact-free, then `seconds` of contact.
  const contactd_testing::SyntheticConfig sc = link6Scenario(5.0, seconds);
  const contactd_testing::SyntheticScenario scen(*cfg.model, *cfg.surfaces, sc);
  if (run_section[0]) {
    const Run warm = runPipeline(cfg, scen);  // page in code and data once
    const double target_us = stats(warm.filter_active).p50;
    const long iterations = bench_load::calibrateFixedWork(target_us);
    const Run r = runPipeline(cfg, scen, iterations);
    std::printf("\n1. per-cycle compute, Pipeline::onJointState (decode, checks, estimator, encode):\n");
    printStats("contact-free", stats(r.contact_free));
    const Stats f = stats(r.filter_active), b = stats(r.baseline);
    printStats("filter running", f);
    printStats("  light (part of the particles)", stats(r.light));
    printStats("  heavy (iteration end, start)", stats(r.heavy));
    printStats("contact, filter not yet running", stats(r.other));
    printStats("baseline: fixed work, same loop", b);
    std::printf("  %-34s p50 %7.2f  p99 %7.2f  p99.9 %7.2f  max %8.2f   (machine: baseline p99 / p50 %.2f)\n",
                "ratio filter / baseline", f.p50 / b.p50, f.p99 / b.p99, f.p999 / b.p999, f.max / b.max, b.p99 / b.p50);
    std::printf("  steal over the run: %.2f %% of CPU time (/proc/stat; -1: unknown)\n", r.steal_pct);
    std::printf("  filter p99 %.1f us; the same ratio to a quiet baseline (p99 = p50): %.1f us\n", f.p99,
                f.p99 * b.p50 / b.p99);
    repeatedRuns(cfg, scen, iterations, r, least_dump);
  }

  // 1b. Model-error term off / on, contact-free cycles (the filter is off there).
  if (run_section[1]) {
    contactd::DaemonConfig on = cfg;
    contact::ModelErrorConfig& me = on.estimator.detector.model_error;
    me.columns.clear();
    for (int c = 0; c < 70 && me.columns.size() < 43; c += 1 + (c % 3 == 0)) me.columns.push_back(c);
    me.friction = me.offsets = true;
    const int p = me.size(cfg.model->n());
    me.factor = Eigen::MatrixXd::Zero(p, p);
    std::mt19937 rng(5);
    std::normal_distribution<double> g(0.0, 1e-5);
    for (int r = 0; r < p; ++r)
      for (int c = 0; c <= r; ++c) me.factor(r, c) = g(rng) + (r == c ? 1e-4 : 0.0);
    contactd_testing::SyntheticConfig sc1 = sc;
    sc1.onset = 20.0;
    sc1.duration = 10.0;  // contact-free only
    const contactd_testing::SyntheticScenario scen1(*cfg.model, *cfg.surfaces, sc1);
    std::vector<double> off_all, on_all;
    for (int rep = 0; rep < 3; ++rep) {
      const Run a = runPipeline(cfg, scen1), b = runPipeline(on, scen1);
      off_all.insert(off_all.end(), a.contact_free.begin(), a.contact_free.end());
      on_all.insert(on_all.end(), b.contact_free.begin(), b.contact_free.end());
    }
    std::printf("\n1b. contact-free cycles, model-error term off and on (%d parameters), 3 x 10 s alternating:\n", p);
    const Stats so = stats(off_all), sn = stats(on_all);
    printStats("model-error term off", so);
    printStats("model-error term on", sn);
    std::printf("  added: p50 %+.1f us, mean %+.1f us\n", sn.p50 - so.p50, sn.mean - so.mean);
  }

  // 2. Particle count.
  if (run_section[2]) {
    std::printf("\n2. filter running, by number of particles (10 s of contact each):\n");
    contactd_testing::SyntheticConfig sc2 = sc;
    sc2.onset = 0.5;
    sc2.duration = 10.5;
    const contactd_testing::SyntheticScenario scen2(*cfg.model, *cfg.surfaces, sc2);
    for (bool all_per_cycle : {false, true}) {
      for (int particles : {50, 100, 200, 500, 1000}) {
        contactd::DaemonConfig c = cfg;
        c.estimator.cpf.num_particles = particles;
        if (all_per_cycle)
          c.estimator.cpf.particles_per_cycle = particles;
        else
          c.estimator.cpf.particles_per_cycle = std::min(cfg.estimator.cpf.particles_per_cycle, particles);
        const Run r = runPipeline(c, scen2);
        char label[96];
        std::snprintf(label, sizeof label, "%4d particles, %4d per cycle", particles,
                      c.estimator.cpf.particles_per_cycle);
        printStats(label, stats(r.filter_active));
      }
    }

    // Where the cycle goes, per particle count (configured particles per cycle).
    {
      const int counts[] = {50, 100, 200, 500, 1000};
      constexpr int kCounts = 5;
      Run runs[kCounts];
      for (int c = 0; c < kCounts; ++c) {
        contactd::DaemonConfig cc = cfg;
        cc.estimator.cpf.num_particles = counts[c];
        cc.estimator.cpf.particles_per_cycle = std::min(cfg.estimator.cpf.particles_per_cycle, counts[c]);
        runs[c] = runPipeline(cc, scen2, 0, true);
      }
      std::printf("\n   where a filter-running cycle goes, mean us per cycle (%d per cycle; timers on):\n",
                  cfg.estimator.cpf.particles_per_cycle);
      std::printf("  %-26s", "stage");
      for (int c = 0; c < kCounts; ++c) std::printf(" %7d", counts[c]);
      std::printf("   (particles)\n");
      for (int i = 0; i <= contact::StageProfile::kStages; ++i) {
        const bool other = i == contact::StageProfile::kStages;
        std::printf("  %-26s",
                    other ? "other (decode, encode, ...)" : contact::stageName(static_cast<contact::Stage>(i)));
        for (int c = 0; c < kCounts; ++c) {
          const Run& r = runs[c];
          double ns = 0.0;
          if (other) {
            ns = r.active_ns;
            for (int k = 0; k < contact::StageProfile::kStages; ++k) ns -= static_cast<double>(r.stages.ns[k]);
          } else {
            ns = static_cast<double>(r.stages.ns[i]);
          }
          std::printf(" %7.2f",
                      r.filter_active.empty() ? 0.0 : 1e-3 * ns / static_cast<double>(r.filter_active.size()));
        }
        std::printf("\n");
      }
      std::printf("  %-26s", "total");
      for (int c = 0; c < kCounts; ++c)
        std::printf(" %7.2f", runs[c].filter_active.empty()
                                  ? 0.0
                                  : 1e-3 * runs[c].active_ns / static_cast<double>(runs[c].filter_active.size()));
      std::printf("\n");

      // The configured count alone, light and heavy cycles apart (3 runs
      // pooled): the heavy one (every ceil(M / per cycle)-th) sets the tail.
      std::vector<Run::StageTimes> light, heavy;
      std::vector<double> light_us, heavy_us;
      for (int rep = 0; rep < 3; ++rep) {
        const Run r = runPipeline(cfg, scen2, 0, true);
        light.insert(light.end(), r.light_stages.begin(), r.light_stages.end());
        heavy.insert(heavy.end(), r.heavy_stages.begin(), r.heavy_stages.end());
        light_us.insert(light_us.end(), r.light.begin(), r.light.end());
        heavy_us.insert(heavy_us.end(), r.heavy.begin(), r.heavy.end());
      }
      std::printf(
          "\n   the same at %d particles (%d per cycle), light and heavy cycles apart, us per cycle, 3 runs pooled "
          "(timers on;\n   heavy: the cycle that ends an iteration or starts the filter; medians are per stage and "
          "do not add up;\n   tail: the mean over the cycles at or above their kind's p99, which stage makes the "
          "slowest 1 %%):\n",
          cfg.estimator.cpf.num_particles, cfg.estimator.cpf.particles_per_cycle);
      std::printf("  %-28s %10s %10s %10s %10s %10s %10s\n", "stage", "light mean", "light p50", "light tail",
                  "heavy mean", "heavy p50", "heavy tail");
      // The mean of stage i over the cycles whose whole time is at or above p99.
      auto tail = [](const std::vector<Run::StageTimes>& v, const std::vector<double>& whole, double p99,
                     std::size_t i) {
        double sum = 0.0;
        int n = 0;
        for (std::size_t k = 0; k < v.size() && k < whole.size(); ++k)
          if (whole[k] >= p99) {
            sum += v[k][i];
            ++n;
          }
        return n > 0 ? sum / n : 0.0;
      };
      const Stats sl = stats(light_us), sh = stats(heavy_us);
      auto column = [](const std::vector<Run::StageTimes>& v, std::size_t i, double* mean) {
        std::vector<double> x(v.size());
        for (std::size_t k = 0; k < v.size(); ++k) x[k] = v[k][i];
        const Stats s = stats(x);
        *mean = s.mean;
        return s.p50;
      };
      for (std::size_t i = 0; i <= static_cast<std::size_t>(contact::StageProfile::kStages); ++i) {
        const bool other = i == static_cast<std::size_t>(contact::StageProfile::kStages);
        double lm = 0.0, hm = 0.0;
        const double lp = column(light, i, &lm), hp = column(heavy, i, &hm);
        std::printf("  %-28s %10.2f %10.2f %10.2f %10.2f %10.2f %10.2f\n",
                    other ? "other (decode, encode, ...)" : contact::stageName(static_cast<contact::Stage>(i)), lm, lp,
                    tail(light, light_us, sl.p99, i), hm, hp, tail(heavy, heavy_us, sh.p99, i));
      }
      std::printf("  %-28s %10.2f %10.2f %10s %10.2f %10.2f %10s   (p99: light %.1f, heavy %.1f; %zu and %zu cycles)\n",
                  "whole cycle", sl.mean, sl.p50, "", sh.mean, sh.p50, "", sl.p99, sh.p99, sl.n, sh.n);
    }
  }

  // 3. Replay throughput.
  if (run_section[3]) {
    const std::string in = "/tmp/bench_daemon_" + std::to_string(::getpid()) + "_in.lcmlog";
    const std::string out = "/tmp/bench_daemon_" + std::to_string(::getpid()) + "_out.lcmlog";
    {
      lcm::LogFile log(in, "w");
      for (int k = 0; k < scen.size(); ++k) {
        lcm::LogEvent ev;
        ev.eventnum = 0;
        ev.timestamp = scen.sample(k).utime;
        ev.channel = cfg.channels.joint_state;
        ev.datalen = static_cast<std::int32_t>(scen.encoded(k).size());
        ev.data = const_cast<std::uint8_t*>(scen.encoded(k).data());
        log.writeEvent(&ev);
      }
    }
    std::printf("\n3. replay throughput (%d samples, %.1f s of data, %.1f s with the filter running):\n", scen.size(),
                1e-3 * scen.size(), seconds);
    contactd::ReplayOptions replay_options;
    replay_options.force = true;  // the second run replaces the first's output
    for (int rep = 0; rep < 2; ++rep) {
      const std::int64_t cpu0 = nowNs(CLOCK_PROCESS_CPUTIME_ID);
      const contactd::ReplayResult r = contactd::runReplay(cfg, in, out, replay_options);
      const double cpu = 1e-9 * static_cast<double>(nowNs(CLOCK_PROCESS_CPUTIME_ID) - cpu0);
      const double data_s = 1e-6 * static_cast<double>(r.last_utime - r.first_utime);
      std::printf(
          "  run %d: %.2f s wall, %.2f s CPU: %.0f samples/s wall (%.1fx real time), %.0f samples/s CPU (%.1fx)\n",
          rep + 1, r.wall_seconds, cpu, static_cast<double>(r.joint_states) / r.wall_seconds, data_s / r.wall_seconds,
          static_cast<double>(r.joint_states) / cpu, data_s / cpu);
    }
    std::remove(in.c_str());
    std::remove(out.c_str());
  }

  // 4. Cost against joint count.
  if (run_section[4]) {
    const contactd::DaemonConfig cfg12 = contactd::loadConfig(joints_config);
    const contactd::DaemonConfig* cfgs[2] = {&cfg, &cfg12};
    std::vector<contactd_testing::SyntheticScenario> scens;
    for (const contactd::DaemonConfig* c : cfgs) {
      const int n = c->model->n();
      contactd_testing::SyntheticConfig s4;
      s4.onset = 0.5;
      s4.duration = 10.5;
      if (n != 7) {
        // A bent pose (no straight, singular arm), a point on the side of the
        // second-to-last link, tilted about its own joint axis (z or y).
        s4.q0 = contact::VecN::Zero(n);
        for (int j = 0; j < n; ++j) s4.q0(j) = (j % 2 == 0) ? 0.2 : 0.35;
        s4.link = n - 2;
        s4.point_L = contact::Vec3(0.04, 0.0, 0.04);
        s4.tilt_axis_L = (s4.link % 2 == 0) ? contact::Vec3::UnitZ() : contact::Vec3::UnitY();
      } else {
        s4.tilt_axis_L = contact::Vec3::UnitY();
      }
      scens.emplace_back(*c->model, *c->surfaces, s4);
    }
    std::vector<double> free_us[2], active_us[2];
    for (int rep = 0; rep < 3; ++rep) {
      for (int m = 0; m < 2; ++m) {
        const Run r = runPipeline(*cfgs[m], scens[static_cast<std::size_t>(m)]);
        free_us[m].insert(free_us[m].end(), r.contact_free.begin(), r.contact_free.end());
        active_us[m].insert(active_us[m].end(), r.filter_active.begin(), r.filter_active.end());
      }
    }
    std::printf("\n4. cost against joint count (%s; 3 x 10 s alternating, %d particles):\n", joints_config.c_str(),
                cfg.estimator.cpf.num_particles);
    Stats sf[2], sa[2];
    for (int m = 0; m < 2; ++m) {
      char label[96];
      const int n = cfgs[m]->model->n();
      sf[m] = stats(free_us[m]);
      sa[m] = stats(active_us[m]);
      std::snprintf(label, sizeof label, "%2d joints, contact-free", n);
      printStats(label, sf[m]);
      std::snprintf(label, sizeof label, "%2d joints, filter running", n);
      printStats(label, sa[m]);
    }
    std::printf("  %-34s contact-free p50 %.2fx, filter running p50 %.2fx, p99 %.2fx, mean %.2fx\n",
                "ratio 12 / 7 joints", sf[1].p50 / sf[0].p50, sa[1].p50 / sa[0].p50, sa[1].p99 / sa[0].p99,
                sa[1].mean / sa[0].mean);
  }
  return 0;
}
