#include "contact/robot_model.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <sstream>

#include <console_bridge/console.h>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>
#include <Eigen/Eigenvalues>

namespace contact {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail(const std::string& file, const std::string& what) { throw ModelError(file + ": " + what); }

Pose toPose(const urdf::Pose& u) {
  Pose T;
  Eigen::Quaterniond q(u.rotation.w, u.rotation.x, u.rotation.y, u.rotation.z);
  T.R = q.normalized().toRotationMatrix();
  T.p = Vec3(u.position.x, u.position.y, u.position.z);
  return T;
}

/// Resolve a URDF mesh filename: package://, file://, absolute, or relative
/// to the URDF's folder.
std::string resolveMesh(const std::string& urdf_path, const std::string& link, const std::string& filename,
                        const PackageMap& packages) {
  const std::string where = "link '" + link + "' mesh '" + filename + "'";
  fs::path candidate;
  const std::string kPackage = "package://";
  const std::string kFile = "file://";
  if (filename.rfind(kPackage, 0) == 0) {
    const std::string rest = filename.substr(kPackage.size());
    const auto slash = rest.find('/');
    if (slash == std::string::npos) fail(urdf_path, where + ": package URI has no path");
    const std::string pkg = rest.substr(0, slash);
    const std::string rel = rest.substr(slash + 1);
    auto it = packages.find(pkg);
    if (it != packages.end()) {
      candidate = fs::path(it->second) / rel;
    } else if (const char* rpp = std::getenv("ROS_PACKAGE_PATH")) {
      std::stringstream ss(rpp);
      std::string dir;
      while (std::getline(ss, dir, ':')) {
        if (fs::exists(fs::path(dir) / pkg / rel)) {
          candidate = fs::path(dir) / pkg / rel;
          break;
        }
      }
    }
    if (candidate.empty())
      fail(urdf_path, where + ": package '" + pkg + "' is not in the package map or ROS_PACKAGE_PATH");
  } else if (filename.rfind(kFile, 0) == 0) {
    candidate = filename.substr(kFile.size());
  } else {
    candidate = fs::path(filename);
    if (candidate.is_relative()) candidate = fs::path(urdf_path).parent_path() / candidate;
  }
  std::error_code ec;
  if (!fs::is_regular_file(candidate, ec)) fail(urdf_path, where + ": file not found: " + candidate.string());
  return fs::absolute(candidate).lexically_normal().string();
}

/// Mass properties accumulated while folding fixed links into a link.
struct MassAccumulator {
  double m = 0.0;
  Vec3 mc = Vec3::Zero();  // first moment, link frame
  Mat3 K = Mat3::Zero();   // rotational inertia about the link origin

  void add(double mass, const Vec3& com, const Mat3& I_com) {
    m += mass;
    mc += mass * com;
    K += I_com - mass * skew(com) * skew(com);
  }
  void store(Link* b) const {
    b->mass = m;
    b->com = m > 0.0 ? Vec3(mc / m) : Vec3::Zero();
    b->inertia = K + m * skew(b->com) * skew(b->com);
  }
};

/// Collects what urdfdom logs through console_bridge while it parses, so
/// that its errors become ours instead of lines on stderr.
class ParseLog : public console_bridge::OutputHandler {
 public:
  ParseLog() { console_bridge::useOutputHandler(this); }
  ~ParseLog() override { console_bridge::restorePreviousOutputHandler(); }
  ParseLog(const ParseLog&) = delete;
  ParseLog& operator=(const ParseLog&) = delete;
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR)
      errors += (errors.empty() ? "" : "; ") + text;
    else if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN)
      std::fprintf(stderr, "urdfdom warning: %s\n", text.c_str());
  }
  std::string errors;
};

std::string vec(const Vec3& v) {
  std::ostringstream os;
  os << v.x() << " " << v.y() << " " << v.z();
  return os.str();
}

}  // namespace

std::string LinkMesh::describe() const {
  std::string what;
  switch (kind) {
    case GeometryKind::kMesh:
      what = "mesh '" + path + "'";
      break;
    case GeometryKind::kBox:
      what = "box " + vec(size) + " m";
      break;
    case GeometryKind::kCylinder: {
      std::ostringstream os;
      os << "cylinder radius " << size.x() << " m length " << size.y() << " m";
      what = os.str();
      break;
    }
    case GeometryKind::kSphere: {
      std::ostringstream os;
      os << "sphere radius " << size.x() << " m";
      what = os.str();
      break;
    }
  }
  return (urdf.empty() ? "" : urdf + ": ") + "link '" + link + "' " + element + " (" + what + ")";
}

namespace {

class Loader {
 public:
  Loader(const std::string& path, const LoadOptions& options)
      : path_(path), packages_(options.packages), options_(options) {}

