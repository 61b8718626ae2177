// Robot profiles: parsing with file:line:column errors, joint angles from marker geometry,
// calibration, and the two shipped profiles.
#include <gtest/gtest.h>

#include <cmath>

#include "base/error.hpp"
#include "core/retarget.hpp"

using namespace mimic;

namespace {
const char* kMinimal = R"(robot: test
controller: maestro
channels: 6
units: {min: 4000, max: 8000}
joints:
  - name: elbow
    channel: 2
    angle: {at: b, from: a, to: c}
    zero: 180
    calibration: {scale: 40, offset: 6000, direction: -1}
    limits: {min: -45, max: 0, velocity: 90, acceleration: 300}
    home: 0
  - name: arm
    channel: 3
    bone: {from: a, to: b, reference: down}
    calibration: {scale: 40, offset: 6000}
    limits: {min: -45, max: 45, velocity: 90, acceleration: 300}
)";

std::string parse_error(const std::string& text) {
  try {
    RobotProfile::parse(text, "bad.yaml");
  } catch (const ParseError& e) {
    return e.what();
  }
  return "no error";
}
}  // namespace

TEST(RobotProfile, ParsesJointsCalibrationAndLimits) {
  const RobotProfile p = RobotProfile::parse(kMinimal, "min.yaml");
  EXPECT_EQ(p.name, "test");
  EXPECT_EQ(p.controller, "maestro");
  EXPECT_EQ(p.channels, 6);
  ASSERT_EQ(p.joints.size(), 2u);
  EXPECT_EQ(p.joints[0].geometry.kind, JointGeometry::Kind::Angle);
  EXPECT_EQ(p.joints[0].channel, 2);
  EXPECT_EQ(p.joints[0].calibration.direction, -1);
  EXPECT_EQ(p.joints[1].geometry.kind, JointGeometry::Kind::Bone);
  EXPECT_EQ(p.joints[1].limits.home, 0);
  EXPECT_EQ(p.to_units(0, -10), 6400);  // 6000 - 40 * (-10)
  EXPECT_EQ(p.to_units(1, 10), 6400);
  EXPECT_EQ(p.to_units(1, 1000), 8000);  // clamped into the unit range
  EXPECT_NEAR(p.to_degrees(1, 6400), 10, 1e-12);
}

TEST(RobotProfile, ErrorsNameFileLineAndColumn) {
  std::string t = kMinimal;
  EXPECT_EQ(parse_error(t + "extra: 1\n"),
            "bad.yaml:18:1: unknown key 'extra' in the profile (expected one of: robot, "
            "controller, channels, units, safety, joints)");
  std::string u = t;
  u.replace(u.find("channel: 3"), 10, "channel: 2");
  EXPECT_EQ(parse_error(u), "bad.yaml:14:14: joint 'arm' uses channel 2 already taken");
  u = t;
  u.replace(u.find("velocity: 90, acc"), 12, "velocity: x,");
  EXPECT_NE(parse_error(u).find("bad.yaml:11:"), std::string::npos) << parse_error(u);
  u = t;
  u.replace(u.find("max: 0,"), 7, "max: 90,");  // 6000 - 40*90 = 2400 < 4000
  EXPECT_NE(parse_error(u).find("outside the unit range"), std::string::npos) << parse_error(u);
  EXPECT_NE(parse_error("robot: [1, 2\n").find("bad.yaml:"), std::string::npos);
  u = t;
  u.replace(u.find("maestro"), 7, "servotron");
  EXPECT_EQ(parse_error(u).substr(0, 27), "bad.yaml:2:13: unknown cont");
  u = t;
  u.replace(u.find("reference: down"), 15, "reference: sky");
  EXPECT_NE(parse_error(u).find("reference must be"), std::string::npos);
}

