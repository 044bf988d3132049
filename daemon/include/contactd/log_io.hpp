#pragma once
/// \file log_io.hpp
/// A checked reader and writer for LCM event logs, instead of lcm::LogFile
/// (LCM 1.3.1 trusts every header: a 139-byte file whose header says 2^31-1
/// data bytes crashes its reader).
///
/// Event format, big-endian: uint32 sync 0xEDA1DA01, int64 event number,
/// int64 timestamp (us), int32 channel length, int32 data length, the
/// channel's bytes (no NUL), the data.
///
/// The reader trusts no header: an event is accepted only if its sync word
/// matches, its channel length is in [1, kMaxChannelLength] with printable
/// ASCII bytes, and its data length is in [0, min(bytes left, max_data)].
/// Anything else is damage: it is recorded ({offset, bytes skipped, what})
/// and the reader resynchronises on the next sync word whose event validates.
/// Events and damages tile the input exactly.

#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace contactd {

constexpr std::uint32_t kLogSync = 0xEDA1DA01u;
constexpr int kLogHeaderSize = 28;
constexpr int kMaxChannelLength = 1024;
constexpr std::int64_t kDefaultMaxEventData = std::int64_t{64} << 20;

/// A log file cannot be opened, read or written; what() names the file and
/// the reason (errno text).
class LogIoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One event; channel and data point into the reader's buffer and are valid
/// until the next call to LogReader::next().
struct LogEvent {
  std::int64_t offset = 0;  ///< byte offset of its sync word in the input
  std::int64_t size = 0;    ///< header + channel + data bytes
  std::int64_t eventnum = 0;
  std::int64_t timestamp = 0;  ///< us
  std::string_view channel;
  const std::uint8_t* data = nullptr;
  std::int32_t datalen = 0;
};

/// A stretch of the input that is not a whole valid event.
struct LogDamage {
  std::int64_t offset = 0;      ///< where it starts
  std::int64_t skipped = 0;     ///< bytes skipped
  std::int64_t sync_words = 0;  ///< sync words inside it (headers that did not validate: events lost)
  std::string what;             ///< why the first byte there does not start a valid event
};

struct LogReaderOptions {
  /// Largest data length accepted, bytes (a header above it is damage).
  std::int64_t max_data = kDefaultMaxEventData;
  /// Initial read buffer (FILE* input); it grows to the largest event.
  std::size_t initial_buffer = 1 << 16;
};

class LogReader {
 public:
  /// Read from an open stream (not owned, not closed).  `name` is for
  /// messages.  For a regular file the size bounds the data lengths.
  LogReader(std::FILE* f, std::string name, const LogReaderOptions& options = LogReaderOptions());
  /// Read from memory (not copied: it must outlive the reader).
  LogReader(const std::uint8_t* data, std::size_t size, std::string name,
            const LogReaderOptions& options = LogReaderOptions());
  LogReader(const LogReader&) = delete;
  LogReader& operator=(const LogReader&) = delete;

  /// The next whole valid event; false at the end of the input.  Damage met
  /// on the way is appended to damages() (and counted) first.  Throws
  /// LogIoError on a read error.
  bool next(LogEvent* ev);

  const std::vector<LogDamage>& damages() const { return damages_; }
  std::int64_t damagedBytes() const { return damaged_bytes_; }
  /// Bytes consumed so far (events and damage).
  std::int64_t offset() const { return window_offset_ + static_cast<std::int64_t>(pos_); }
  const std::string& name() const { return name_; }

 private:
  bool ensure(std::size_t n);
  /// Whether a valid whole event starts at pos_ (its size in *size); else why not (if why).
  bool check(std::size_t* size, std::string* why);
  void addDamage(std::int64_t start, std::int64_t end, std::int64_t syncs, std::string what);

  std::string name_;
  LogReaderOptions options_;
  std::FILE* file_ = nullptr;
  bool eof_ = false;
  std::int64_t total_ = -1;  ///< input size if known
  std::vector<std::uint8_t> buf_;
  const std::uint8_t* window_ = nullptr;  ///< buf_.data() or the memory input
  std::size_t end_ = 0;                   ///< valid bytes in the window
  std::size_t pos_ = 0;                   ///< next unread byte in the window
  std::int64_t window_offset_ = 0;        ///< input offset of window_[0]
  std::vector<LogDamage> damages_;
  std::int64_t damaged_bytes_ = 0;
};

/// Writes whole events, gathered in a buffer of kWriterBuffer bytes that goes
/// out in one write() when the next event does not fit, on flush() and on
/// close() (the link-6 replay's 40,207 events are then 135 writes).  An
/// event larger than the buffer goes out on its own.  On a failed write the
/// file is truncated back to the end of the last whole event that reached it
/// (events() and offset() then count those), and LogIoError names the file
/// and the errno text; the failure surfaces from the write() or close() that
/// flushed.  The destructor flushes what close() was not called for (errors
/// there are lost: call close()).
class LogWriter {
 public:
  static constexpr std::size_t kWriterBuffer = 64 * 1024;

  /// Create `path` (truncated if it exists; exclusive: fail if it exists).
  explicit LogWriter(const std::string& path, bool exclusive = false);
  /// Write to an open descriptor (owned: closed by close()).
  LogWriter(int fd, std::string name);
  ~LogWriter();
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;

  /// Append one event, numbered events() (0, 1, 2, ...).
  void write(std::int64_t timestamp, std::string_view channel, const void* data, std::int64_t size);
  /// Write out the buffered events.
  void flush();
  /// flush, fsync and close, checked; a second call does nothing.
  void close();

  /// Events appended (in the file or buffered; after a failure: in the file).
  std::int64_t events() const { return events_; }
  /// End of the last whole event appended, bytes.
  std::int64_t offset() const { return offset_; }
  const std::string& name() const { return name_; }

 private:
  [[noreturn]] void fail(const char* op, int err);
  /// All of [p, p + n) to the file; false (errno set) on a failure, *done
  /// the bytes that reached it.
  bool writeAll(const std::uint8_t* p, std::size_t n, std::size_t* done);

  std::string name_;
  int fd_ = -1;
  bool failed_ = false;
  std::int64_t events_ = 0;
  std::int64_t offset_ = 0;
  std::int64_t file_events_ = 0;  ///< whole events in the file
  std::int64_t file_offset_ = 0;  ///< their end, bytes
  std::vector<std::uint8_t> buf_;
  std::size_t used_ = 0;  ///< buffered bytes (whole events)
};

}  // namespace contactd
