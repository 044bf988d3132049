#pragma once
// The corpus replay both fuzz targets share: every regular file of a folder,
// in name order, through LLVMFuzzerTestOneInput (a normal executable, no
// libFuzzer needed; a crash or a failed check aborts).

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace contact_fuzz {

/// Replays `dir`; returns 0, or 1 when it holds fewer than `min_inputs`
/// files.  `name` prefixes the messages, `checked` says what held.
inline int replayCorpus(const char* dir, std::size_t min_inputs, const char* name, const char* checked) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::size_t bytes = 0;
  for (const auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    const std::vector<std::uint8_t> data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    bytes += data.size();
    LLVMFuzzerTestOneInput(data.data(), data.size());
  }
  std::printf("%s: %zu corpus inputs (%zu bytes) replayed: %s\n", name, files.size(), bytes, checked);
  if (files.size() < min_inputs) {
    std::fprintf(stderr, "%s: only %zu inputs in %s (expected at least %zu)\n", name, files.size(), dir, min_inputs);
    return 1;
  }
  return 0;
}

}  // namespace contact_fuzz
