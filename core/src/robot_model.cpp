#include "contact/robot_model.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>
#include <set>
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

    selectChain(*urdf, root, &model);
    MassAccumulator root_mass;  // the base's mass does not enter the dynamics
    urdf::JointConstSharedPtr next = foldLink(root, Pose(), &root_mass, &model.root_meshes, root->name, &model);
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
      next = foldLink(child, Pose(), &acc, &b.meshes, child->name, &model);
      acc.store(&b);
      model.links.push_back(b);
    }
    if (model.n() == 0) fail(path_, "no revolute joint: nothing to estimate");
    for (const auto& [name, q] : options_.fixed_positions) {
      if (!used_positions_.count(name)) {
        fail(path_, "fixed_positions names joint '" + name + "', which is not a joint folded off the chain (" +
                        (urdf->getJoint(name) ? "it is on the chain or fixed" : "no such joint") + ")");
      }
    }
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
  /// Picks the chain: drops the dummy subtrees, chooses the tip, marks the
  /// links from the root to it (on_path_).
  void selectChain(const urdf::ModelInterface& urdf, const urdf::LinkConstSharedPtr& root, RobotModel* model) {
    // Dummy subtrees: hung by a movable joint, no link in them has mass or geometry (Gazebo's *_stiffness joints).
    std::function<bool(const urdf::LinkConstSharedPtr&)> empty = [&](const urdf::LinkConstSharedPtr& l) {
      if (l->name == options_.tip_link) return false;
      if (l->inertial && l->inertial->mass != 0.0) return false;
      if (!l->collision_array.empty() || !l->visual_array.empty()) return false;
      for (const auto& c : l->child_links)
        if (!empty(c)) return false;
      return true;
    };
    std::function<void(const urdf::LinkConstSharedPtr&)> findDummies = [&](const urdf::LinkConstSharedPtr& l) {
      for (const urdf::JointSharedPtr& j : l->child_joints) {
        const urdf::LinkConstSharedPtr c = urdf.getLink(j->child_link_name);
        if (!c) fail(path_, "joint '" + j->name + "': child link missing");
        if (j->type != urdf::Joint::FIXED && empty(c)) {  // an empty fixed link changes nothing
          dropped_.insert(j->name);
          model->dropped.push_back("dropped link '" + c->name + "' (joint '" + j->name + "', " + typeName(j->type) +
                                   ", from '" + l->name + "'): no mass and no geometry");
        } else {
          findDummies(c);
        }
      }
    };
    findDummies(root);
    // Leaves of the moving chain: links moved by a revolute or continuous
    // joint with none below them.
    auto revolute = [](const urdf::JointConstSharedPtr& j) {
      return j->type == urdf::Joint::REVOLUTE || j->type == urdf::Joint::CONTINUOUS;
    };
    std::function<bool(const urdf::LinkConstSharedPtr&)> revoluteBelow = [&](const urdf::LinkConstSharedPtr& l) {
      for (const urdf::JointSharedPtr& j : l->child_joints) {
        if (dropped_.count(j->name)) continue;
        if (revolute(j) || revoluteBelow(urdf.getLink(j->child_link_name))) return true;
      }
      return false;
    };
    std::string tip = options_.tip_link;
    if (tip.empty()) {
      std::vector<std::string> leaves;
      std::function<void(const urdf::LinkConstSharedPtr&)> walk = [&](const urdf::LinkConstSharedPtr& l) {
        for (const urdf::JointSharedPtr& j : l->child_joints) {
          if (dropped_.count(j->name)) continue;
          const urdf::LinkConstSharedPtr c = urdf.getLink(j->child_link_name);
          if (revolute(j) && !revoluteBelow(c)) leaves.push_back(c->name);
          walk(c);
        }
      };
      walk(root);
      if (leaves.empty()) fail(path_, "no revolute joint: nothing to estimate");
      if (leaves.size() > 1) {
        std::string names;
        for (const auto& l : leaves) names += (names.empty() ? "'" : ", '") + l + "'";
        fail(path_, "the moving chain has " + std::to_string(leaves.size()) + " leaves (" + names +
                        "): name the chain's last link in robot.tip_link");
      }
      tip = leaves.front();
    }
    urdf::LinkConstSharedPtr t = urdf.getLink(tip);
    if (!t) fail(path_, "tip_link '" + tip + "' is not a link of the URDF");
    model->tip_link = tip;
    for (; t; t = t->getParent()) on_path_.insert(t->name);
  }

  static const char* typeName(int type) {
    switch (type) {
      case urdf::Joint::REVOLUTE:
        return "revolute";
      case urdf::Joint::CONTINUOUS:
        return "continuous";
      case urdf::Joint::PRISMATIC:
        return "prismatic";
      case urdf::Joint::FLOATING:
        return "floating";
      case urdf::Joint::PLANAR:
        return "planar";
      case urdf::Joint::FIXED:
        return "fixed";
      default:
        return "unknown";
    }
  }

  /// The pose of a joint's child frame in its parent link frame, the joint at its fixed position.
  Pose foldedJointPose(const urdf::JointConstSharedPtr& j, const std::string& parent, const std::string& into,
                       RobotModel* model) {
    const Pose origin = toPose(j->parent_to_joint_origin_transform);
    if (j->type == urdf::Joint::FIXED) return origin;
    if (j->type != urdf::Joint::REVOLUTE && j->type != urdf::Joint::CONTINUOUS && j->type != urdf::Joint::PRISMATIC)
      fail(path_, "joint '" + j->name + "' (" + typeName(j->type) +
                      ", off the chain): only revolute, continuous, "
                      "prismatic and fixed joints can be folded");
    double q = 0.0;
    const auto it = options_.fixed_positions.find(j->name);
    if (it != options_.fixed_positions.end()) q = it->second;
    used_positions_.insert(j->name);
    if (!std::isfinite(q)) fail(path_, "fixed_positions: joint '" + j->name + "': not a finite number");
    if (j->limits && j->type != urdf::Joint::CONTINUOUS && (q < j->limits->lower || q > j->limits->upper)) {
      std::ostringstream os;
      os << "fixed_positions: joint '" << j->name << "' at " << q << " is outside its <limit> [" << j->limits->lower
         << ", " << j->limits->upper << "]";
      fail(path_, os.str());
    }
    Vec3 axis(j->axis.x, j->axis.y, j->axis.z);
    if (!(axis.norm() > 1e-12)) fail(path_, "joint '" + j->name + "': <axis> is zero");
    axis.normalize();
    Pose motion;
    if (j->type == urdf::Joint::PRISMATIC)
      motion.p = q * axis;
    else
      motion.R = Eigen::AngleAxisd(q, axis).toRotationMatrix();
    std::ostringstream os;
    os << "folded joint '" << j->name << "' (" << typeName(j->type) << ", '" << parent << "' -> '" << j->child_link_name
       << "') at " << q << (j->type == urdf::Joint::PRISMATIC ? " m" : " rad") << " into link '" << into << "'";
    model->folded.push_back(os.str());
    return origin * motion;
  }

  /// Add link `link` (at T_B_link in the current link's frame) and every link
  /// hanging from it off the chain, or by fixed joints on it, to the current
  /// link `into`.  Returns the one moving joint of the chain below them (or
  /// null at the tip), with pending_ set to that joint's parent link frame in
  /// the link frame.
  urdf::JointConstSharedPtr foldLink(const urdf::LinkConstSharedPtr& link, const Pose& T_B_link, MassAccumulator* acc,
                                     std::vector<LinkMesh>* meshes, const std::string& into, RobotModel* model) {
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
    const bool on_chain = on_path_.count(link->name) > 0 && link->name != model->tip_link;
    for (const urdf::JointSharedPtr& j : link->child_joints) {
      if (dropped_.count(j->name)) continue;
      urdf::LinkConstSharedPtr child;
      for (const auto& c : link->child_links)
        if (c->name == j->child_link_name) child = c;
      if (!child) fail(path_, "joint '" + j->name + "': child link missing");
      if (on_chain && on_path_.count(child->name)) {
        if (j->type == urdf::Joint::REVOLUTE || j->type == urdf::Joint::CONTINUOUS) {
          moving = j;
          moving_parent = T_B_link;
        } else if (j->type == urdf::Joint::FIXED) {
          moving = foldLink(child, T_B_link * toPose(j->parent_to_joint_origin_transform), acc, meshes, into, model);
          moving_parent = pending_;
        } else {
          fail(path_, "joint '" + j->name + "' (" + typeName(j->type) + ") is on the chain from the root to '" +
                          model->tip_link +
                          "': the estimated chain has revolute, continuous and fixed joints only (choose another "
                          "robot.tip_link to fold it)");
        }
        continue;
      }
      const Pose T_B_child = T_B_link * foldedJointPose(j, link->name, into, model);
      foldLink(child, T_B_child, acc, meshes, into, model);  // off the chain: nothing moving comes back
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
  std::set<std::string> on_path_;         // links from the root to the tip
  std::set<std::string> dropped_;         // joints to dummy subtrees
  std::set<std::string> used_positions_;  // folded movable joints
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
