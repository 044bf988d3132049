#pragma once
/// \file live.hpp
/// Live mode: subscribe to the joint states over LCM, run each through the
/// Pipeline and publish the outputs, until asked to stop.

#include <csignal>
#include <cstdint>
#include <stdexcept>
#include <string>

#include <lcm/lcm.h>

#include "contactd/config.hpp"
#include "contactd/pipeline.hpp"

namespace contactd {

/// The live loop cannot start or go on (LCM unavailable, real-time settings
/// refused in "enforce" mode); what() says why.
class LiveError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Publishes the raw encoded bytes on an LCM instance (no allocation of ours).
class LcmSink : public Sink {
 public:
  explicit LcmSink(lcm_t* lcm) : lcm_(lcm) {}
  void publish(const std::string& channel, const std::uint8_t* data, int size, std::int64_t utime) override;
  std::int64_t failures() const { return failures_; }

 private:
  lcm_t* lcm_;
  std::int64_t failures_ = 0;
};

/// Subscribe `pipeline` to `channel` with a raw subscription (decoding happens
/// in the pipeline, into long-lived messages) and a queue of `queue_capacity`
/// messages.  Returns the subscription, nullptr on failure.
lcm_subscription_t* subscribeJointState(lcm_t* lcm, const std::string& channel, Pipeline& pipeline, int queue_capacity);

/// CLOCK_MONOTONIC in ns (vDSO: no system call).
std::int64_t monotonicNanoseconds();

struct LiveOptions {
  std::string lcm_url;  ///< overrides cfg.lcm_url when not empty
  bool verbose = true;  ///< start-up and shutdown lines on stderr
};

/// Summary of a live run.
struct LiveResult {
  PipelineCounters counters;
  std::int64_t publish_failures = 0;
};

/// Apply the real-time settings, open LCM, and process JOINT_STATE until
/// *stop becomes non-zero (a signal handler sets it); then publish a last
/// status ("stopping").  Throws LiveError when it cannot start.
LiveResult runLive(const DaemonConfig& cfg, const LiveOptions& options, volatile std::sig_atomic_t* stop);

}  // namespace contactd
