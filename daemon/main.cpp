// contactd: the sensorless contact estimator as an LCM daemon.
//
// Exit codes: 0 done, 1 runtime failure (also: replay interrupted by a
// signal, or a damaged input log without --allow-damaged), 2 bad usage or
// configuration (also: replay files that cannot be used as asked).

#include <signal.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include "contactd/config.hpp"
#include "contactd/contract.hpp"
#include "contactd/live.hpp"
#include "contactd/parameters.hpp"
#include "contactd/replay.hpp"

#ifndef CONTACTD_VERSION
#define CONTACTD_VERSION "unknown"
#endif

namespace {

constexpr int kExitOk = 0;
constexpr int kExitRuntime = 1;
constexpr int kExitUsage = 2;

volatile std::sig_atomic_t g_stop = 0;

extern "C" void onStopSignal(int) { g_stop = 1; }

/// SIGINT, SIGTERM and SIGHUP set g_stop (live and replay stop cleanly);
/// SIGPIPE is ignored (a closed stderr or pipe is an error return, not death).
void installSignalHandlers() {
  struct sigaction sa {};
  sa.sa_handler = &onStopSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: a signal interrupts the wait for messages
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGHUP, &sa, nullptr);
  struct sigaction ign {};
  ign.sa_handler = SIG_IGN;
  sigemptyset(&ign.sa_mask);
  sigaction(SIGPIPE, &ign, nullptr);
}

const char* kUsage =
    "usage: contactd --config FILE [--lcm-url URL] [--realtime off|try|enforce]\n"
    "                [--priority N] [--cpu N] [--quiet]\n"
    "       contactd --config FILE --replay IN.lcmlog --output OUT.lcmlog [--force]\n"
    "                [--allow-damaged] [--no-copy-input] [--quiet]\n"
    "       contactd --config FILE --check-config\n"
    "       contactd --print-parameters [--format yaml|markdown]\n"
    "       contactd --help | --version\n";

void printHelp() {
  std::printf(
      "contactd %s: sensorless contact estimation (momentum residual, detection and\n"
      "isolation, pseudoinversion, contact particle filter) over LCM.\n\n%s\n"
      "Modes:\n"
      "  live (default)   subscribe to the joint states and publish, for every accepted\n"
      "                   sample, the residual, the pseudoinversion and particle-filter\n"
      "                   estimates, the particles (decimated) and a status at\n"
      "                   channels.status_rate Hz; SIGINT/SIGTERM/SIGHUP stop it after a\n"
      "                   last status (exit 0). SIGPIPE is ignored.\n"
      "  --replay IN      process every joint-state event of the log IN as fast as\n"
      "                   possible and write the input's events, each followed by the\n"
      "                   outputs it produced, to --output OUT with the input's\n"
      "                   timestamps. Deterministic: the same input gives the same bytes.\n"
      "                   IN must be a regular file and not OUT (also not through a link);\n"
      "                   OUT is written as OUT.partial and renamed at the end. Damage in\n"
      "                   IN (cut or garbled events) is reported with its byte offset and\n"
      "                   skipped; replay resumes at the next valid event. SIGINT/SIGTERM/\n"
      "                   SIGHUP stop it between events: OUT ends with a last status (exit 1).\n"
      "  --check-config   validate the configuration, the URDF and its meshes, print a\n"
      "                   summary and every parameter's value with its unit, and exit.\n"
      "  --print-parameters  write the parameter table (key, default, range, unit,\n"
      "                   meaning) as the reference configuration (--format yaml, the\n"
      "                   default: config/lwr4plus.yaml) or as the README's table\n"
      "                   (--format markdown), and exit.\n\n"
      "Options:\n"
      "  --config FILE        YAML configuration (see config/lwr4plus.yaml)\n"
      "  --lcm-url URL        LCM provider, overrides lcm.url (default %s:\n"
      "                       what it sends stays on this host; what it receives\n"
      "                       does not: see scripts/firewall.sh and input.auth_key_file)\n"
      "  --realtime MODE      off | try (warn and go on) | enforce (exit 1 if refused);\n"
      "                       overrides realtime.mode\n"
      "  --priority N         SCHED_FIFO priority 1-99 (0: leave the scheduler alone)\n"
      "  --cpu N              pin the loop to CPU N (-1: any)\n"
      "  --no-copy-input      replay: write only the outputs\n"
      "  --force              replay: replace OUT if it exists\n"
      "  --allow-damaged      replay: exit 0 (with a warning) when IN is damaged\n"
      "  --quiet              no start-up and summary lines on stderr\n"
      "  --help, --version\n\n"
      "Exit status: 0 done, 1 runtime failure (LCM, log files unreadable or a write\n"
      "failing, real-time settings refused under enforce; replay interrupted by a\n"
      "signal; a damaged input without --allow-damaged), 2 bad usage or configuration\n"
      "(the message names the file and the key or element; replay: IN not a regular\n"
      "file, IN is OUT, OUT exists without --force).\n",
      CONTACTD_VERSION, kUsage, contactd::contract::kDefaultLcmUrl);
}