  RobotModel load() {
    std::error_code ec;
    if (!fs::is_regular_file(path_, ec)) fail(path_, "file not found");
    urdf::ModelInterfaceSharedPtr urdf;
    {
      ParseLog log;
      urdf = urdf::parseURDFFile(path_);
      if (!log.errors.empty()) fail(path_, "urdfdom: " + log.errors);
    }
    if (!urdf) fail(path_, "not a valid URDF (urdfdom could not parse it)");
    RobotModel model;
    model.urdf_path = fs::absolute(path_).lexically_normal().string();
    model.name = urdf->getName();
    urdf::LinkConstSharedPtr root = urdf->getRoot();
    if (!root) fail(path_, "no root link");
    model.root_link = root->name;

    MassAccumulator root_mass;  // the base's mass does not enter the dynamics
    urdf::JointConstSharedPtr next = foldLink(root, Pose(), &root_mass, &model.root_meshes);
    while (next) {
      if (model.n() >= kMaxJoints)
        fail(path_, "more than " + std::to_string(kMaxJoints) + " revolute joints (kMaxJoints)");
      Link b;
      b.joint_name = next->name;
      b.link_name = next->child_link_name;
      b.T_parent_joint = pending_ * toPose(next->parent_to_joint_origin_transform);
      Vec3 axis(next->axis.x, next->axis.y, next->axis.z);
      if (!(axis.norm() > 1e-12)) fail(path_, "joint '" + next->name + "': <axis> is zero");
      b.axis = axis.normalized();
      if (next->type == urdf::Joint::REVOLUTE) {
        if (!next->limits) fail(path_, "joint '" + next->name + "': revolute joint without <limit>");
        b.lower = next->limits->lower;
        b.upper = next->limits->upper;
        b.effort = next->limits->effort;
        b.velocity = next->limits->velocity;
        if (!(b.lower <= b.upper)) fail(path_, "joint '" + next->name + "': <limit> lower > upper");
      } else {  // continuous
        b.lower = -std::numeric_limits<double>::infinity();
        b.upper = std::numeric_limits<double>::infinity();
        if (next->limits) {
          b.effort = next->limits->effort;
          b.velocity = next->limits->velocity;
        }
      }
      urdf::LinkConstSharedPtr child = urdf->getLink(next->child_link_name);
      if (!child) fail(path_, "joint '" + next->name + "': child link missing");
      MassAccumulator acc;
      next = foldLink(child, Pose(), &acc, &b.meshes);
      acc.store(&b);
      model.links.push_back(b);
    }
    if (model.n() == 0) fail(path_, "no revolute joint: nothing to estimate");
    for (const std::string& name : options_.no_surface) {
      if (model.linkIndex(name) < 0) {
        std::string names;
        for (const Link& b : model.links) names += (names.empty() ? "" : ", ") + b.link_name;
        fail(path_, "no_surface names '" + name + "', which is not a moving link (moving links: " + names + ")");
      }
      Link& b = model.links[static_cast<std::size_t>(model.linkIndex(name))];
      b.no_surface = true;
      b.meshes.clear();  // named by the user: no surface, whatever the URDF has
    }
    for (const Link& b : model.links) {
      Eigen::SelfAdjointEigenSolver<Mat3> es(b.inertia);
      if (b.mass < 0.0 || es.eigenvalues().minCoeff() < -1e-12)
        fail(path_, "link '" + b.link_name + "': <inertial> is not physically consistent");
      if (!options_.strict) continue;
      if (!(b.mass > 0.0) || !(es.eigenvalues().minCoeff() > 0.0)) {
        std::ostringstream os;
        os << "link '" << b.link_name << "' (moved by joint '" << b.joint_name << "'): <inertial> gives mass " << b.mass
           << " kg and principal inertias " << es.eigenvalues().transpose()
           << " kg m^2 (with its fixed children); a moving link needs a positive mass and a positive-definite "
              "inertia (a missing or unparsed <inertial>?)";
        fail(path_, os.str());
      }
      if (b.meshes.empty() && !b.no_surface)
        fail(path_, "link '" + b.link_name + "' (moved by joint '" + b.joint_name +
                        "') has no collision or visual geometry (nor has any link fixed to it): give it one, or name "
                        "it in robot.no_surface to run without a surface there");
    }
    return model;
  }

