#include "contactd/log_io.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <limits>

namespace contactd {

namespace {

std::uint32_t be32(const std::uint8_t* p) {
  return std::uint32_t{p[0]} << 24 | std::uint32_t{p[1]} << 16 | std::uint32_t{p[2]} << 8 | std::uint32_t{p[3]};
}
std::uint64_t be64(const std::uint8_t* p) { return std::uint64_t{be32(p)} << 32 | be32(p + 4); }
void put32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 3; i >= 0; --i, v >>= 8) p[i] = static_cast<std::uint8_t>(v);
}
void put64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 7; i >= 0; --i, v >>= 8) p[i] = static_cast<std::uint8_t>(v);
}

}  // namespace

// ---------------------------------------------------------------- reader

LogReader::LogReader(std::FILE* f, std::string name, const LogReaderOptions& options)
    : name_(std::move(name)), options_(options), file_(f) {
  buf_.resize(std::max<std::size_t>(options_.initial_buffer, kLogHeaderSize));
  window_ = buf_.data();
  struct stat st {};
  if (::fstat(::fileno(f), &st) == 0 && S_ISREG(st.st_mode)) {
    const off_t at = ::ftello(f);
    total_ = std::max<std::int64_t>(0, static_cast<std::int64_t>(st.st_size) - (at > 0 ? at : 0));
  }
}

LogReader::LogReader(const std::uint8_t* data, std::size_t size, std::string name, const LogReaderOptions& options)
    : name_(std::move(name)),
      options_(options),
      eof_(true),
      total_(static_cast<std::int64_t>(size)),
      window_(data),
      end_(size) {}

bool LogReader::ensure(std::size_t n) {
  if (end_ - pos_ >= n) return true;
  if (file_ == nullptr || eof_) return false;
  if (pos_ > 0) {
    std::memmove(buf_.data(), buf_.data() + pos_, end_ - pos_);
    window_offset_ += static_cast<std::int64_t>(pos_);
    end_ -= pos_;
    pos_ = 0;
  }
  if (buf_.size() < n) buf_.resize(std::max(n, buf_.size() + buf_.size() / 2));
  window_ = buf_.data();
  while (end_ < n) {
    const std::size_t got = std::fread(buf_.data() + end_, 1, buf_.size() - end_, file_);
    end_ += got;
    if (got == 0) {
      if (std::ferror(file_)) {
        const int err = errno;
        throw LogIoError(name_ + ": read error at byte " + std::to_string(offset()) + ": " + std::strerror(err));
      }
      eof_ = true;
      return false;
    }
  }
  return true;
}

// Precondition: at least kLogHeaderSize bytes available at pos_.
bool LogReader::check(std::size_t* size, std::string* why) {
  const std::uint8_t* p = window_ + pos_;
  if (be32(p) != kLogSync) {
    if (why) *why = "bad sync word";
    return false;
  }
  const auto chlen = static_cast<std::int32_t>(be32(p + 20));
  const auto datalen = static_cast<std::int32_t>(be32(p + 24));
  if (chlen < 1 || chlen > kMaxChannelLength) {
    if (why) *why = "bad channel length " + std::to_string(chlen);
    return false;
  }
  if (datalen < 0 || datalen > options_.max_data) {
    if (why) *why = "bad data length " + std::to_string(datalen) + " (limit " + std::to_string(options_.max_data) + ")";
    return false;
  }
  const std::size_t need =
      static_cast<std::size_t>(kLogHeaderSize) + static_cast<std::size_t>(chlen) + static_cast<std::size_t>(datalen);
  const bool fits = total_ < 0 || static_cast<std::int64_t>(need) <= total_ - offset();
  if (!fits || !ensure(need)) {
    if (why)
      *why = "event cut at end of file (header says " + std::to_string(need) + " bytes, " +
             std::to_string((total_ >= 0 ? total_ : window_offset_ + static_cast<std::int64_t>(end_)) - offset()) +
             " left)";
    return false;
  }
  p = window_ + pos_;  // ensure() may have moved the window
  for (std::int32_t i = 0; i < chlen; ++i) {
    const std::uint8_t c = p[kLogHeaderSize + i];
    if (c < 0x20 || c > 0x7e) {
      if (why) *why = "non-printable byte in the channel name";
      return false;
    }
  }
  *size = need;
  return true;
}

void LogReader::addDamage(std::int64_t start, std::int64_t end, std::int64_t syncs, std::string what) {
  damages_.push_back({start, end - start, syncs, std::move(what)});
  damaged_bytes_ += end - start;
}

bool LogReader::next(LogEvent* ev) {
  for (;;) {
    if (!ensure(1)) return false;
    const std::int64_t start = offset();
    std::size_t size = 0;
    std::string why;
    std::int64_t syncs = 0;
    if (!ensure(kLogHeaderSize)) {
      why = "event cut at end of file (" + std::to_string(end_ - pos_) + " bytes, less than a header)";
    } else if (check(&size, &why)) {
      const std::uint8_t* p = window_ + pos_;
      ev->offset = start;
      ev->size = static_cast<std::int64_t>(size);
      ev->eventnum = static_cast<std::int64_t>(be64(p + 4));
      ev->timestamp = static_cast<std::int64_t>(be64(p + 12));
      const auto chlen = static_cast<std::size_t>(be32(p + 20));
      ev->channel = std::string_view(reinterpret_cast<const char*>(p + kLogHeaderSize), chlen);
      ev->datalen = static_cast<std::int32_t>(be32(p + 24));
      ev->data = p + kLogHeaderSize + chlen;
      pos_ += size;
      return true;
    } else {
      syncs = be32(window_ + pos_) == kLogSync ? 1 : 0;
      ++pos_;
    }
    // Damage from `start`: scan for the next sync word whose event validates.
    for (;;) {
      if (!ensure(kLogHeaderSize)) {
        // Less than a header left: all of it is damage.
        for (; pos_ + 4 <= end_; ++pos_) syncs += be32(window_ + pos_) == kLogSync ? 1 : 0;
        pos_ = end_;
        break;
      }
      // Only where a whole header is in the window (check()'s precondition).
      const std::size_t span = end_ - pos_ - (kLogHeaderSize - 1);
      const auto* hit = static_cast<const std::uint8_t*>(std::memchr(window_ + pos_, 0xED, span));
      if (hit == nullptr) {
        pos_ += span;
        continue;
      }
      pos_ = static_cast<std::size_t>(hit - window_);
      if (be32(window_ + pos_) != kLogSync) {
        ++pos_;
        continue;
      }
      if (check(&size, nullptr)) break;
      ++syncs;
      ++pos_;
    }
    addDamage(start, offset(), syncs, std::move(why));
  }
}

