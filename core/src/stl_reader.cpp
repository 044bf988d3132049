/// \file stl_reader.cpp
/// Binary and ASCII STL reader with exact vertex welding.

#include "contact/stl_reader.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <numeric>
#include <sstream>

#include "contact/robot_model.hpp"

namespace contact {
namespace {

constexpr std::size_t kHeaderBytes = 80;
constexpr std::size_t kPreambleBytes = 84;  // header + uint32 triangle count
constexpr std::size_t kTriangleBytes = 50;  // normal, 3 vertices (12 floats), uint16 attribute

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw ModelError("STL file '" + path + "': " + what);
}

std::uint32_t readU32(const char* p) {
  const auto* b = reinterpret_cast<const unsigned char*>(p);
  return static_cast<std::uint32_t>(b[0]) | (static_cast<std::uint32_t>(b[1]) << 8) |
         (static_cast<std::uint32_t>(b[2]) << 16) | (static_cast<std::uint32_t>(b[3]) << 24);
}

float readF32(const char* p) {
  const std::uint32_t bits = readU32(p);  // STL is little-endian whatever the host
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

bool startsWithSolid(const std::string& data) {
  std::size_t i = 0;
  while (i < data.size() && std::isspace(static_cast<unsigned char>(data[i]))) ++i;
  return data.compare(i, 5, "solid") == 0;
}

/// Triangle soup: three corners per triangle, before welding.
using Soup = std::vector<Vec3>;

void readBinary(const std::string& path, const std::string& data, std::uint32_t count, Soup* soup) {
  soup->reserve(3 * static_cast<std::size_t>(count));
  for (std::uint32_t t = 0; t < count; ++t) {
    const char* rec = data.data() + kPreambleBytes + kTriangleBytes * t;
    for (int k = 0; k < 3; ++k) {
      const char* v = rec + 12 + 12 * k;  // skip the stored normal
      const Vec3 x(readF32(v), readF32(v + 4), readF32(v + 8));
      if (!x.allFinite()) {
        fail(path, "triangle " + std::to_string(t) + " has a non-finite vertex coordinate");
      }
      soup->push_back(x);
    }
  }
}

/// Whitespace tokenizer that tracks line numbers for error messages.
class Tokens {
 public:
  explicit Tokens(const std::string& data) : data_(data) {}
  /// Next token, or an empty string at the end.
  std::string next() {
    while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_]))) {
      if (data_[pos_] == '\n') ++line_;
      ++pos_;
    }
    const std::size_t start = pos_;
    while (pos_ < data_.size() && !std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
    return data_.substr(start, pos_ - start);
  }
  void skipLine() {
    while (pos_ < data_.size() && data_[pos_] != '\n') ++pos_;
  }
  int line() const { return line_; }

 private:
  const std::string& data_;
  std::size_t pos_ = 0;
  int line_ = 1;
};

