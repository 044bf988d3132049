#include "contactd/replay.hpp"

#include <chrono>
#include <cstring>
#include <vector>

namespace contactd {

void LogSink::publish(const std::string& channel, const std::uint8_t* data, int size, std::int64_t /*utime*/) {
  write(channel, data, size);
}

void LogSink::write(const std::string& channel, const void* data, int size) {
  lcm::LogEvent ev;
  ev.eventnum = 0;  // filled in by the writer
  ev.timestamp = timestamp_;
  ev.channel = channel;
  ev.datalen = size;
  ev.data = const_cast<void*>(data);
  if (log_.writeEvent(&ev) != 0) throw ReplayError(path_ + ": cannot write an event");
  ++written_;
}

ReplayResult runReplay(const DaemonConfig& cfg, const std::string& input, const std::string& output,
                       const ReplayOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  lcm::LogFile in(input, "r");
  if (!in.good()) throw ReplayError(input + ": cannot open the input log");
  lcm::LogFile out(output, "w");
  if (!out.good()) throw ReplayError(output + ": cannot create the output log");
  LogSink sink(out, output);
  Pipeline pipeline(cfg, sink);
  const Channels& ch = cfg.channels;
  const std::string* outputs[] = {&ch.residual, &ch.pinv, &ch.cpf, &ch.particles, &ch.status};

  ReplayResult res;
  std::int64_t last_timestamp = 0;
  while (const lcm::LogEvent* ev = in.readNextEvent()) {
    ++res.events;
    last_timestamp = ev->timestamp;
    sink.setTimestamp(ev->timestamp);
    const bool is_joint_state = ev->channel == ch.joint_state;
    if (options.copy_input) {
      bool own = false;
      for (const std::string* o : outputs) own = own || ev->channel == *o;
      if (own && !is_joint_state) {
        ++res.skipped;
      } else {
        sink.write(ev->channel, ev->data, ev->datalen);
      }
    }
    if (is_joint_state) {
      ++res.joint_states;
      const std::int64_t accepted = pipeline.counters().accepted;
      pipeline.onJointState(ev->data, ev->datalen, ev->timestamp);
      if (pipeline.counters().accepted != accepted) {
        if (accepted == 0) res.first_utime = pipeline.lastUtime();
        res.last_utime = pipeline.lastUtime();
      }
    }
  }
  sink.setTimestamp(last_timestamp);
  pipeline.publishStatus("stopping");
  res.written = sink.written();
  res.counters = pipeline.counters();
  res.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace contactd