// Issue 17: the timing fields had no upper bound (max_step_interval: 1e300 switched the gap
// protection off). Each is now refused past its bound, naming file, line and column.
TEST(RobotProfile, TimingFieldsHaveUpperBounds) {
  const std::string t = kMinimal;
  auto with_safety = [&](const std::string& s) {
    std::string u = t;
    u.insert(u.find("joints:"), "safety: {" + s + "}\n");
    return u;
  };
  EXPECT_EQ(parse_error(with_safety("max_step_interval: 1e300")),
            "bad.yaml:5:29: safety.max_step_interval 1e+300 is outside (0, 0.1] s");
  EXPECT_EQ(parse_error(with_safety("max_step_interval: 0.5")),
            "bad.yaml:5:29: safety.max_step_interval 0.5 is outside (0, 0.1] s");
  EXPECT_EQ(parse_error(with_safety("home_velocity: 1e9")),
            "bad.yaml:5:25: safety.home_velocity 1e+09 is outside (0, 1000] degrees/s");
  EXPECT_EQ(parse_error(with_safety("max_time_jump: 3600")),
            "bad.yaml:5:25: safety.max_time_jump 3600 is outside (0, 10] s");
  EXPECT_EQ(parse_error(with_safety("jump_threshold: 1000")),
            "bad.yaml:5:26: safety.jump_threshold 1000 is outside (0, 360] degrees");
  EXPECT_EQ(parse_error(with_safety("jump_confirm: 1000")),
            "bad.yaml:5:24: safety.jump_confirm must be 1..100");
  EXPECT_EQ(parse_error(with_safety("max_step_interval: 0.1, max_time_jump: 0.05")),
            "bad.yaml:5:9: safety.max_time_jump must be at least max_step_interval");
  EXPECT_EQ(RobotProfile::parse(with_safety("max_step_interval: 0.1, max_time_jump: 2"), "ok.yaml")
                .safety.max_time_jump,
            2.0);
  std::string u = t;
  u.replace(u.find("velocity: 90, acc"), 12, "velocity: 1e300");
  // "    limits: {min: -45, max: 0, velocity: 1e300, ...": the value is at column 42.
  EXPECT_EQ(parse_error(u), "bad.yaml:11:42: joint 'elbow' velocity 1e+300 is over 1000 degrees/s");
  u = t;
  u.replace(u.find("acceleration: 300}"), 17, "acceleration: 1e7");
  EXPECT_EQ(parse_error(u),
            "bad.yaml:11:60: joint 'elbow' acceleration 1e+07 is over 100000 degrees/s^2");
}

TEST(Retargeter, AnglesFromMarkerGeometry) {
  const RobotProfile p = RobotProfile::parse(kMinimal, "min.yaml");
  const Layout layout({"a", "b", "c"}, 2);
  const Retargeter r(p, layout);
  Frame f(3);
  // a above b, c to the right of b: a right angle at b (elbow = 90 - 180 = -90).
  f.markers[0] = Marker::at(10, 0);
  f.markers[1] = Marker::at(10, 10);
  f.markers[2] = Marker::at(20, 10);
  auto a = r.angles(f);
  EXPECT_NEAR(a[0], -90, 1e-9);
  // Bone a->b points down: 0 from the reference "down".
  EXPECT_NEAR(a[1], 0, 1e-9);
  // b moves right of a at 45 degrees: x right, y down, clockwise on screen is negative of
  // the maths convention -> from down towards +x is -45.
  f.markers[1] = Marker::at(20, 10);
  a = r.angles(f);
  EXPECT_NEAR(a[1], -45, 1e-9);
  // A missing marker gives NaN for every joint that needs it.
  f.markers[2] = Marker{};
  a = r.angles(f);
  EXPECT_TRUE(std::isnan(a[0]));
  EXPECT_FALSE(std::isnan(a[1]));
  // A zero-length bone too.
  f.markers[1] = f.markers[0];
  EXPECT_TRUE(std::isnan(r.angles(f)[1]));
}

TEST(Retargeter, NamesTheMissingMarker) {
  const RobotProfile p = RobotProfile::parse(kMinimal, "min.yaml");
  try {
    Retargeter r(p, Layout({"a", "b"}, 2));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("needs marker 'c'"), std::string::npos) << e.what();
  }
}

TEST(RobotProfile, ShippedProfilesLoadAgainstTheHumanoid) {
  const Layout humanoid(humanoid_marker_names(), 2);
  for (const char* name : {"khr1-rcb1.yaml", "maestro18-humanoid.yaml"}) {
    const RobotProfile p =
        RobotProfile::load(std::string(MIMIC_SOURCE_DIR) + "/pipelines/profiles/" + name);
    EXPECT_GE(p.joints.size(), 10u) << name;
    Retargeter r(p, humanoid);
    // A standing pose: every joint near its home.
    Frame f(humanoid.size());
    const double pose[11][2] = {{50, 10}, {50, 20}, {40, 35}, {40, 50}, {60, 35}, {60, 50},
                                {50, 50}, {45, 70}, {45, 90}, {55, 70}, {55, 90}};
    for (int k = 0; k < 11; ++k) f.markers[k] = Marker::at(pose[k][0], pose[k][1]);
    const auto a = r.angles(f);
    for (std::size_t j = 0; j < a.size(); ++j) {
      ASSERT_TRUE(std::isfinite(a[j])) << name << " " << p.joints[j].name;
      EXPECT_LT(std::abs(a[j]), 40) << name << " " << p.joints[j].name;
    }
  }
  EXPECT_EQ(RobotProfile::load(std::string(MIMIC_SOURCE_DIR) + "/pipelines/profiles/khr1-rcb1.yaml")
                .controller,
            "rcb1");
}
