#pragma once
/// \file replay.hpp
/// Replay: run every JOINT_STATE event of a log through the Pipeline as fast
/// as possible and write the outputs to another log, with the input events'
/// timestamps.  Deterministic: the same input gives the same bytes.
///
/// Safety: the input must be a regular file and must not be the output (by
/// device and inode, so also through a symlink or a hard link); an existing
/// output is replaced only with ReplayOptions::force.  The output is written
/// to OUT.partial in the same folder and renamed to OUT at the end, so OUT
/// never holds half an event.  Damage in the input (cut or garbled events)
/// is reported, skipped and counted, and replay goes on after it.

#include <csignal>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "contactd/config.hpp"
#include "contactd/log_io.hpp"
#include "contactd/pipeline.hpp"

namespace contactd {

/// A log cannot be read or written; what() names the file.
class ReplayError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The files given cannot be used as asked (input not a regular file, input
/// is the output, output exists without force): nothing was written.
class ReplayUsageError : public ReplayError {
 public:
  using ReplayError::ReplayError;
};

/// Writes each published message as a log event stamped with the timestamp
/// of the input event being processed.  After a failed write it writes
/// nothing more and error() says why (the Pipeline never sees the failure).
class LogSink : public Sink {
 public:
  explicit LogSink(LogWriter& log) : log_(log) {}
  /// Timestamp of the events written from now on, us.
  void setTimestamp(std::int64_t timestamp) { timestamp_ = timestamp; }
  void publish(const std::string& channel, const std::uint8_t* data, int size, std::int64_t utime) override;
  /// Write one event as it is (the input copy).
  void write(std::string_view channel, const void* data, int size);
  std::int64_t written() const { return log_.events(); }
  bool failed() const { return !error_.empty(); }
  const std::string& error() const { return error_; }

 private:
  LogWriter& log_;
  std::int64_t timestamp_ = 0;
  std::string error_;
};

struct ReplayOptions {
  /// Copy the input's events to the output before the outputs each one
  /// produces.  Input events on the daemon's own output channels (an
  /// earlier run's estimates) are never copied.
  bool copy_input = true;
  /// Replace an existing output file.
  bool force = false;
  /// Largest event data accepted from the input, bytes.
  std::int64_t max_event_data = kDefaultMaxEventData;
  /// Checked between events: non-zero stops the replay (after a last status).
  const volatile std::sig_atomic_t* stop = nullptr;
  /// Called for each damaged stretch of the input as it is found.
  std::function<void(const LogDamage&)> on_damage;
};

struct ReplayResult {
  std::int64_t events = 0;        ///< events read from the input
  std::int64_t joint_states = 0;  ///< of which on the joint-state channel
  std::int64_t skipped = 0;       ///< input events on an output channel, not copied
  std::int64_t written = 0;       ///< events written
  std::int64_t first_utime = 0;   ///< first and last accepted sample time, us
  std::int64_t last_utime = 0;
  std::int64_t input_bytes = 0;     ///< bytes of the input read (events and damage)
  std::int64_t damaged_bytes = 0;   ///< input bytes skipped as damage
  std::int64_t damaged_events = 0;  ///< sync words inside the damage (events lost or cut)
  std::vector<LogDamage> damages;   ///< where, in input order
  bool interrupted = false;         ///< stopped by ReplayOptions::stop before the end of the input
  double wall_seconds = 0.0;        ///< time spent (for the throughput summary only)
  PipelineCounters counters;
};

/// Replay `input` into `output`.  Throws ReplayUsageError if the files
/// cannot be used as asked (nothing written), ReplayError if a file cannot
/// be opened, read or written (on a write failure OUT holds the whole events
/// written before it).
ReplayResult runReplay(const DaemonConfig& cfg, const std::string& input, const std::string& output,
                       const ReplayOptions& options = ReplayOptions());

}  // namespace contactd