 private:
  /// Add link `link` (at T_B_link in the current link's frame) and every link
  /// hanging from it by fixed joints to the current link.  Returns the one
  /// moving joint below them (or null at the end of the chain), with
  /// pending_ set to that joint's parent link frame in the link frame.
  urdf::JointConstSharedPtr foldLink(const urdf::LinkConstSharedPtr& link, const Pose& T_B_link, MassAccumulator* acc,
                                     std::vector<LinkMesh>* meshes) {
    if (link->inertial) {
      const urdf::Inertial& in = *link->inertial;
      const Pose T_B_I = T_B_link * toPose(in.origin);
      Mat3 I;
      I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
      if (!(in.mass >= 0.0) || !std::isfinite(in.mass)) fail(path_, "link '" + link->name + "': <mass> must be >= 0");
      acc->add(in.mass, T_B_I.p, T_B_I.R * I * T_B_I.R.transpose());
    }
    addMeshes(link, T_B_link, meshes);
    urdf::JointConstSharedPtr moving;
    Pose moving_parent;
    for (const urdf::JointSharedPtr& j : link->child_joints) {
      switch (j->type) {
        case urdf::Joint::FIXED: {
          urdf::LinkConstSharedPtr child;
          for (const auto& c : link->child_links)
            if (c->name == j->child_link_name) child = c;
          if (!child) fail(path_, "joint '" + j->name + "': child link missing");
          const Pose T_B_child = T_B_link * toPose(j->parent_to_joint_origin_transform);
          urdf::JointConstSharedPtr below = foldLink(child, T_B_child, acc, meshes);
          if (below) {
            if (moving)
              fail(path_, "link '" + link->name + "': the tree branches (joints '" + moving->name + "' and '" +
                              below->name + "'); only serial chains are supported");
            moving = below;
            moving_parent = pending_;
          }
          break;
        }
        case urdf::Joint::REVOLUTE:
        case urdf::Joint::CONTINUOUS:
          if (moving)
            fail(path_, "link '" + link->name + "': the tree branches (joints '" + moving->name + "' and '" + j->name +
                            "'); only serial chains are supported");
          moving = j;
          moving_parent = T_B_link;
          break;
        default:
          fail(path_, "joint '" + j->name + "': only revolute, continuous and fixed joints are supported");
      }
    }
    pending_ = moving_parent;
    return moving;
  }

  void addMeshes(const urdf::LinkConstSharedPtr& link, const Pose& T_B_link, std::vector<LinkMesh>* meshes) {
    auto take = [&](const urdf::GeometrySharedPtr& g, const urdf::Pose& origin, const std::string& element) {
      if (!g) return false;
      LinkMesh lm;
      lm.urdf = path_;
      lm.link = link->name;
      lm.element = element;
      lm.T_L_M = T_B_link * toPose(origin);
      const std::string where = "link '" + link->name + "' " + element;
      auto positive = [&](double x, const char* what) {
        if (!(x > 0.0) || !std::isfinite(x)) {
          std::ostringstream os;
          os << where << ": " << what << " must be positive and finite, got " << x;
          fail(path_, os.str());
        }
      };
      switch (g->type) {
        case urdf::Geometry::MESH: {
          const auto* mesh = static_cast<const urdf::Mesh*>(g.get());
          lm.path = resolveMesh(path_, link->name, mesh->filename, packages_);
          lm.scale = Vec3(mesh->scale.x, mesh->scale.y, mesh->scale.z);
          if (!lm.scale.allFinite() || !(lm.scale.array() > 0.0).all())
            fail(path_, where + " mesh '" + mesh->filename + "': scale \"" + vec(lm.scale) +
                            "\" must have three positive components (a mirroring or zero scale is refused)");
          break;
        }
        case urdf::Geometry::BOX: {
          const auto* box = static_cast<const urdf::Box*>(g.get());
          lm.kind = GeometryKind::kBox;
          lm.size = Vec3(box->dim.x, box->dim.y, box->dim.z);
          positive(lm.size.x(), "box size x");
          positive(lm.size.y(), "box size y");
          positive(lm.size.z(), "box size z");
          break;
        }
        case urdf::Geometry::CYLINDER: {
          const auto* cyl = static_cast<const urdf::Cylinder*>(g.get());
          lm.kind = GeometryKind::kCylinder;
          lm.size = Vec3(cyl->radius, cyl->length, 0.0);
          positive(cyl->radius, "cylinder radius");
          positive(cyl->length, "cylinder length");
          break;
        }
        case urdf::Geometry::SPHERE: {
          const auto* sph = static_cast<const urdf::Sphere*>(g.get());
          lm.kind = GeometryKind::kSphere;
          lm.size = Vec3(sph->radius, 0.0, 0.0);
          positive(sph->radius, "sphere radius");
          break;
        }
        default:
          fail(path_, where + ": unknown geometry type");
      }
      meshes->push_back(lm);
      return true;
    };
    const bool visual_first = options_.geometry == GeometryPreference::kVisual;
    auto takeAll = [&](bool visual) {
      bool any = false;
      int k = 0;
      if (visual) {
        for (const auto& v : link->visual_array) any |= take(v->geometry, v->origin, "visual " + std::to_string(++k));
      } else {
        for (const auto& c : link->collision_array)
          any |= take(c->geometry, c->origin, "collision " + std::to_string(++k));
      }
      return any;
    };
    if (!takeAll(visual_first)) takeAll(!visual_first);
  }

  std::string path_;
  const PackageMap& packages_;
  const LoadOptions& options_;
  Pose pending_;
};

}  // namespace

int RobotModel::linkIndex(const std::string& link_name) const {
  for (int i = 0; i < n(); ++i)
    if (links[i].link_name == link_name) return i;
  return -1;
}

RobotModel loadUrdf(const std::string& path, const PackageMap& packages) {
  LoadOptions options;
  options.packages = packages;
  return Loader(path, options).load();
}

RobotModel loadUrdf(const std::string& path, const LoadOptions& options) { return Loader(path, options).load(); }

}  // namespace contact