/// A token as it may appear in a message: printable, bytes outside it as
/// \xNN, at most 40 characters (a garbage file must not put raw bytes on a terminal).
std::string printable(const std::string& t) {
  static const char* kHex = "0123456789abcdef";
  std::string out;
  for (const char ch : t) {
    if (out.size() >= 40) return out + "...";
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c < 0x7f) {
      out += ch;
    } else {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

/// Parses ASCII STL into `soup`; returns an empty string on success, else why not.
std::string readAscii(const std::string& data, Soup* soup) {
  Tokens tok(data);
  auto where = [&tok] { return "line " + std::to_string(tok.line()) + ": "; };
  auto expect = [&](const char* word) -> std::string {
    const std::string t = tok.next();
    if (t != word)
      return where() + "expected '" + word + "', found '" + (t.empty() ? "end of file" : printable(t)) + "'";
    return {};
  };
  auto number = [&](double* x) -> std::string {
    const std::string t = tok.next();
    if (t.empty()) return where() + "expected a number, found end of file";
    char* end = nullptr;
    *x = std::strtod(t.c_str(), &end);
    if (end != t.c_str() + t.size()) return where() + "'" + printable(t) + "' is not a number";
    if (!std::isfinite(*x)) return where() + "non-finite coordinate '" + printable(t) + "'";
    return {};
  };

  std::string t = tok.next();
  if (t != "solid") return where() + "does not start with 'solid'";
  tok.skipLine();  // the solid's name, if any, may hold any words
  for (;;) {
    t = tok.next();
    if (t == "endsolid") {
      tok.skipLine();
      t = tok.next();
      if (t.empty()) break;
      if (t != "solid") return where() + "unexpected '" + printable(t) + "' after 'endsolid'";
      tok.skipLine();
      continue;
    }
    if (t != "facet")
      return where() + "expected 'facet' or 'endsolid', found '" + (t.empty() ? "end of file" : printable(t)) + "'";
    std::string err = expect("normal");
    double ignored = 0.0;
    for (int k = 0; k < 3 && err.empty(); ++k) err = number(&ignored);
    if (err.empty()) err = expect("outer");
    if (err.empty()) err = expect("loop");
    for (int k = 0; k < 3 && err.empty(); ++k) {
      err = expect("vertex");
      Vec3 x;
      for (int j = 0; j < 3 && err.empty(); ++j) err = number(&x[j]);
      if (err.empty()) soup->push_back(x);
    }
    if (err.empty()) {
      const std::string e = tok.next();
      if (e == "vertex")
        err = where() + "facet with more than 3 vertices";
      else if (e != "endloop")
        err = where() + "expected 'endloop', found '" + (e.empty() ? "end of file" : printable(e)) + "'";
    }
    if (err.empty()) err = expect("endfacet");
    if (!err.empty()) return err;
  }
  return {};
}

/// Merges exactly-equal corners; fills the mesh's vertex and index arrays.
void weld(const Soup& soup, StlMesh* mesh) {
  const std::size_t n = soup.size();
  std::vector<Vec3> pts(n);
  for (std::size_t i = 0; i < n; ++i) pts[i] = (soup[i].array() + 0.0).matrix();  // -0 -> +0
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  auto less = [&pts](int a, int b) {
    const Vec3& p = pts[a];
    const Vec3& q = pts[b];
    if (p.x() != q.x()) return p.x() < q.x();
    if (p.y() != q.y()) return p.y() < q.y();
    return p.z() < q.z();
  };
  std::sort(order.begin(), order.end(), less);
  std::vector<int> id(n, -1);
  mesh->vertices.clear();
  for (std::size_t i = 0; i < n; ++i) {
    if (i == 0 || pts[order[i]] != pts[order[i - 1]]) mesh->vertices.push_back(pts[order[i]]);
    id[order[i]] = static_cast<int>(mesh->vertices.size()) - 1;
  }
  mesh->triangles.resize(n / 3);
  for (std::size_t t = 0; t < n / 3; ++t) {
    mesh->triangles[t] = {id[3 * t], id[3 * t + 1], id[3 * t + 2]};
  }
}

}  // namespace

StlMesh readStl(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open (missing or unreadable)");
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) fail(path, "read error");
  if (data.empty()) fail(path, "empty file (0 bytes)");

  Soup soup;
  const bool solid = startsWithSolid(data);
  if (data.size() >= kPreambleBytes) {
    const std::uint32_t count = readU32(data.data() + kHeaderBytes);
    const std::uint64_t expected = kPreambleBytes + kTriangleBytes * static_cast<std::uint64_t>(count);
    if (data.size() == expected) {
      if (count == 0) fail(path, "binary STL with 0 triangles");
      readBinary(path, data, count, &soup);
    } else if (!solid) {
      std::ostringstream os;
      os << (data.size() < expected ? "truncated" : "bad size for a") << " binary STL: header says " << count
         << " triangles, so " << expected << " bytes, but the file has " << data.size() << " bytes";
      fail(path, os.str());
    }
  } else if (!solid) {
    fail(path, "too short for a binary STL (" + std::to_string(data.size()) + " bytes < 84) and not ASCII STL");
  }
  if (soup.empty()) {
    // Starts with "solid" and does not have a binary size: ASCII.
    const std::string err = readAscii(data, &soup);
    if (!err.empty()) {
      fail(path, "not a binary STL (size " + std::to_string(data.size()) +
                     " bytes fits no triangle count) and not valid ASCII STL: " + err);
    }
    if (soup.empty()) fail(path, "ASCII STL with no facets");
  }
  StlMesh mesh;
  weld(soup, &mesh);
  return mesh;
}

}  // namespace contact
