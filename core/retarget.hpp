// Retargeting from markers to joints: a robot profile (YAML) defines each joint from marker
// geometry, its servo channel, its calibration (angle -> servo units) and its limits. Pure: the
// servos themselves are in hw/. Format: docs/robots.md, "Robot profiles".
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "core/markers.hpp"
#include "core/servo_safety.hpp"

namespace mimic {

struct JointGeometry {
  enum class Kind {
    Angle,  // the angle at marker `at` between the bones at->from and at->to, 0..180 degrees
    Bone,   // the image-plane angle of the bone from->to, from a reference direction, -180..180
  };
  Kind kind = Kind::Angle;
  std::string at, from, to;  // marker names (`at` unused for Bone)
  // Bone: the reference direction in image coordinates (x right, y down); angles grow clockwise
  // on screen. One of down, up, right, left.
  std::string reference = "down";
  double zero = 0.0;  // degrees subtracted from the measured angle: joint angle = measured - zero
};

struct Calibration {
  double scale = 1.0;   // servo units per degree (> 0)
  double offset = 0.0;  // servo units at joint angle 0
  int direction = 1;    // +1 or -1
};

struct JointProfile {
  std::string name;
  JointGeometry geometry;
  int channel = 0;
  Calibration calibration;
  JointLimits limits;  // degrees, degrees/s, degrees/s^2; home in degrees
  int line = 0;        // where it was defined (1-based), for messages
};

struct RobotProfile {
  std::string file;        // where it was read from ("" for text)
  std::string name;        // robot name
  std::string controller;  // maestro | maestro-serial | rcb1 | rcb4 | ics | dynamixel | log
  int channels = 0;        // channels of the controller
  double unit_min = 0, unit_max = 0;  // the device's own range, a guard after calibration
  SafetyOptions safety;
  std::vector<JointProfile> joints;

  // Throws mimic::ParseError "file:line:column: message" on bad YAML, unknown keys, missing or
  // ill-typed fields, channels out of range or used twice, limits that do not fit the unit range.
  static RobotProfile parse(const std::string& text, const std::string& file = "<profile>");
  static RobotProfile load(const std::string& path);

  std::vector<JointLimits> limits() const;
  // Degrees -> servo units (rounded, clamped into [unit_min, unit_max]) and back.
  int to_units(std::size_t joint, double degrees) const;
  double to_degrees(std::size_t joint, double units) const;
};

// Measures the joint angles of a profile in frames of a given layout.
class Retargeter {
 public:
  // Throws mimic::Error naming the joint and the marker the layout lacks.
  Retargeter(const RobotProfile& profile, const Layout& layout);
  // One angle per joint in degrees (measured - zero), NaN where a marker is missing, not finite
  // or a bone has no length.
  std::vector<double> angles(const Frame& frame) const;

 private:
  struct Resolved {
    JointGeometry::Kind kind;
    std::size_t at = 0, from = 0, to = 0;
    double ref_x = 0, ref_y = 1;
    double zero = 0;
  };
  std::vector<Resolved> joints_;
};

// The marker names of the built-in humanoid (core/humanoid.hpp on branch `stream` uses the same):
// the paper's 11 markers.
const std::vector<std::string>& humanoid_marker_names();

}  // namespace mimic
