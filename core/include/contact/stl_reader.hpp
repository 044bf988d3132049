#pragma once
/// \file stl_reader.hpp
/// Start-up loader for STL triangle meshes (binary and ASCII).  Used by
/// LinkSurfaces; never called in the per-cycle path.

#include <array>
#include <string>
#include <vector>

#include "contact/types.hpp"

namespace contact {

/// A triangle mesh as read from an STL file, with exactly-equal vertices
/// welded into one so that triangles share vertex indices.
struct StlMesh {
  std::vector<Vec3> vertices;                 ///< vertex positions, file frame and unit (m for our meshes)
  std::vector<std::array<int, 3>> triangles;  ///< vertex indices per triangle, in the file's winding
};

/// Reads a binary or an ASCII STL file.  The format is decided by the size:
/// a file of exactly 84 + 50 n bytes, n read at offset 80, is binary (even if
/// it starts with "solid", as some exporters write); otherwise a file that
/// starts with "solid" is parsed as ASCII.  The normals stored in the file are
/// ignored (callers compute them from the winding).  Vertices with exactly
/// equal coordinates are merged (-0 and +0 are equal).
/// Throws ModelError whose message names the file and says what is wrong:
/// missing or unreadable, empty, truncated or of a size that fits no binary
/// STL, malformed ASCII (with the line number), no triangles, or a
/// non-finite coordinate.
StlMesh readStl(const std::string& path);

}  // namespace contact
