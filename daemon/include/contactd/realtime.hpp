#pragma once
/// \file realtime.hpp
/// Real-time settings of the live loop: memory locking, SCHED_FIFO priority
/// and CPU affinity, applied to the calling thread (threads created later
/// inherit them).

#include <string>
#include <vector>

#include "contactd/config.hpp"

namespace contactd {

/// What applyRealtime did and what it could not do.
struct RealtimeReport {
  std::vector<std::string> applied;   ///< e.g. "mlockall", "SCHED_FIFO 80", "CPU 1"
  std::vector<std::string> failures;  ///< each names the setting and the system's reason
  bool ok() const { return failures.empty(); }
};

/// Apply rt (nothing when rt.mode is kOff).  Never throws: the caller
/// decides from rt.mode whether failures stop start-up (kEnforce) or are
/// warnings (kTry).
RealtimeReport applyRealtime(const RealtimeConfig& rt);

}  // namespace contactd
