// Instructions per filter-running cycle, heavy (ends an iteration or starts
// the filter) and light apart, under callgrind (deterministic, unlike time):
//
//   valgrind --tool=callgrind --collect-atstart=no
//     build/bench/bench_cycle_instructions [--collect heavy|light] [--seconds S] [--config FILE]
//
// A first pass over the synthetic link-6 scenario (bench_daemon's) records
// which cycles are heavy; a second pipeline on the same samples (the same
// cycles: everything is deterministic) collects only the asked-for kind
// (CALLGRIND_TOGGLE_COLLECT around each such cycle; a no-op outside
// valgrind).  Instructions per cycle = callgrind's total / the count printed.

#include <valgrind/callgrind.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "contactd/config.hpp"
#include "contactd/pipeline.hpp"
#include "contactd_testing/synthetic_scenario.hpp"

namespace {

class NullSink : public contactd::Sink {
 public:
  void publish(const std::string&, const std::uint8_t*, int, std::int64_t) override {}
};

}  // namespace

int main(int argc, char** argv) {
  std::string config = std::string(CONTACT_SOURCE_DIR) + "/config/lwr4plus.yaml";
  double seconds = 2.0;
  bool want_heavy = true;
  for (int i = 1; i < argc; i += 2) {
    const std::string a = argv[i];
    const std::string v = i + 1 < argc ? argv[i + 1] : "";
    if (a == "--config" && !v.empty()) {
      config = v;
    } else if (a == "--seconds" && std::atof(v.c_str()) > 0.0) {
      seconds = std::atof(v.c_str());
    } else if (a == "--collect" && (v == "heavy" || v == "light")) {
      want_heavy = v == "heavy";
    } else {
      std::fprintf(stderr,
                   "bench_cycle_instructions: bad argument '%s %s'\n"
                   "usage: bench_cycle_instructions [--collect heavy|light] [--seconds S > 0] [--config FILE]\n",
                   a.c_str(), v.c_str());
      return 2;
    }
  }
  const contactd::DaemonConfig cfg = contactd::loadConfig(config);
  contactd_testing::SyntheticConfig sc;
  sc.onset = 0.5;
  sc.duration = sc.onset + seconds + 0.5;
  sc.tilt_axis_L = contact::Vec3::UnitY();
  const contactd_testing::SyntheticScenario scen(*cfg.model, *cfg.surfaces, sc);
  // 0: filter not running, 1: light, 2: heavy.
  std::vector<int> kind(static_cast<std::size_t>(scen.size()), 0);
  {
    NullSink sink;
    contactd::Pipeline p(cfg, sink);
    bool was_active = false;
    int last_iteration = 0;
    for (int k = 0; k < scen.size(); ++k) {
      const auto& m = scen.encoded(k);
      p.onJointState(m.data(), static_cast<int>(m.size()));
      const auto& out = p.lastOutput();
      if (out.cpf.active)
        kind[static_cast<std::size_t>(k)] = (!was_active || out.cpf.iteration != last_iteration) ? 2 : 1;
      was_active = out.cpf.active;
      last_iteration = out.cpf.iteration;
    }
  }
  NullSink sink;
  contactd::Pipeline p(cfg, sink);
  const int want = want_heavy ? 2 : 1;
  long count = 0, heavy = 0, light = 0;
  for (int k = 0; k < scen.size(); ++k) {
    const auto& m = scen.encoded(k);
    const bool collect = kind[static_cast<std::size_t>(k)] == want;
    if (collect) CALLGRIND_TOGGLE_COLLECT;
    p.onJointState(m.data(), static_cast<int>(m.size()));
    if (collect) CALLGRIND_TOGGLE_COLLECT;
    count += collect ? 1 : 0;
    heavy += kind[static_cast<std::size_t>(k)] == 2 ? 1 : 0;
    light += kind[static_cast<std::size_t>(k)] == 1 ? 1 : 0;
  }
  std::printf("collected %s cycles: %ld (heavy %ld, light %ld)\n", want_heavy ? "heavy" : "light", count, heavy, light);
  return 0;
}