struct Args {
  std::string config;
  std::string lcm_url;
  std::string replay;
  std::string output;
  std::string realtime;
  std::string priority;
  std::string cpu;
  std::string format;
  bool check_config = false;
  bool print_parameters = false;
  bool no_copy_input = false;
  bool force = false;
  bool allow_damaged = false;
  bool quiet = false;
  bool help = false;
  bool version = false;
};

[[noreturn]] void usageError(const std::string& what) {
  std::fprintf(stderr, "contactd: %s\n%s", what.c_str(), kUsage);
  std::exit(kExitUsage);
}

Args parseArgs(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    std::string value;
    bool has_value = false;
    if (arg.rfind("--", 0) == 0) {
      const auto eq = arg.find('=');
      if (eq != std::string::npos) {
        value = arg.substr(eq + 1);
        arg = arg.substr(0, eq);
        has_value = true;
      }
    }
    const auto take = [&](std::string* out) {
      if (!has_value) {
        if (i + 1 >= argc) usageError(arg + " needs a value");
        value = argv[++i];
      }
      *out = value;
    };
    const auto flag = [&](bool* out) {
      if (has_value) usageError(arg + " takes no value");
      *out = true;
    };
    if (arg == "--config" || arg == "-c")
      take(&a.config);
    else if (arg == "--lcm-url")
      take(&a.lcm_url);
    else if (arg == "--replay")
      take(&a.replay);
    else if (arg == "--output" || arg == "-o")
      take(&a.output);
    else if (arg == "--realtime")
      take(&a.realtime);
    else if (arg == "--priority")
      take(&a.priority);
    else if (arg == "--cpu")
      take(&a.cpu);
    else if (arg == "--check-config")
      flag(&a.check_config);
    else if (arg == "--print-parameters")
      flag(&a.print_parameters);
    else if (arg == "--format")
      take(&a.format);
    else if (arg == "--no-copy-input")
      flag(&a.no_copy_input);
    else if (arg == "--force")
      flag(&a.force);
    else if (arg == "--allow-damaged")
      flag(&a.allow_damaged);
    else if (arg == "--quiet" || arg == "-q")
      flag(&a.quiet);
    else if (arg == "--help" || arg == "-h")
      flag(&a.help);
    else if (arg == "--version")
      flag(&a.version);
    else
      usageError("unknown argument '" + std::string(argv[i]) + "'");
  }
  return a;
}

int parseInt(const std::string& opt, const std::string& text, int lo, int hi) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno != 0 || v < lo || v > hi)
    usageError(opt + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + text +
               "'");
  return static_cast<int>(v);
}

