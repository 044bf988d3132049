#pragma once
/// \file stage_profile.hpp
/// Where the estimator's cycle goes: wall time per stage, accumulated while a
/// profile is installed on the calling thread (benchmarks; bench_daemon
/// prints it).  With none installed (the default, and always in contactd) a
/// stage costs one thread-local load and a branch; nothing allocates.

#include <chrono>
#include <cstdint>

namespace contact {

enum class Stage : int {
  kDynamics = 0,  ///< M(q) and beta(q, qdot) (residualTerms)
  kResidual,      ///< the rest of the momentum observer, bias, residual
  kModelError,    ///< the identified model's error term (detector.model_error; cheap when off)
  kDetector,      ///< thresholds, detection, isolation
  kPinv,          ///< pseudoinversion with projection on the mesh (eqs. 4-7)
  kWindow,        ///< the particle filter's evidence window: a new snapshot
  kSurface,       ///< particle random walk back onto the surface (closest-point queries)
  kEvaluate,      ///< particle likelihoods (eqs. 10-11) over the window
  kWeights,       ///< weights from the log-likelihoods and their order (eq. 12, iteration end)
  kModes,         ///< mode tracking
  kReference,     ///< the published mode as the evidence window's reference (iteration end)
  kResample,      ///< resampling (eq. 12)
  kReport,        ///< the reported modes (force, fit error, their surface queries)
  kCount
};

inline const char* stageName(Stage s) {
  switch (s) {
    case Stage::kDynamics:
      return "dynamics (M, beta)";
    case Stage::kResidual:
      return "residual (observer)";
    case Stage::kModelError:
      return "model-error term";
    case Stage::kDetector:
      return "detector";
    case Stage::kPinv:
      return "pseudoinversion";
    case Stage::kWindow:
      return "evidence window push";
    case Stage::kSurface:
      return "particle closest-point";
    case Stage::kEvaluate:
      return "particle likelihood";
    case Stage::kWeights:
      return "weights and order";
    case Stage::kModes:
      return "mode tracking";
    case Stage::kReference:
      return "window reference (mode)";
    case Stage::kResample:
      return "resampling";
    case Stage::kReport:
      return "report (modes)";
    case Stage::kCount:
      break;
  }
  return "?";
}

/// Accumulated nanoseconds and entries per stage.
struct StageProfile {
  static constexpr int kStages = static_cast<int>(Stage::kCount);
  std::int64_t ns[kStages] = {};
  std::int64_t calls[kStages] = {};
  void clear() {
    for (int i = 0; i < kStages; ++i) ns[i] = calls[i] = 0;
  }
};

/// The profile of the calling thread (nullptr: profiling off).
inline StageProfile*& currentStageProfile() {
  thread_local StageProfile* profile = nullptr;
  return profile;
}

/// Installs `p` (or nullptr) as the calling thread's profile.
inline void setStageProfile(StageProfile* p) { currentStageProfile() = p; }

/// Adds the wall time of its scope to a stage of the current profile.
class StageTimer {
 public:
  explicit StageTimer(Stage s) : profile_(currentStageProfile()), stage_(static_cast<int>(s)) {
    if (profile_) t0_ = std::chrono::steady_clock::now();
  }
  ~StageTimer() { stop(); }
  /// Ends the timed span here (once; the destructor then adds nothing).
  void stop() {
    if (!profile_) return;
    profile_->ns[stage_] +=
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0_).count();
    ++profile_->calls[stage_];
    profile_ = nullptr;
  }
  StageTimer(const StageTimer&) = delete;
  StageTimer& operator=(const StageTimer&) = delete;

 private:
  StageProfile* profile_;
  int stage_;
  std::chrono::steady_clock::time_point t0_{};
};

}  // namespace contact
