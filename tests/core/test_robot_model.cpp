// URDF loader: folding of fixed joints and the errors a user sees.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "contact/mesh_surface.hpp"
#include "contact/robot_model.hpp"
#include "mesh_fixtures.hpp"

namespace contact {
namespace {

namespace fs = std::filesystem;

class UrdfFile {
 public:
  explicit UrdfFile(const std::string& link) {
    dir_ =
        fs::temp_directory_path() / ("contact_urdf_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++));
    fs::create_directories(dir_);
    path_ = (dir_ / "robot.urdf").string();
    std::ofstream(path_) << "<?xml version=\"1.0\"?>\n<robot name=\"t\">\n" << link << "</robot>\n";
  }
  ~UrdfFile() { fs::remove_all(dir_); }
  const std::string& path() const { return path_; }
  fs::path dir() const { return dir_; }

 private:
  static inline int counter_ = 0;
  fs::path dir_;
  std::string path_;
};

const char* kLink = R"(<link name="%s"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>
<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
)";

std::string link(const std::string& name) {
  char buf[512];
  std::snprintf(buf, sizeof buf, kLink, name.c_str());
  return buf;
}
std::string joint(const std::string& name, const std::string& type, const std::string& parent, const std::string& child,
                  const std::string& xyz = "0 0 0.2") {
  return "<joint name=\"" + name + "\" type=\"" + type + "\"><parent link=\"" + parent + "\"/><child link=\"" + child +
         "\"/><origin xyz=\"" + xyz + "\"/><axis xyz=\"0 0 1\"/>" +
         (type == "revolute" || type == "prismatic" ? "<limit lower=\"-1\" upper=\"1\" effort=\"10\" velocity=\"1\"/>"
                                                    : "") +
         "</joint>\n";
}

std::string errorOf(const std::string& path) {
  try {
    loadUrdf(path);
  } catch (const ModelError& e) {
    return e.what();
  }
  return "";
}

TEST(RobotModel, FoldsFixedJointsIntoTheMovingBody) {
  UrdfFile f(link("base") + link("a") + link("a_tool") + link("b") + joint("j1", "revolute", "base", "a") +
             joint("fix", "fixed", "a", "a_tool", "0.1 0 0") + joint("j2", "revolute", "a_tool", "b"));
  const RobotModel m = loadUrdf(f.path());
  ASSERT_EQ(m.n(), 2);
  EXPECT_DOUBLE_EQ(m.links[0].mass, 2.0);
  EXPECT_NEAR(m.links[0].com.x(), 0.05, 1e-15);  // midway between a's com and a_tool's
  // Parallel axis: each 1 kg com is 0.05 m from the merged com along x.
  EXPECT_NEAR(m.links[0].inertia(1, 1), 0.02 + 2 * 0.05 * 0.05, 1e-15);
  EXPECT_NEAR(m.links[0].inertia(0, 0), 0.02, 1e-15);
  // j2's frame sits at the tool frame's origin plus its own offset.
  EXPECT_NEAR(m.links[1].T_parent_joint.p.x(), 0.1, 1e-15);
  EXPECT_NEAR(m.links[1].T_parent_joint.p.z(), 0.2, 1e-15);
}

TEST(RobotModel, RejectsWhatItCannotUseNamingTheElement) {
  {
    UrdfFile f(link("base") + link("a") + link("b") + joint("slide", "prismatic", "base", "a") +
               joint("j1", "revolute", "a", "b"));
    const std::string e = errorOf(f.path());
    EXPECT_NE(e.find(f.path()), std::string::npos) << e;
    EXPECT_NE(e.find("joint 'slide' (prismatic) is on the chain from the root to 'b'"), std::string::npos) << e;
  }
  {
    UrdfFile f(link("base") + link("a") + link("b") + joint("j1", "revolute", "base", "a") +
               joint("j2", "revolute", "base", "b"));
    const std::string e = errorOf(f.path());
    EXPECT_NE(e.find("the moving chain has 2 leaves ('a', 'b'): name the chain's last link in robot.tip_link"),
              std::string::npos)
        << e;
    LoadOptions tip;
    tip.tip_link = "b";
    const RobotModel m = loadUrdf(f.path(), tip);  // a is folded into the base at j1 = 0
    ASSERT_EQ(m.n(), 1);
    EXPECT_EQ(m.links[0].link_name, "b");
    ASSERT_EQ(m.folded.size(), 1u);
    EXPECT_EQ(m.folded[0], "folded joint 'j1' (revolute, 'base' -> 'a') at 0 rad into link 'base'");
  }
  {
    UrdfFile f(link("base") +
               "<link name=\"a\"><collision><geometry><mesh filename=\"meshes/none.stl\"/>"
               "</geometry></collision></link>" +
               joint("j1", "revolute", "base", "a"));
    const std::string e = errorOf(f.path());
    EXPECT_NE(e.find("link 'a' mesh 'meshes/none.stl'"), std::string::npos) << e;
    EXPECT_NE(e.find("file not found"), std::string::npos) << e;
  }
  {
    UrdfFile f(link("base") +
               "<link name=\"a\"><collision><geometry><mesh filename=\"package://nopkg/m.stl\"/>"
               "</geometry></collision></link>" +
               joint("j1", "revolute", "base", "a"));
    EXPECT_NE(errorOf(f.path()).find("package 'nopkg'"), std::string::npos);
  }
  {
    UrdfFile f("<link name=\"base\"/><joint name=\"broken\"");
    EXPECT_NE(errorOf(f.path()).find(f.path() + ": urdfdom: "), std::string::npos) << errorOf(f.path());
  }
  EXPECT_NE(errorOf("/nonexistent/robot.urdf").find("/nonexistent/robot.urdf: file not found"), std::string::npos);
}

TEST(RobotModel, ResolvesPackageUrisThroughTheMap) {
  UrdfFile f(link("base") +
             "<link name=\"a\"><collision><geometry><mesh filename=\"package://mypkg/m.stl\"/>"
             "</geometry></collision></link>" +
             joint("j1", "revolute", "base", "a"));
  fs::create_directories(f.dir() / "share");
  std::ofstream(f.dir() / "share" / "m.stl") << "solid x\nendsolid x\n";
  const RobotModel m = loadUrdf(f.path(), {{"mypkg", (f.dir() / "share").string()}});
  ASSERT_EQ(m.links[0].meshes.size(), 1u);
  EXPECT_EQ(m.links[0].meshes[0].path, (f.dir() / "share" / "m.stl").string());
}

std::string errorOf(const std::string& path, const LoadOptions& options, bool surfaces = false) {
  try {
    const RobotModel m = loadUrdf(path, options);
    if (surfaces) LinkSurfaces s(m);
  } catch (const ModelError& e) {
    return e.what();
  }
  return "";
}

std::string geomLink(const std::string& name, const std::string& body) {
  return "<link name=\"" + name +
         "\"><inertial><mass value=\"1\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" "
         "izz=\"0.01\"/></inertial>" +
         body + "</link>\n";
}

TEST(RobotModel, PrimitivesBecomeSurfacesAndTheGeometrySwitchPicksTheElements) {
  UrdfFile f(link("base") +
             geomLink("a",
                      "<collision><origin xyz=\"0 0 0.1\"/><geometry><box size=\"0.1 0.2 0.3\"/></geometry></collision>"
                      "<collision><geometry><cylinder radius=\"0.05\" length=\"0.2\"/></geometry></collision>"
                      "<collision><geometry><sphere radius=\"0.04\"/></geometry></collision>"
                      "<visual><geometry><mesh filename=\"m.stl\" scale=\"0.5 0.5 0.5\"/></geometry></visual>") +
             geomLink("b", "<visual><geometry><box size=\"0.1 0.1 0.1\"/></geometry></visual>") +
             joint("j1", "revolute", "base", "a") + joint("j2", "revolute", "a", "b"));
  testing::writeBinaryStl((f.dir() / "m.stl").string(), testing::boxSoup(Vec3(0.2, 0.2, 0.2), Vec3::Zero()));
  LoadOptions options;
  options.strict = true;
  {
    const RobotModel m = loadUrdf(f.path(), options);
    ASSERT_EQ(m.links[0].meshes.size(), 3u);
    EXPECT_EQ(m.links[0].meshes[0].kind, GeometryKind::kBox);
    EXPECT_EQ(m.links[0].meshes[0].element, "collision 1");
    EXPECT_NEAR(m.links[0].meshes[0].T_L_M.p.z(), 0.1, 1e-15);
    EXPECT_EQ(m.links[0].meshes[1].kind, GeometryKind::kCylinder);
    EXPECT_EQ(m.links[0].meshes[2].kind, GeometryKind::kSphere);
    ASSERT_EQ(m.links[1].meshes.size(), 1u);  // no collision element: the visual one
    EXPECT_EQ(m.links[1].meshes[0].element, "visual 1");
    const LinkSurfaces s(m);
    EXPECT_EQ(s.numTriangles(0), 12 + 4 * kCircleSegments + 2 * kCircleSegments * (kSphereStacks - 1));
    EXPECT_TRUE(s.topology(0).closed());
    Vec3 lo, hi;
    ASSERT_TRUE(s.bounds(0, &lo, &hi));
    EXPECT_NEAR(hi.z(), 0.25, 1e-15);  // the box's top at 0.1 + 0.15
    EXPECT_NEAR(lo.z(), -0.1, 1e-15);  // the cylinder's bottom
    EXPECT_NEAR(s.totalArea(1), 0.06, 1e-15);
  }
  options.geometry = GeometryPreference::kVisual;
  const RobotModel v = loadUrdf(f.path(), options);
  ASSERT_EQ(v.links[0].meshes.size(), 1u);
  EXPECT_EQ(v.links[0].meshes[0].kind, GeometryKind::kMesh);
  EXPECT_EQ(v.links[0].meshes[0].element, "visual 1");
  const LinkSurfaces s(v);
  EXPECT_NEAR(s.totalArea(0), 6 * 0.01, 1e-8);  // 0.2 m box at scale 0.5 (float32 file)
}

TEST(RobotModel, AGripperIsFoldedAtItsFixedPositionsAndDummyLinksAreDropped) {
  const std::string box = "<collision><geometry><box size=\"0.02 0.02 0.02\"/></geometry></collision>";
  const std::string finger = "<limit lower=\"0\" upper=\"0.04\" effort=\"20\" velocity=\"0.2\"/>";
  auto prismatic = [&](const std::string& name, const std::string& child, const std::string& axis) {
    return "<joint name=\"" + name + "\" type=\"prismatic\"><parent link=\"hand\"/><child link=\"" + child +
           "\"/><origin xyz=\"0 0 0.05\"/><axis xyz=\"" + axis + "\"/>" + finger + "</joint>\n";
  };
  UrdfFile f(link("base") + geomLink("l1", box) + "<link name=\"l1_dummy\"/>" + geomLink("l2", box) +
             "<link name=\"hand\"><inertial><mass value=\"0.5\"/><inertia ixx=\"0.001\" ixy=\"0\" ixz=\"0\" "
             "iyy=\"0.001\" iyz=\"0\" izz=\"0.001\"/></inertial>" +
             box + "</link>" + geomLink("finger1", box) + geomLink("finger2", box) +
             joint("j1", "revolute", "base", "l1") + joint("j1_stiffness", "revolute", "l1", "l1_dummy") +
             joint("j2", "revolute", "l1", "l2") + joint("hand_joint", "fixed", "l2", "hand", "0 0 0.1") +
             prismatic("finger_joint1", "finger1", "0 1 0") + prismatic("finger_joint2", "finger2", "0 -1 0"));
  LoadOptions options;
  options.strict = true;
  options.fixed_positions = {{"finger_joint1", 0.04}};
  const RobotModel m = loadUrdf(f.path(), options);
  ASSERT_EQ(m.n(), 2);
  EXPECT_EQ(m.tip_link, "l2");  // the fingers are prismatic: the last revolute link is the tip
  ASSERT_EQ(m.dropped.size(), 1u);
  EXPECT_EQ(m.dropped[0],
            "dropped link 'l1_dummy' (joint 'j1_stiffness', revolute, from 'l1'): no mass and no geometry");
  ASSERT_EQ(m.folded.size(), 2u);
  EXPECT_EQ(m.folded[0], "folded joint 'finger_joint1' (prismatic, 'hand' -> 'finger1') at 0.04 m into link 'l2'");
  EXPECT_EQ(m.folded[1], "folded joint 'finger_joint2' (prismatic, 'hand' -> 'finger2') at 0 m into link 'l2'");
  const Link& l2 = m.links[1];
  EXPECT_NEAR(l2.mass, 1.0 + 0.5 + 1.0 + 1.0, 1e-15);
  ASSERT_EQ(l2.meshes.size(), 4u);
  EXPECT_EQ(l2.meshes[2].link, "finger1");
  EXPECT_NEAR(l2.meshes[2].T_L_M.p.y(), 0.04, 1e-15);  // opened 4 cm along +y
  EXPECT_NEAR(l2.meshes[2].T_L_M.p.z(), 0.15, 1e-15);  // hand at 0.1, finger origin 0.05 above it
  EXPECT_NEAR(l2.meshes[3].T_L_M.p.y(), 0.0, 1e-15);
  // com: l2's 1 kg at its origin, the hand's 0.5 kg at z 0.1, the fingers' 1 kg each at z 0.15.
  EXPECT_NEAR(l2.com.z(), (0.5 * 0.1 + 2 * 0.15) / 3.5, 1e-15);
  EXPECT_NEAR(l2.com.y(), 0.04 / 3.5, 1e-15);
  const LinkSurfaces s(m);
  EXPECT_EQ(s.numTriangles(1), 48);

  options.fixed_positions = {{"finger_joint1", 0.05}};
  EXPECT_NE(errorOf(f.path(), options)
                .find("fixed_positions: joint 'finger_joint1' at 0.05 is outside its <limit> [0, 0.04]"),
            std::string::npos)
      << errorOf(f.path(), options);
  options.fixed_positions = {{"j2", 0.1}};
  EXPECT_NE(
      errorOf(f.path(), options).find("fixed_positions names joint 'j2', which is not a joint folded off the chain"),
      std::string::npos)
      << errorOf(f.path(), options);
  options.fixed_positions = {};
  options.tip_link = "finger1";  // a prismatic joint on the chain
  EXPECT_NE(errorOf(f.path(), options).find("joint 'finger_joint1' (prismatic) is on the chain"), std::string::npos)
      << errorOf(f.path(), options);
}

TEST(RobotModel, NoSilentEmptyModel) {
  LoadOptions strict;
  strict.strict = true;
  {  // a moving link without geometry
    UrdfFile f(link("base") + link("a") + joint("j1", "revolute", "base", "a"));
    const std::string e = errorOf(f.path(), strict);
    EXPECT_NE(e.find(f.path() + ": link 'a' (moved by joint 'j1') has no collision or visual geometry"),
              std::string::npos)
        << e;
    EXPECT_NE(e.find("robot.no_surface"), std::string::npos) << e;
    strict.no_surface = {"a"};
    const RobotModel m = loadUrdf(f.path(), strict);
    EXPECT_TRUE(m.links[0].no_surface);
    strict.no_surface = {"nolink"};
    EXPECT_NE(errorOf(f.path(), strict).find("no_surface names 'nolink', which is not a moving link (moving links: a)"),
              std::string::npos)
        << errorOf(f.path(), strict);
    strict.no_surface.clear();
  }
  {  // zero inertia: refused when strict
    UrdfFile f(link("base") +
               "<link name=\"a\"><inertial><mass value=\"1\"/><inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" "
               "iyz=\"0\" izz=\"0\"/></inertial><collision><geometry><sphere radius=\"0.1\"/></geometry></collision>"
               "</link>" +
               joint("j1", "revolute", "base", "a"));
    EXPECT_EQ(errorOf(f.path(), LoadOptions{}), "");
    const std::string e = errorOf(f.path(), strict);
    EXPECT_NE(e.find("link 'a' (moved by joint 'j1'): <inertial> gives mass 1 kg"), std::string::npos) << e;
    EXPECT_NE(e.find("positive-definite"), std::string::npos) << e;
  }
  {  // what an unexpanded xacro leaves: urdfdom's error is fatal, naming link and element
    UrdfFile f(link("base") +
               "<link name=\"lwr_1_link\"><inertial><mass value=\"${m}\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" "
               "iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial></link>" +
               joint("j1", "revolute", "base", "lwr_1_link"));
    const std::string e = errorOf(f.path(), LoadOptions{});
    EXPECT_NE(e.find(f.path() + ": urdfdom: "), std::string::npos) << e;
    EXPECT_NE(e.find("lwr_1_link"), std::string::npos) << e;
    EXPECT_NE(e.find("nertial"), std::string::npos) << e;
  }
  {  // negative mesh scale: file, link and element
    UrdfFile f(
        link("base") +
        geomLink("a", "<collision><geometry><mesh filename=\"m.stl\" scale=\"1 -1 1\"/></geometry></collision>") +
        joint("j1", "revolute", "base", "a"));
    testing::writeBinaryStl((f.dir() / "m.stl").string(), testing::boxSoup(Vec3::Constant(0.1), Vec3::Zero()));
    const std::string e = errorOf(f.path(), LoadOptions{});
    EXPECT_NE(e.find(f.path() + ": link 'a' collision 1 mesh 'm.stl': scale \"1 -1 1\""), std::string::npos) << e;
  }
  {  // an absurd vertex (3e38 m): file, link, element and the vertex
    UrdfFile f(link("base") + geomLink("a", "<visual><geometry><mesh filename=\"m.obj\"/></geometry></visual>") +
               joint("j1", "revolute", "base", "a"));
    testing::SoupMesh bad = testing::boxSoup(Vec3::Constant(0.1), Vec3::Zero());
    bad.v[3] = Vec3(3e38, 0, 0);
    testing::writeObj((f.dir() / "m.obj").string(), bad);
    const std::string e = errorOf(f.path(), LoadOptions{}, true);
    EXPECT_NE(e.find(f.path() + ": link 'a' visual 1 (mesh '" + (f.dir() / "m.obj").string() + "'): vertex "),
              std::string::npos)
        << e;
    EXPECT_NE(e.find("is at (3e+38"), std::string::npos) << e;
  }
  {  // an open mesh is loaded and its open edges are counted
    UrdfFile f(link("base") + geomLink("a", "<collision><geometry><mesh filename=\"m.ply\"/></geometry></collision>") +
               joint("j1", "revolute", "base", "a"));
    testing::SoupMesh open = testing::boxSoup(Vec3::Constant(0.1), Vec3::Zero());
    open.f.resize(10);  // the last face (two triangles) removed
    testing::writePly((f.dir() / "m.ply").string(), open);
    const LinkSurfaces s(loadUrdf(f.path(), strict));
    EXPECT_EQ(s.numTriangles(0), 10);
    EXPECT_EQ(s.topology(0).boundary_edges, 4);
    EXPECT_EQ(s.topology(0).non_manifold_edges, 0);
  }
}

}  // namespace
}  // namespace contact
