#pragma once
/// \file replay.hpp
/// Replay: run every JOINT_STATE event of a log through the Pipeline as fast
/// as possible and write the outputs to another log, with the input events'
/// timestamps.  Deterministic: the same input gives the same bytes.

#include <cstdint>
#include <stdexcept>
#include <string>

#include <lcm/lcm-cpp.hpp>

#include "contactd/config.hpp"
#include "contactd/pipeline.hpp"

namespace contactd {

/// A log cannot be read or written; what() names the file.
class ReplayError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Writes each published message as a log event stamped with the timestamp
/// of the input event being processed (not real-time: it allocates).
class LogSink : public Sink {
 public:
  LogSink(lcm::LogFile& log, std::string path) : log_(log), path_(std::move(path)) {}
  /// Timestamp of the events written from now on, us.
  void setTimestamp(std::int64_t timestamp) { timestamp_ = timestamp; }
  void publish(const std::string& channel, const std::uint8_t* data, int size, std::int64_t utime) override;
  /// Write one event as it is (the input copy).
  void write(const std::string& channel, const void* data, int size);
  std::int64_t written() const { return written_; }

 private:
  lcm::LogFile& log_;
  std::string path_;
  std::int64_t timestamp_ = 0;
  std::int64_t written_ = 0;
};

struct ReplayOptions {
  /// Copy the input's events to the output before the outputs each one
  /// produces.  Input events on the daemon's own output channels (an
  /// earlier run's estimates) are never copied.
  bool copy_input = true;
};

struct ReplayResult {
  std::int64_t events = 0;         ///< events read from the input
  std::int64_t joint_states = 0;   ///< of which on the joint-state channel
  std::int64_t skipped = 0;        ///< input events on an output channel, not copied
  std::int64_t written = 0;        ///< events written
  std::int64_t first_utime = 0;    ///< first and last accepted sample time, us
  std::int64_t last_utime = 0;
  double wall_seconds = 0.0;       ///< time spent (for the throughput summary only)
  PipelineCounters counters;
};

/// Replay `input` into `output` (overwritten).  Throws ReplayError if a file
/// cannot be opened or written.
ReplayResult runReplay(const DaemonConfig& cfg, const std::string& input, const std::string& output,
                       const ReplayOptions& options = ReplayOptions());

}  // namespace contactd
