#pragma once
/// \file robot_model.hpp
/// The immutable robot model, built once from a serial-chain URDF.

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "contact/types.hpp"

namespace contact {

/// Raised when a URDF (or a mesh it names) cannot be used; what() names the
/// file and the element.
class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What a piece of link geometry is.
enum class GeometryKind { kMesh, kBox, kCylinder, kSphere };

/// One piece of a link's geometry (a mesh file or a primitive) and its pose
/// in the link frame.
struct LinkMesh {
  GeometryKind kind = GeometryKind::kMesh;
  std::string path;           ///< kMesh: resolved absolute path
  Pose T_L_M;                 ///< mesh frame in link frame
  Vec3 scale = Vec3::Ones();  ///< kMesh: URDF mesh scale (every component > 0)
  Vec3 size = Vec3::Zero();   ///< kBox: full sizes x, y, z; kCylinder: radius, length, 0; kSphere: radius, 0, 0 (m)
  std::string urdf;           ///< the URDF that names it (for messages)
  std::string link;           ///< the URDF link that carries it (a folded link keeps its own name)
  std::string element;        ///< "collision 1", "visual 2" (1-based, in the link's order)
  /// "link 'L' collision 1 (mesh 'FILE')" or "(box 0.1 0.2 0.3 m)", for messages.
  std::string describe() const;
};

/// Which geometry of a link becomes its surface.
enum class GeometryPreference {
  kCollision,  ///< the collision elements; the visual ones for a link without collision geometry
  kVisual,     ///< the visual elements; the collision ones for a link without visual geometry
};

/// Where to find `package://NAME/...` mesh files.
using PackageMap = std::map<std::string, std::string>;

/// How a URDF is read.
struct LoadOptions {
  PackageMap packages;
  GeometryPreference geometry = GeometryPreference::kCollision;
  /// Refuse a moving link whose inertia is not positive definite or that
  /// has no geometry, unless it is named in no_surface (for contactd; tools
  /// that need only the dynamics leave it off).
  bool strict = false;
  std::vector<std::string> no_surface;  ///< moving links allowed to have no surface (strict)
  /// The last link of the estimated chain; empty: the single leaf of the
  /// moving chain (an error naming the leaves where there are several).
  std::string tip_link;
  /// Position (rad or m) of a joint off the chain, folded into its parent
  /// there; a folded joint not named is at 0.
  std::map<std::string, double> fixed_positions;
};

/// One moving link: link i, moved by revolute joint i (1-based in messages,
/// stored 0-based here).  Fixed joints after it are folded in.
struct Link {
  std::string link_name;      ///< URDF name of the link moved by the joint
  std::string joint_name;     ///< URDF name of the revolute joint
  Pose T_parent_joint;        ///< joint frame (= this link's frame) in the parent link frame at q = 0
  Vec3 axis = Vec3::UnitZ();  ///< unit joint axis in the link frame
  double lower = 0.0;         ///< position limits, rad
  double upper = 0.0;
  double effort = 0.0;           ///< torque limit, N m
  double velocity = 0.0;         ///< speed limit, rad/s
  double mass = 0.0;             ///< kg, with the fixed children folded in
  Vec3 com = Vec3::Zero();       ///< centre of mass, link frame, m
  Mat3 inertia = Mat3::Zero();   ///< inertia about the com, link-frame axes, kg m^2
  std::vector<LinkMesh> meshes;  ///< geometry (collision, else visual; see GeometryPreference)
  bool no_surface = false;       ///< named in LoadOptions::no_surface
};

/// The robot: a chain of n revolute joints from the URDF root link.
struct RobotModel {
  std::string urdf_path;
  std::string name;
  std::string root_link;  ///< base frame B
  std::vector<LinkMesh> root_meshes;
  std::vector<Link> links;           ///< chain order, size n
  Vec3 gravity_B{0.0, 0.0, -9.81};   ///< gravity acceleration in base frame, m/s^2
  std::string tip_link;              ///< the chain's last link (given or chosen)
  std::vector<std::string> folded;   ///< one line per movable joint off the chain folded into its parent
  std::vector<std::string> dropped;  ///< one line per massless, geometry-less dummy link dropped

  int n() const { return static_cast<int>(links.size()); }
  /// Index 0..n-1 of the link with this link name, or -1.
  int linkIndex(const std::string& link_name) const;
};

/// Load a serial-chain URDF with revolute joints; fixed joints are folded into
/// their parent link.  Mesh paths are resolved relative to the URDF's folder,
/// through `packages`, or through ROS_PACKAGE_PATH.  Continuous joints are
/// accepted (no limits); prismatic, floating or planar joints, branches,
/// missing mesh files and inconsistent inertials are rejected with a
/// ModelError that names the file and the element.
RobotModel loadUrdf(const std::string& path, const PackageMap& packages = {});
/// Same, with options.  urdfdom's own parse errors are fatal (ModelError
/// with urdfdom's message, which names the link and the element).
RobotModel loadUrdf(const std::string& path, const LoadOptions& options);

}  // namespace contact