/// What the loader did to the URDF and what is odd about the surfaces: one
/// line each (folded joints, dropped links, links without a surface, open or
/// non-manifold meshes).
std::vector<std::string> robotNotes(const contactd::DaemonConfig& cfg) {
  const contact::RobotModel& m = *cfg.model;
  std::vector<std::string> notes(m.folded.begin(), m.folded.end());
  notes.insert(notes.end(), m.dropped.begin(), m.dropped.end());
  for (int i = 0; i < m.n(); ++i) {
    const contact::Link& b = m.links[static_cast<std::size_t>(i)];
    if (b.no_surface)
      notes.push_back("link '" + b.link_name + "' has no surface (robot.no_surface): never a candidate");
    const contact::MeshTopology t = cfg.surfaces->topology(i);
    if (!t.closed())
      notes.push_back("link '" + b.link_name + "': surface not closed: " + std::to_string(t.boundary_edges) +
                      " open edges, " + std::to_string(t.non_manifold_edges) + " non-manifold edges, " +
                      std::to_string(t.misoriented_edges) + " edges with inconsistent winding");
  }
  return notes;
}

void printSummary(const contactd::DaemonConfig& cfg) {
  const contact::RobotModel& m = *cfg.model;
  std::printf("config: %s\n", cfg.path.c_str());
  std::printf("robot: %s (%s), base link %s, tip link %s, gravity [%g, %g, %g] m/s^2\n", m.name.c_str(),
              m.urdf_path.c_str(), m.root_link.c_str(), m.tip_link.c_str(), m.gravity_B.x(), m.gravity_B.y(),
              m.gravity_B.z());
  std::printf("joints: %d\n", m.n());
  int total = 0;
  double area = 0.0;
  for (int i = 0; i < m.n(); ++i) {
    const contact::Link& b = m.links[static_cast<std::size_t>(i)];
    const int tris = cfg.surfaces->numTriangles(i);
    total += tris;
    area += cfg.surfaces->totalArea(i);
    std::printf(
        "  %d %-12s -> %-12s limits [%8.4f, %8.4f] rad, |qdot| <= %g rad/s, |tau| <= %g N m, %.3f kg, "
        "%d triangles (%d touchable), %.4f m^2, %zu pieces, sign %+g offset %g rad\n",
        i + 1, b.joint_name.c_str(), b.link_name.c_str(), b.lower, b.upper, b.velocity, b.effort, b.mass, tris,
        cfg.surfaces->numTouchable(i), cfg.surfaces->totalArea(i), b.meshes.size(), cfg.mapping.sign[i],
        cfg.mapping.offset[i]);
  }
  std::printf("triangles: %d on %d links, %.4f m^2; folded joints: %zu; dropped links: %zu\n", total, m.n(), area,
              m.folded.size(), m.dropped.size());
  for (const std::string& note : robotNotes(cfg)) std::printf("  note: %s\n", note.c_str());
  const contactd::Channels& c = cfg.channels;
  std::printf("lcm: %s, queue %d messages\n", cfg.lcm_url.c_str(), cfg.input.queue_capacity);
  std::printf("channels: in %s; out %s, %s, %s, %s (every %d samples), %s (%g Hz)\n", c.joint_state.c_str(),
              c.residual.c_str(), c.pinv.c_str(), c.cpf.c_str(), c.particles.c_str(), c.particles_decimation,
              c.status.c_str(), c.status_rate);
  std::printf("input: limit margin %g rad, |qdot| <= %g rad/s, |tau| <= %g N m, max gap %g s\n", cfg.input.limit_margin,
              cfg.input.max_velocity, cfg.input.max_torque, cfg.estimator.max_gap);
  std::printf("estimator: particle filter %s, %d particles, %d per cycle, seed %llu\n",
              cfg.estimator.enable_cpf ? "on" : "off", cfg.estimator.cpf.num_particles,
              cfg.estimator.cpf.particles_per_cycle, static_cast<unsigned long long>(cfg.estimator.cpf.seed));
  std::printf("realtime: %s (lock memory %s, priority %d, cpu %d)\n", contactd::realtimeModeName(cfg.realtime.mode),
              cfg.realtime.lock_memory ? "yes" : "no", cfg.realtime.priority, cfg.realtime.cpu);
}

