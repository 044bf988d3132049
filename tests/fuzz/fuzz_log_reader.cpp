// libFuzzer target: arbitrary bytes as an LCM log through contactd::LogReader,
// from memory and, for the same bytes, from a FILE* with a tiny initial
// buffer (so its refill, compaction and growth run too).
//
// Checked every time (abort otherwise): every event lies inside the input,
// its header re-parses to what the reader returned and it validates
// (channel length in [1, 1024], printable channel, data length within the
// limit); events and damages tile the input exactly (no gap, no overlap,
// in order, ending at its last byte); every damage skips at least one byte;
// both readers return the same events and damages.  A small data limit
// (4096 bytes) is used for odd-sized inputs so the limit is exercised.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "contactd/log_io.hpp"

namespace {

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz_log_reader: check failed: %s\n", what);
    std::abort();
  }
}

std::uint32_t be32(const std::uint8_t* p) {
  return std::uint32_t{p[0]} << 24 | std::uint32_t{p[1]} << 16 | std::uint32_t{p[2]} << 8 | std::uint32_t{p[3]};
}
std::int64_t be64(const std::uint8_t* p) {
  return static_cast<std::int64_t>(std::uint64_t{be32(p)} << 32 | be32(p + 4));
}

struct Piece {
  std::int64_t offset, size;
  bool event;
  std::int64_t timestamp;
  std::string channel;
  std::int32_t datalen;
};

std::vector<Piece> readAll(contactd::LogReader& r, const std::uint8_t* data, std::size_t size, bool in_memory,
                           std::int64_t max_data) {
  std::vector<Piece> pieces;
  contactd::LogEvent ev;
  std::size_t damages = 0;
  const auto takeDamages = [&] {
    for (; damages < r.damages().size(); ++damages) {
      const auto& d = r.damages()[damages];
      check(d.skipped >= 1, "a damage skips at least one byte");
      check(!d.what.empty(), "a damage says why");
      pieces.push_back({d.offset, d.skipped, false, 0, std::string(), 0});
    }
  };
  while (r.next(&ev)) {
    takeDamages();
    check(ev.offset >= 0 && ev.size >= contactd::kLogHeaderSize + 1, "event offset and size");
    check(static_cast<std::uint64_t>(ev.offset + ev.size) <= size, "the event lies inside the input");
    const std::uint8_t* h = data + ev.offset;
    check(be32(h) == contactd::kLogSync, "sync word");
    check(be64(h + 4) == ev.eventnum && be64(h + 12) == ev.timestamp, "event number and timestamp");
    const auto chlen = static_cast<std::int32_t>(be32(h + 20));
    check(chlen >= 1 && chlen <= contactd::kMaxChannelLength, "channel length in [1, 1024]");
    check(static_cast<std::size_t>(chlen) == ev.channel.size(), "channel length");
    check(static_cast<std::int32_t>(be32(h + 24)) == ev.datalen, "data length");
    check(ev.datalen >= 0 && ev.datalen <= max_data, "data length within the limit");
    check(ev.size == contactd::kLogHeaderSize + chlen + ev.datalen, "event size");
    check(std::memcmp(h + contactd::kLogHeaderSize, ev.channel.data(), ev.channel.size()) == 0, "channel bytes");
    for (char c : ev.channel) check(c >= 0x20 && c <= 0x7e, "printable channel");
    check(ev.datalen == 0 || std::memcmp(h + contactd::kLogHeaderSize + chlen, ev.data, ev.datalen) == 0, "data bytes");
    if (in_memory) check(ev.data == h + contactd::kLogHeaderSize + chlen, "in memory, data points into the input");
    pieces.push_back({ev.offset, ev.size, true, ev.timestamp, std::string(ev.channel), ev.datalen});
  }
  takeDamages();
  check(!r.next(&ev), "the end stays the end");
  // Events and damages tile the input.
  std::int64_t at = 0;
  std::int64_t damaged = 0;
  for (const auto& p : pieces) {
    check(p.offset == at, "events and damages tile the input (no gap, no overlap)");
    at += p.size;
    if (!p.event) damaged += p.size;
  }
  check(at == static_cast<std::int64_t>(size), "events and damages cover the whole input");
  check(r.offset() == at, "offset() is the input size at the end");
  check(r.damagedBytes() == damaged, "damagedBytes() adds up");
  return pieces;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  contactd::LogReaderOptions opt;
  if (size % 2 == 1) opt.max_data = 4096;
  opt.initial_buffer = 32;
  contactd::LogReader mem(data, size, "memory", opt);
  const std::vector<Piece> a = readAll(mem, data, size, true, opt.max_data);

  if (size == 0) return 0;  // fmemopen wants a non-empty buffer
  std::FILE* f = fmemopen(const_cast<std::uint8_t*>(data), size, "rb");
  check(f != nullptr, "fmemopen");
  {
    contactd::LogReader file(f, "file", opt);
    const std::vector<Piece> b = readAll(file, data, size, false, opt.max_data);
    check(a.size() == b.size(), "memory and FILE* readers agree on the number of pieces");
    for (std::size_t i = 0; i < a.size(); ++i)
      check(a[i].offset == b[i].offset && a[i].size == b[i].size && a[i].event == b[i].event &&
                a[i].timestamp == b[i].timestamp && a[i].channel == b[i].channel && a[i].datalen == b[i].datalen,
            "memory and FILE* readers agree");
  }
  std::fclose(f);
  return 0;
}