// ---------------------------------------------------------------- writer

LogWriter::LogWriter(const std::string& path, bool exclusive) : name_(path), buf_(kWriterBuffer) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC | (exclusive ? O_EXCL : O_TRUNC), 0644);
  if (fd_ < 0) {
    const int err = errno;
    throw LogIoError(path + ": cannot create: " + std::strerror(err));
  }
}

LogWriter::LogWriter(int fd, std::string name) : name_(std::move(name)), fd_(fd), buf_(kWriterBuffer) {}

LogWriter::~LogWriter() {
  if (fd_ < 0) return;
  try {
    flush();
  } catch (const LogIoError&) {  // truncated to whole events; close() is the checked way
  }
  ::close(fd_);
}

void LogWriter::fail(const char* op, int err) {
  failed_ = true;
  used_ = 0;
  events_ = file_events_;
  offset_ = file_offset_;
  std::string truncated;
  if (::ftruncate(fd_, static_cast<off_t>(file_offset_)) == 0) {
    ::lseek(fd_, static_cast<off_t>(file_offset_), SEEK_SET);
    truncated =
        "; truncated to " + std::to_string(file_events_) + " whole events (" + std::to_string(file_offset_) + " bytes)";
  }
  throw LogIoError(name_ + ": " + op + " failed: " + std::strerror(err) + truncated);
}

bool LogWriter::writeAll(const std::uint8_t* p, std::size_t n, std::size_t* done) {
  *done = 0;
  while (*done < n) {
    const ssize_t w = ::write(fd_, p + *done, n - *done);
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    if (w == 0) {
      errno = EIO;
      return false;
    }
    *done += static_cast<std::size_t>(w);
  }
  return true;
}

void LogWriter::flush() {
  if (fd_ < 0 || failed_ || used_ == 0) return;
  std::size_t done = 0;
  const bool ok = writeAll(buf_.data(), used_, &done);
  const int err = errno;
  // The whole events among the bytes that reached the file.
  std::size_t at = 0;
  while (at + kLogHeaderSize <= done) {
    const std::size_t size = kLogHeaderSize + be32(buf_.data() + at + 20) + be32(buf_.data() + at + 24);
    if (at + size > done) break;
    at += size;
    ++file_events_;
  }
  file_offset_ += static_cast<std::int64_t>(at);
  used_ = 0;
  if (!ok) fail("write", err);
}

void LogWriter::write(std::int64_t timestamp, std::string_view channel, const void* data, std::int64_t size) {
  if (fd_ < 0) throw LogIoError(name_ + ": write after close");
  if (failed_) throw LogIoError(name_ + ": write after a failed write");
  if (channel.empty() || channel.size() > static_cast<std::size_t>(kMaxChannelLength))
    throw LogIoError(name_ + ": channel name of " + std::to_string(channel.size()) + " bytes (1 to " +
                     std::to_string(kMaxChannelLength) + ")");
  if (size < 0 || size > std::numeric_limits<std::int32_t>::max())
    throw LogIoError(name_ + ": event of " + std::to_string(size) + " bytes");
  const std::size_t head = static_cast<std::size_t>(kLogHeaderSize) + channel.size();
  const std::size_t total = head + static_cast<std::size_t>(size);
  if (total > buf_.size() - used_) flush();
  // The header and channel in the buffer; the data after them, or (an
  // event larger than the buffer) straight from the caller's memory.
  const bool alone = total > buf_.size();
  std::uint8_t* p = buf_.data() + used_;
  put32(p, kLogSync);
  put64(p + 4, static_cast<std::uint64_t>(events_));
  put64(p + 12, static_cast<std::uint64_t>(timestamp));
  put32(p + 20, static_cast<std::uint32_t>(channel.size()));
  put32(p + 24, static_cast<std::uint32_t>(size));
  std::memcpy(p + kLogHeaderSize, channel.data(), channel.size());
  if (alone) {
    std::size_t done = 0;
    if (!writeAll(p, head, &done) || !writeAll(static_cast<const std::uint8_t*>(data), total - head, &done))
      fail("write", errno);
    ++file_events_;
    file_offset_ += static_cast<std::int64_t>(total);
  } else {
    if (size > 0) std::memcpy(p + head, data, static_cast<std::size_t>(size));
    used_ += total;
  }
  offset_ += static_cast<std::int64_t>(total);
  ++events_;
}

void LogWriter::close() {
  if (fd_ < 0) return;
  flush();
  if (::fsync(fd_) != 0 && errno != EINVAL && errno != EROFS) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw LogIoError(name_ + ": fsync failed: " + std::strerror(err));
  }
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    const int err = errno;
    throw LogIoError(name_ + ": close failed: " + std::strerror(err));
  }
}

}  // namespace contactd
