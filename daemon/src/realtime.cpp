#include "contactd/realtime.hpp"

#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

namespace contactd {

const char* realtimeModeName(RealtimeMode mode) {
  switch (mode) {
    case RealtimeMode::kOff:
      return "off";
    case RealtimeMode::kTry:
      return "try";
    case RealtimeMode::kEnforce:
      return "enforce";
  }
  return "off";
}

bool parseRealtimeMode(const std::string& text, RealtimeMode* mode) {
  for (const RealtimeMode m : kRealtimeModes)
    if (text == realtimeModeName(m)) {
      *mode = m;
      return true;
    }
  return false;
}

RealtimeReport applyRealtime(const RealtimeConfig& rt) {
  RealtimeReport rep;
  if (rt.mode == RealtimeMode::kOff) return rep;
  const auto why = [](int err) { return std::string(std::strerror(err)); };
  if (rt.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      rep.applied.push_back("mlockall");
    } else {
      rep.failures.push_back("realtime.lock_memory: mlockall failed: " + why(errno) +
                             " (needs CAP_IPC_LOCK or a large enough RLIMIT_MEMLOCK)");
    }
  }
  if (rt.priority > 0) {
    sched_param sp{};
    sp.sched_priority = rt.priority;
    const int lo = sched_get_priority_min(SCHED_FIFO);
    const int hi = sched_get_priority_max(SCHED_FIFO);
    if (rt.priority < lo || rt.priority > hi) {
      rep.failures.push_back("realtime.priority: " + std::to_string(rt.priority) + " outside SCHED_FIFO's " +
                             std::to_string(lo) + ".." + std::to_string(hi));
    } else if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
      rep.applied.push_back("SCHED_FIFO " + std::to_string(rt.priority));
    } else {
      rep.failures.push_back("realtime.priority: sched_setscheduler(SCHED_FIFO, " + std::to_string(rt.priority) +
                             ") failed: " + why(errno) + " (needs CAP_SYS_NICE or RLIMIT_RTPRIO)");
    }
  }
  if (rt.cpu >= 0) {
    cpu_set_t allowed;
    CPU_ZERO(&allowed);
    if (rt.cpu >= CPU_SETSIZE) {
      rep.failures.push_back("realtime.cpu: " + std::to_string(rt.cpu) + " is beyond CPU_SETSIZE");
    } else if (sched_getaffinity(0, sizeof(allowed), &allowed) == 0 && !CPU_ISSET(rt.cpu, &allowed)) {
      rep.failures.push_back("realtime.cpu: CPU " + std::to_string(rt.cpu) + " is not available to this process");
    } else {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(rt.cpu, &set);
      if (sched_setaffinity(0, sizeof(set), &set) == 0) {
        rep.applied.push_back("CPU " + std::to_string(rt.cpu));
      } else {
        rep.failures.push_back("realtime.cpu: sched_setaffinity(" + std::to_string(rt.cpu) + ") failed: " + why(errno));
      }
    }
  }
  return rep;
}

}  // namespace contactd
