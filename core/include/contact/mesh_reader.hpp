#pragma once
/// \file mesh_reader.hpp
/// Start-up loader for link geometry: mesh files through assimp (STL binary
/// and ASCII, OBJ, COLLADA/DAE, glTF/GLB, PLY) and URDF primitives (box,
/// cylinder, sphere) as triangle meshes.  Never called in the per-cycle path.
///
/// Conventions (the mesh comes back in the URDF's frame convention, Z up,
/// metres times the URDF scale applied later by the caller):
/// - STL, OBJ, PLY: the file's coordinates as they are (no unit in the format).
/// - DAE: `<unit meter="s">` scales the file (assimp applies it) and
///   `<up_axis>` is honoured: a Z_UP file comes back as written, a Y_UP file
///   is turned so that its +Y is +Z (as Gazebo does).
/// - glTF/GLB: glTF is Y-up by its specification; +Y becomes +Z, +Z becomes
///   -Y (as Drake and rviz do), after the file's node transforms.
/// Node transforms of scene formats (DAE, glTF) are applied.

#include <array>
#include <string>
#include <vector>

#include "contact/types.hpp"

namespace contact {

/// A triangle mesh with exactly-equal vertices welded into one, so that
/// triangles share vertex indices (the topology the surface queries need).
struct TriangleMesh {
  std::vector<Vec3> vertices;                 ///< vertex positions
  std::vector<std::array<int, 3>> triangles;  ///< vertex indices per triangle, in the file's winding
  std::string format;                         ///< "STL", "OBJ", "DAE", "glTF", "GLB", "PLY", "box", ...
};

/// The format name of a mesh file from its extension ("" if not one we read).
std::string meshFormat(const std::string& path);

/// Reads a mesh file through assimp, every mesh of its scene, with the
/// conventions above.  Throws ModelError naming the file, its format and why
/// it is refused (unknown extension, assimp's own message, no triangles, a
/// non-finite coordinate).
TriangleMesh readMesh(const std::string& path);

/// Segments of a tessellated cylinder's circle and of a sphere's parallels;
/// a sphere has kSphereStacks stacks.  The polygon's corners are on the true
/// surface (inscribed): a 32-gon is at most r (1 - cos(pi/32)) = 0.48 % of r inside.
constexpr int kCircleSegments = 32;
constexpr int kSphereStacks = 16;
/// Box of full sizes (x, y, z) centred on the origin: 12 triangles.
TriangleMesh boxMesh(const Vec3& size);
/// Cylinder of this radius and length along z, centred on the origin: 4 kCircleSegments triangles.
TriangleMesh cylinderMesh(double radius, double length);
/// Sphere of this radius on the origin (UV sphere): 2 kCircleSegments (kSphereStacks - 1) triangles.
TriangleMesh sphereMesh(double radius);

/// Edge topology of a triangle mesh (vertices welded).
struct MeshTopology {
  int boundary_edges = 0;      ///< edges of one triangle only (the mesh is open there)
  int non_manifold_edges = 0;  ///< edges of three or more triangles
  int misoriented_edges = 0;   ///< edges whose two triangles run it the same way (inconsistent winding)
  bool closed() const { return boundary_edges == 0 && non_manifold_edges == 0 && misoriented_edges == 0; }
};
MeshTopology meshTopology(const std::vector<std::array<int, 3>>& triangles);

}  // namespace contact
