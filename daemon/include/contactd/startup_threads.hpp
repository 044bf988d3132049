#pragma once
/// \file startup_threads.hpp
/// Start-up work spread over the CPUs: a contact::ForEachTask on threads, for
/// the surfaces' per-link construction (reading each mesh, building its tree,
/// its hidden faces and its near lists).  The threads live only while a call
/// runs, before the loop starts; the cycle runs on the main thread alone.

#include "contact/mesh_surface.hpp"

namespace contactd {

/// Start-up never uses more threads than this, whatever the machine has.
constexpr int kMaxStartupThreads = 8;

/// The CPUs this process may run on (its affinity mask, so `taskset -c 3`
/// counts one), at least 1.
int availableCpus();

/// A ForEachTask on up to `threads` threads, the caller's among them: each
/// takes the next task from a shared counter until none is left.  A thread
/// the system refuses to start leaves its share to the others.  If tasks
/// throw, every task still runs and the exception of the least one is
/// rethrown once all have ended.  threads <= 1: in order on the caller.
contact::ForEachTask threadedForEach(int threads);

}  // namespace contactd
