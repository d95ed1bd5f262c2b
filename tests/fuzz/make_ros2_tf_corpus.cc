// Writes the seed files of tests/fuzz/corpus/ros2_tf/ (a kind byte, then a CDR-serialized
// sample, as fuzz_ros2_tf.cc reads them): a robot's rt/tf message (map -> odom ->
// base_link), its rt/tf_static mounts, and a nav_msgs/Odometry. Not part of the build;
// link against a build tree's libraries, e.g.:
//   g++ -std=c++20 -I. -Ibuild/idl/gen tests/fuzz/make_ros2_tf_corpus.cc \
//     build/idl/libtessera_idl.a -lfastrtps -lfastcdr -o /tmp/make_ros2_tf_corpus
//   /tmp/make_ros2_tf_corpus tests/fuzz/corpus/ros2_tf
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "Ros2OdometryPubSubTypes.h"
#include "Ros2TfPubSubTypes.h"
#include "tests/fuzz/CorpusCdr.h"

namespace {

template <class Type, class Msg>
bool Write(const std::string& path, uint8_t kind, Msg& m) {
  return tessera::fuzz::WriteCdr<Type>(path, m, std::string(1, static_cast<char>(kind)));
}

geometry_msgs::msg::dds_::TransformStamped_ T(const std::string& parent, const std::string& child, double x,
                                              double yaw, double pitch = 0.0) {
  geometry_msgs::msg::dds_::TransformStamped_ t;
  t.header().stamp().sec(1'700'000'000);
  t.header().stamp().nanosec(100'000'000);
  t.header().frame_id(parent);
  t.child_frame_id(child);
  t.transform().translation().x(x);
  t.transform().translation().z(0.3);
  // yaw about z, then pitch about y (z-y-x Euler, roll 0).
  const double cy = std::cos(yaw / 2), sy = std::sin(yaw / 2), cp = std::cos(pitch / 2), sp = std::sin(pitch / 2);
  t.transform().rotation().w(cy * cp);
  t.transform().rotation().x(-sy * sp);
  t.transform().rotation().y(cy * sp);
  t.transform().rotation().z(sy * cp);
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  using TfType = tf2_msgs::msg::dds_::TFMessage_PubSubType;
  tf2_msgs::msg::dds_::TFMessage_ robot;
  robot.transforms().push_back(T("map", "odom", 1.0, 0.2));
  robot.transforms().push_back(T("odom", "base_link", 2.5, -0.4));
  tf2_msgs::msg::dds_::TFMessage_ mounts;
  mounts.transforms().push_back(T("base_link", "laser", 0.2, 0.0));
  mounts.transforms().push_back(T("base_link", "camera_depth_frame", 0.1, 0.0, 0.05));
  mounts.transforms().push_back(T("/base_link", "/imu", 0.0, 3.0));
  nav_msgs::msg::dds_::Odometry_ odom;
  odom.header().stamp().sec(1'700'000'000);
  odom.header().frame_id("odom");
  odom.child_frame_id("base_footprint");
  odom.pose().pose().position().x(4.0);
  odom.pose().pose().orientation().w(1.0);
  odom.pose().covariance()[0] = 0.01;
  const bool ok = Write<TfType>(dir + "/robot_tf", 0, robot) && Write<TfType>(dir + "/static_mounts", 1, mounts) &&
                  Write<nav_msgs::msg::dds_::Odometry_PubSubType>(dir + "/odometry", 2, odom);
  return ok ? 0 : 1;
}
