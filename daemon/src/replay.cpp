#include "contactd/replay.hpp"

#include <fcntl.h>
#include <stdio.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <memory>
#include <vector>

namespace contactd {

void LogSink::publish(const std::string& channel, const std::uint8_t* data, int size, std::int64_t /*utime*/) {
  write(channel, data, size);
}

void LogSink::write(std::string_view channel, const void* data, int size) {
  if (failed()) return;
  try {
    log_.write(timestamp_, channel, data, size);
  } catch (const LogIoError& e) {
    error_ = e.what();
  }
}

namespace {

std::string errnoText(int err) { return std::strerror(err); }

const char* fileKind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

bool sameFile(const struct stat& a, const struct stat& b) { return a.st_dev == b.st_dev && a.st_ino == b.st_ino; }

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

/// Rename `from` to `to`; without `replace`, fail if `to` exists.
void renameOutput(const std::string& from, const std::string& to, bool replace) {
  int rc = -1;
  if (!replace) {
    rc = ::renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_NOREPLACE);
    if (rc != 0 && errno == EEXIST)
      throw ReplayError(to + ": appeared during the replay; the output is left in " + from);
    if (rc != 0 && (errno == EINVAL || errno == ENOSYS)) rc = ::rename(from.c_str(), to.c_str());
  } else {
    rc = ::rename(from.c_str(), to.c_str());
  }
  if (rc != 0) {
    const int err = errno;
    throw ReplayError(from + ": cannot rename to " + to + ": " + errnoText(err));
  }
  // Make the rename durable (best effort).
  const auto slash = to.rfind('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : to.substr(0, slash));
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace

ReplayResult runReplay(const DaemonConfig& cfg, const std::string& input, const std::string& output,
                       const ReplayOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();

  // The input: a regular file (not a directory, not /dev/zero, not a FIFO:
  // O_NONBLOCK so that opening one does not block).
  const int in_fd = ::open(input.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (in_fd < 0) {
    const int err = errno;
    throw ReplayError(input + ": cannot open the input log: " + errnoText(err));
  }
  struct stat in_st {};
  if (::fstat(in_fd, &in_st) != 0 || !S_ISREG(in_st.st_mode)) {
    ::close(in_fd);
    throw ReplayUsageError(input + ": the input log is " + fileKind(in_st.st_mode) + ", not a regular file");
  }
  ::fcntl(in_fd, F_SETFL, ::fcntl(in_fd, F_GETFL) & ~O_NONBLOCK);
  std::unique_ptr<std::FILE, FileCloser> in(::fdopen(in_fd, "rb"));
  if (!in) {
    const int err = errno;
    ::close(in_fd);
    throw ReplayError(input + ": cannot open the input log: " + errnoText(err));
  }

  // The output: never the input (compared by device and inode: symlinks and
  // hard links included), an existing one only with force, and only a
  // regular file (rename would replace a device node such as /dev/null).
  struct stat out_st {};
  if (::stat(output.c_str(), &out_st) == 0) {
    if (sameFile(in_st, out_st))
      throw ReplayUsageError(output + ": the output is the input log " + input + " (same file); nothing written");
    if (!S_ISREG(out_st.st_mode))
      throw ReplayUsageError(output + ": the output exists and is " + fileKind(out_st.st_mode) +
                             "; give a regular file's path");
    if (!options.force) throw ReplayUsageError(output + ": the output exists (--force replaces it)");
  }
  const std::string partial = output + ".partial";
  struct stat part_st {};
  if (::lstat(partial.c_str(), &part_st) == 0) {
    if (sameFile(in_st, part_st))
      throw ReplayUsageError(partial + ": is the input log " + input + "; choose another output");
    // A leftover of an earlier run that was killed: remove the name only
    // (never truncate through a link).
    if (::unlink(partial.c_str()) != 0) {
      const int err = errno;
      throw ReplayError(partial + ": cannot remove the leftover partial output: " + errnoText(err));
    }
  }
  std::unique_ptr<LogWriter> writer;
  try {
    writer = std::make_unique<LogWriter>(partial, /*exclusive=*/true);
  } catch (const LogIoError& e) {
    throw ReplayError(std::string(e.what()) + " (the output is written there, then renamed to " + output + ")");
  }

  LogReaderOptions ropt;
  ropt.max_data = options.max_event_data;
  LogReader reader(in.get(), input, ropt);
  LogSink sink(*writer);
  Pipeline pipeline(cfg, sink);
  const Channels& ch = cfg.channels;
  const std::string* outputs[] = {&ch.residual, &ch.pinv, &ch.cpf, &ch.particles, &ch.status};

  ReplayResult res;
  std::int64_t last_timestamp = 0;
  std::size_t damages_seen = 0;
  LogEvent ev;
  std::string read_error;
  for (;;) {
    if (options.stop && *options.stop) {
      res.interrupted = true;
      break;
    }
    bool got = false;
    try {
      got = reader.next(&ev);
    } catch (const LogIoError& e) {
      read_error = e.what();
    }
    for (; damages_seen < reader.damages().size(); ++damages_seen) {
      const LogDamage& d = reader.damages()[damages_seen];
      res.damaged_events += d.sync_words;
      if (options.on_damage) options.on_damage(d);
    }
    if (!got) break;
    ++res.events;
    last_timestamp = ev.timestamp;
    sink.setTimestamp(ev.timestamp);
    const bool is_joint_state = ev.channel == ch.joint_state;
    if (options.copy_input) {
      bool own = false;
      for (const std::string* o : outputs) own = own || ev.channel == *o;
      if (own && !is_joint_state) {
        ++res.skipped;
      } else {
        sink.write(ev.channel, ev.data, ev.datalen);
      }
    }
    if (is_joint_state) {
      ++res.joint_states;
      const std::int64_t accepted = pipeline.counters().accepted;
      pipeline.onJointState(ev.data, ev.datalen, ev.timestamp);
      if (pipeline.counters().accepted != accepted) {
        if (accepted == 0) res.first_utime = pipeline.lastUtime();
        res.last_utime = pipeline.lastUtime();
      }
    }
    if (sink.failed()) break;
  }
  // A last status, then the output goes under its name: also when
  // interrupted, and after a write failure (it holds the whole events
  // written before it).
  sink.setTimestamp(last_timestamp);
  pipeline.publishStatus("stopping");
  std::string write_error = sink.error();
  if (write_error.empty()) {
    try {
      writer->close();
    } catch (const LogIoError& e) {
      write_error = e.what();
    }
  }
  res.written = writer->events();
  writer.reset();
  renameOutput(partial, output, options.force);

  res.input_bytes = reader.offset();
  res.damaged_bytes = reader.damagedBytes();
  res.damages = reader.damages();
  res.counters = pipeline.counters();
  res.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!write_error.empty())
    throw ReplayError(write_error + " (" + output + " holds the " + std::to_string(res.written) +
                      " whole events written before it)");
  if (!read_error.empty()) throw ReplayError(read_error);
  return res;
}

}  // namespace contactd