std::string reasons(const contactd::PipelineCounters& c) {
  std::string s;
  for (int i = 0; i < contactd::kNumRejectReasons; ++i) {
    if (c.rejected[static_cast<std::size_t>(i)] == 0) continue;
    s += (s.empty() ? "" : ", ") + std::string(contactd::rejectReasonName(static_cast<contactd::RejectReason>(i))) +
         " " + std::to_string(c.rejected[static_cast<std::size_t>(i)]);
  }
  return s.empty() ? "none" : s;
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parseArgs(argc, argv);
  if (args.help) {
    printHelp();
    return kExitOk;
  }
  if (args.version) {
    std::printf("contactd %s\n", CONTACTD_VERSION);
    return kExitOk;
  }
  if (args.print_parameters) {
    if (!args.config.empty() || args.check_config || !args.replay.empty() || !args.output.empty())
      usageError("--print-parameters takes no --config, --check-config, --replay or --output");
    if (args.format.empty() || args.format == "yaml")
      std::fputs(contactd::parametersYaml().c_str(), stdout);
    else if (args.format == "markdown")
      std::fputs(contactd::parametersMarkdown().c_str(), stdout);
    else
      usageError("--format must be yaml or markdown, got '" + args.format + "'");
    return std::fflush(stdout) == 0 && !std::ferror(stdout) ? kExitOk : kExitRuntime;
  }
  if (!args.format.empty()) usageError("--format is for --print-parameters");
  if (args.config.empty()) usageError("--config FILE is required");
  if (!args.replay.empty() && args.output.empty()) usageError("--replay needs --output OUT.lcmlog");
  if (args.replay.empty() && !args.output.empty()) usageError("--output is for --replay");
  if (args.replay.empty() && (args.no_copy_input || args.force || args.allow_damaged))
    usageError("--no-copy-input, --force and --allow-damaged are for --replay");
  if (!args.replay.empty() &&
      (!args.lcm_url.empty() || !args.realtime.empty() || !args.priority.empty() || !args.cpu.empty()))
    usageError("--lcm-url, --realtime, --priority and --cpu are for live mode, not --replay");
  if (!args.lcm_url.empty() && !contactd::lcmUrlProblem(args.lcm_url).empty())
    usageError("--lcm-url: " + contactd::lcmUrlProblem(args.lcm_url));
  contactd::RealtimeMode realtime_mode = contactd::RealtimeMode::kOff;
  if (!args.realtime.empty() && !contactd::parseRealtimeMode(args.realtime, &realtime_mode))
    usageError("--realtime must be off, try or enforce, got '" + args.realtime + "'");

  const int priority = args.priority.empty() ? -1 : parseInt("--priority", args.priority, 0, 99);
  const int cpu = args.cpu.empty() ? -2 : parseInt("--cpu", args.cpu, -1, 4095);

  contactd::DaemonConfig cfg;
  try {
    cfg = contactd::loadConfig(args.config);
  } catch (const contactd::ConfigError& e) {
    std::fprintf(stderr, "contactd: bad configuration: %s\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "contactd: bad configuration: %s: %s\n", args.config.c_str(), e.what());
    return kExitUsage;
  }
  if (!args.realtime.empty()) cfg.realtime.mode = realtime_mode;
  if (priority >= 0) cfg.realtime.priority = priority;
  if (cpu >= -1) cfg.realtime.cpu = cpu;

  if (args.check_config) {
    printSummary(cfg);
    std::printf("parameters:\n");
    const std::string values = contactd::parameterValues(cfg);
    std::size_t begin = 0;
    for (std::size_t end = values.find('\n'); end != std::string::npos; begin = end + 1, end = values.find('\n', begin))
      std::printf("  %s\n", values.substr(begin, end - begin).c_str());
    std::printf("configuration OK\n");
    return kExitOk;
  }

  for (const std::string& note : robotNotes(cfg)) std::fprintf(stderr, "contactd: robot: %s\n", note.c_str());
  installSignalHandlers();
  if (!args.replay.empty()) {
    try {
      contactd::ReplayOptions opt;
      opt.copy_input = !args.no_copy_input;
      opt.force = args.force;
      opt.stop = &g_stop;
      const std::string in_name = args.replay;
      opt.on_damage = [&in_name](const contactd::LogDamage& d) {
        std::fprintf(stderr, "contactd: %s: damaged at byte %lld: %lld bytes skipped (%s%s)\n", in_name.c_str(),
                     static_cast<long long>(d.offset), static_cast<long long>(d.skipped), d.what.c_str(),
                     d.sync_words ? (", " + std::to_string(d.sync_words) + " event header(s) in them").c_str() : "");
      };
      const contactd::ReplayResult r = contactd::runReplay(cfg, args.replay, args.output, opt);
      if (!args.quiet) {
        const double span = 1e-6 * static_cast<double>(r.last_utime - r.first_utime);
        const double rate = r.wall_seconds > 0 ? static_cast<double>(r.joint_states) / r.wall_seconds : 0.0;
        std::fprintf(stderr,
                     "contactd: replay %s -> %s: %lld events, %lld joint states (%lld accepted, rejected: %s), "
                     "%lld resets, %lld events written%s; %.3f s, %.0f samples/s (%.1fx real time)\n",
                     args.replay.c_str(), args.output.c_str(), static_cast<long long>(r.events),
                     static_cast<long long>(r.joint_states), static_cast<long long>(r.counters.accepted),
                     reasons(r.counters).c_str(), static_cast<long long>(r.counters.resets),
                     static_cast<long long>(r.written),
                     r.skipped ? (", " + std::to_string(r.skipped) + " old outputs not copied").c_str() : "",
                     r.wall_seconds, rate, r.wall_seconds > 0 ? span / r.wall_seconds : 0.0);
      }
      if (r.interrupted) {
        std::fprintf(stderr,
                     "contactd: replay interrupted by a signal after %lld of %s's bytes: %s ends with the "
                     "%lld whole events written and a last status\n",
                     static_cast<long long>(r.input_bytes), args.replay.c_str(), args.output.c_str(),
                     static_cast<long long>(r.written));
        return kExitRuntime;
      }
      if (!r.damages.empty()) {
        std::fprintf(stderr,
                     "contactd: %s: %s %zu damaged stretch(es), %lld bytes (%lld event headers) skipped; "
                     "the events after each were replayed\n",
                     args.replay.c_str(), args.allow_damaged ? "warning:" : "error:", r.damages.size(),
                     static_cast<long long>(r.damaged_bytes), static_cast<long long>(r.damaged_events));
        if (!args.allow_damaged) {
          std::fprintf(stderr, "contactd: exit 1 for a damaged input (--allow-damaged accepts it)\n");
          return kExitRuntime;
        }
      }
      return kExitOk;
    } catch (const contactd::ReplayUsageError& e) {
      std::fprintf(stderr, "contactd: replay refused: %s\n", e.what());
      return kExitUsage;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "contactd: replay failed: %s\n", e.what());
      return kExitRuntime;
    }
  }

  try {
    contactd::LiveOptions opt;
    opt.lcm_url = args.lcm_url;
    opt.verbose = !args.quiet;
    const contactd::LiveResult r = contactd::runLive(cfg, opt, &g_stop);
    if (!args.quiet)
      std::fprintf(stderr, "contactd: stopped: %lld received, %lld accepted, rejected: %s, %lld resets%s\n",
                   static_cast<long long>(r.counters.received), static_cast<long long>(r.counters.accepted),
                   reasons(r.counters).c_str(), static_cast<long long>(r.counters.resets),
                   r.publish_failures ? (", " + std::to_string(r.publish_failures) + " publish failures").c_str() : "");
    return kExitOk;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "contactd: %s\n", e.what());
    return kExitRuntime;
  }
}
