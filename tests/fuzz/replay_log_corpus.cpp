// Replays every file of the log-reader corpus through fuzz_log_reader's
// target (a normal executable, no libFuzzer needed): a crash or a failed
// check aborts.
//   replay_log_corpus DIR            replay, require at least 10 inputs
//   replay_log_corpus --seeds DIR    write the hand-made seed logs to DIR

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "corpus_replay.hpp"

namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;

void put(Bytes& b, std::uint64_t v, int bytes) {
  for (int i = bytes - 1; i >= 0; --i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}

Bytes event(std::int64_t num, std::int64_t ts, const std::string& channel, const Bytes& data,
            std::uint32_t sync = 0xEDA1DA01u, std::int64_t chlen = -1, std::int64_t datalen = -1) {
  Bytes b;
  put(b, sync, 4);
  put(b, static_cast<std::uint64_t>(num), 8);
  put(b, static_cast<std::uint64_t>(ts), 8);
  put(b, static_cast<std::uint64_t>(chlen < 0 ? static_cast<std::int64_t>(channel.size()) : chlen), 4);
  put(b, static_cast<std::uint64_t>(datalen < 0 ? static_cast<std::int64_t>(data.size()) : datalen), 4);
  b.insert(b.end(), channel.begin(), channel.end());
  b.insert(b.end(), data.begin(), data.end());
  return b;
}

Bytes cat(std::initializer_list<Bytes> parts) {
  Bytes b;
  for (const auto& p : parts) b.insert(b.end(), p.begin(), p.end());
  return b;
}

int writeSeeds(const std::string& dir) {
  fs::create_directories(dir);
  const auto write = [&](const std::string& name, const Bytes& b) {
    std::ofstream f(fs::path(dir) / ("seed_" + name), std::ios::binary);
    f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  };
  const Bytes d(40, 0x5a);
  const Bytes e0 = event(0, 1000, "JOINT_STATE", d), e1 = event(1, 2000, "CONTACT_TRUTH", Bytes(12, 1)),
              e2 = event(2, 3000, "JOINT_STATE", d);
  const Bytes valid = cat({e0, e1, e2});
  write("valid", valid);
  write("valid_empty_data", cat({event(0, 0, "X", Bytes()), e1}));
  write("empty", Bytes());
  write("one_byte", Bytes{0xED});
  write("sync_only", Bytes{0xED, 0xA1, 0xDA, 0x01});
  // The 139-byte header that crashes LCM 1.3.1's reader (data length 2^31-1).
  write("huge_datalen_139", event(0, 0, "JOINT_STATE", Bytes(100, 0), 0xEDA1DA01u, -1, 0x7fffffff));
  write("negative_datalen", cat({event(0, 0, "JOINT_STATE", d, 0xEDA1DA01u, -1, 0xffffffff), e1}));
  write("zero_chlen", cat({e0, event(1, 0, "", d), e2}));
  write("huge_chlen", cat({e0, event(1, 0, "JOINT_STATE", d, 0xEDA1DA01u, 0x7fffffff), e2}));
  write("chlen_1025", cat({e0, event(1, 0, std::string(1025, 'A'), d), e2}));
  write("chlen_1024", cat({e0, event(1, 0, std::string(1024, 'A'), d), e2}));
  write("nonprintable_channel", cat({e0, event(1, 0, std::string("JOINT\nSTATE"), d), e2}));
  write("bad_sync", cat({e0, event(1, 0, "JOINT_STATE", d, 0xEDA1DA02u), e2}));
  write("cut_header", Bytes(valid.begin(), valid.begin() + static_cast<long>(e0.size() + e1.size() + 10)));
  write("cut_channel", Bytes(valid.begin(), valid.begin() + static_cast<long>(e0.size() + e1.size() + 32)));
  write("cut_data", Bytes(valid.begin(), valid.end() - 1));
  write("garbage_mid", cat({e0, Bytes{1, 2, 3, 0xED, 0xA1, 0xDA, 0x01, 9, 9, 9}, e1, e2}));
  write("garbage_start", cat({Bytes(50, 0xff), valid}));
  write("garbage_end", cat({valid, Bytes(30, 0x00)}));
  write("datalen_past_end", cat({e0, event(1, 0, "JOINT_STATE", d, 0xEDA1DA01u, -1, 10000)}));
  write("sync_inside_data", cat({event(0, 0, "A", cat({Bytes{0xED, 0xA1, 0xDA, 0x01}, Bytes(30, 0)})), e1}));
  write("data_4097", cat({event(0, 0, "BIG", Bytes(4097, 7)), e1}));
  std::printf("seeds written to %s\n", dir.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 3 && std::string(argv[1]) == "--seeds") return writeSeeds(argv[2]);
  if (argc != 2) {
    std::fprintf(stderr, "usage: replay_log_corpus DIR | --seeds DIR\n");
    return 2;
  }
  return contact_fuzz::replayCorpus(argv[1], 10, "replay_log_corpus", "no crash, events and damages tile every input");
}
