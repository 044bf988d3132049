// URDF loader: folding of fixed joints and the errors a user sees.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "contact/robot_model.hpp"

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
    UrdfFile f(link("base") + link("a") + joint("slide", "prismatic", "base", "a"));
    const std::string e = errorOf(f.path());
    EXPECT_NE(e.find(f.path()), std::string::npos) << e;
    EXPECT_NE(e.find("'slide'"), std::string::npos) << e;
  }
  {
    UrdfFile f(link("base") + link("a") + link("b") + joint("j1", "revolute", "base", "a") +
               joint("j2", "revolute", "base", "b"));
    const std::string e = errorOf(f.path());
    EXPECT_NE(e.find("branches"), std::string::npos) << e;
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
    EXPECT_NE(errorOf(f.path()).find("not a valid URDF"), std::string::npos);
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

}  // namespace
}  // namespace contact
