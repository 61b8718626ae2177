#include "core/retarget.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "base/error.hpp"
#include "base/numbers.hpp"
#include "base/read_file.hpp"
#include "core/marker_csv.hpp"  // printable_excerpt
#include "core/yaml_file.hpp"

namespace mimic {

namespace {
constexpr FileKind kRobotProfileFileKind{"a robot profile", 1u << 20};
}  // namespace

namespace {

constexpr double kPi = 3.14159265358979323846;

[[noreturn]] void fail(const std::string& file, const YAML::Node& n, const std::string& msg) {
  const YAML::Mark m = n.Mark();
  if (m.is_null()) throw ParseError(file, 0, 0, msg);
  throw ParseError(file, std::size_t(m.line + 1), std::size_t(m.column + 1), msg);
}

void only_keys(const std::string& file, const YAML::Node& map, const std::string& what,
               std::initializer_list<const char*> keys) {
  if (!map.IsMap()) fail(file, map, what + " must be a mapping");
  for (const auto& kv : map) {
    // A list or mapping as a key ({[a]: 1}) is valid YAML but no name (see marker_profile.cpp).
    if (!kv.first.IsScalar())
      fail(file, kv.first, "a key in " + what + " must be a name, not a list or a mapping");
    const std::string k = kv.first.as<std::string>();
    if (std::none_of(keys.begin(), keys.end(), [&](const char* x) { return k == x; })) {
      std::string list;
      for (const char* x : keys) list += (list.empty() ? "" : ", ") + std::string(x);
      fail(file, kv.first,
           "unknown key '" + printable_excerpt(k) + "' in " + what + " (expected one of: " + list +
               ")");
    }
  }
}

YAML::Node need(const std::string& file, const YAML::Node& map, const char* key,
                const std::string& what) {
  YAML::Node n = map[key];
  if (!n) fail(file, map, what + " has no '" + key + "'");
  return n;
}

double number(const std::string& file, const YAML::Node& n, const std::string& what) {
  const std::optional<double> v = yaml_number(n);
  if (!v || !std::isfinite(*v))
    fail(file, n, what + " must be a finite number, found " + yaml_found(n));
  return *v;
}

std::string fmt(double v) { return general_text(v); }

int integer(const std::string& file, const YAML::Node& n, const std::string& what) {
  const double v = number(file, n, what);
  if (v != std::floor(v) || std::abs(v) > 1e9) fail(file, n, what + " must be an integer");
  return int(v);
}

std::string text(const std::string& file, const YAML::Node& n, const std::string& what) {
  if (!n.IsScalar()) fail(file, n, what + " must be a string");
  return n.Scalar();
}

double opt_number(const std::string& file, const YAML::Node& map, const char* key, double def,
                  const std::string& what) {
  const YAML::Node n = map[key];
  return n ? number(file, n, what + "." + key) : def;
}

struct DeviceRange {
  const char* name;
  int channels;
  double min, max;
};
// The controllers a profile may name, with their channel count and unit range.
constexpr DeviceRange kDevices[] = {
    {"maestro", 24, 0, 16383},  // quarter-microseconds (the channel count is the model's)
    {"maestro-serial", 24, 0, 16383}, {"rcb1", 24, 0, 180},  // degrees, two boards
    {"rcb4", 35, 3500, 11500},    // servo units, 7500 centre; channel = ICS number 0..34
    {"ics", 32, 3500, 11500},     // ICS ids 0..31
    {"dynamixel", 253, 0, 4095},  // ids 0..252, 4096 per turn
    {"log", 256, -1e9, 1e9},
};

}  // namespace

const std::vector<std::string>& humanoid_marker_names() {
  static const std::vector<std::string> n{"head",    "neck",   "r_elbow", "r_hand",
                                          "l_elbow", "l_hand", "waist",   "r_knee",
                                          "r_foot",  "l_knee", "l_foot"};
  return n;
}

RobotProfile RobotProfile::parse(const std::string& text_in, const std::string& file) {
  // Duplicate keys are refused: a permissive `limits:` line above the strict one must not win.
  const YAML::Node root = load_yaml(text_in, file);
  if (!root || !root.IsMap()) throw ParseError(file, 1, 1, "a robot profile must be a mapping");
  only_keys(file, root, "the profile",
            {"robot", "controller", "channels", "units", "safety", "joints"});
  RobotProfile p;
  p.file = file;
  p.name = text(file, need(file, root, "robot", "the profile"), "robot");
  const YAML::Node cn = need(file, root, "controller", "the profile");
  p.controller = text(file, cn, "controller");
  const DeviceRange* dev = nullptr;
  for (const DeviceRange& d : kDevices)
    if (p.controller == d.name) dev = &d;
  if (!dev)
    fail(file, cn,
         "unknown controller '" + p.controller +
             "' (expected maestro, maestro-serial, rcb1, rcb4, ics, dynamixel or log)");
  p.channels = dev->channels;
  if (const YAML::Node ch = root["channels"]) {
    p.channels = integer(file, ch, "channels");
    if (p.channels < 1 || p.channels > dev->channels)
      fail(file, ch, "channels must be 1.." + std::to_string(dev->channels) + " for " + dev->name);
  }
  p.unit_min = dev->min;
  p.unit_max = dev->max;
  if (const YAML::Node u = root["units"]) {
    only_keys(file, u, "units", {"min", "max"});
    p.unit_min = opt_number(file, u, "min", p.unit_min, "units");
    p.unit_max = opt_number(file, u, "max", p.unit_max, "units");
    if (p.unit_min < dev->min || p.unit_max > dev->max || p.unit_min >= p.unit_max)
      fail(file, u,
           "units must satisfy " + std::to_string(int(dev->min)) +
               " <= min < max <= " + std::to_string(int(dev->max)) + " for " + dev->name);
  }
  if (const YAML::Node s = root["safety"]) {
    only_keys(
        file, s, "safety",
        {"max_step_interval", "jump_threshold", "jump_confirm", "home_velocity", "max_time_jump"});
    // Each timing field within its bounds (core/servo_safety.hpp): a value past them would
    // switch a protection off (a 1e300 s step interval lets one command cover any gap).
    auto bounded = [&](const char* key, double def, double lo_excl, double hi, const char* unit) {
      const YAML::Node n = s[key];
      if (!n) return def;
      const double v = number(file, n, std::string("safety.") + key);
      if (!(v > lo_excl) || !(v <= hi))
        fail(file, n,
             std::string("safety.") + key + " " + fmt(v) + " is outside (" + fmt(lo_excl) + ", " +
                 fmt(hi) + "] " + unit);
      return v;
    };
    p.safety.max_step_dt =
        bounded("max_step_interval", p.safety.max_step_dt, 0, kMaxStepDtLimit, "s");
    p.safety.jump_threshold = bounded("jump_threshold", p.safety.jump_threshold, 0, 360, "degrees");
    p.safety.home_velocity =
        bounded("home_velocity", p.safety.home_velocity, 0, kMaxVelocityLimit, "degrees/s");
    p.safety.max_time_jump =
        bounded("max_time_jump", p.safety.max_time_jump, 0, kMaxTimeJumpLimit, "s");
    if (const YAML::Node jc = s["jump_confirm"]) {
      p.safety.jump_confirm = integer(file, jc, "jump_confirm");
      if (p.safety.jump_confirm < 1 || p.safety.jump_confirm > kMaxJumpConfirm)
        fail(file, jc, "safety.jump_confirm must be 1.." + std::to_string(kMaxJumpConfirm));
    }
    if (p.safety.max_time_jump < p.safety.max_step_dt)
      fail(file, s, "safety.max_time_jump must be at least max_step_interval");
  }
  const YAML::Node js = need(file, root, "joints", "the profile");
  if (!js.IsSequence() || js.size() == 0) fail(file, js, "joints must be a non-empty list");
  std::set<int> used_channels;
  std::set<std::string> used_names;
  for (const YAML::Node& j : js) {
    JointProfile jp;
    jp.line = j.Mark().line + 1;
    only_keys(file, j, "a joint",
              {"name", "channel", "angle", "bone", "zero", "calibration", "limits", "home"});
    jp.name = text(file, need(file, j, "name", "a joint"), "name");
    const std::string w = "joint '" + jp.name + "'";
    if (!used_names.insert(jp.name).second) fail(file, j["name"], w + " is defined twice");
    const YAML::Node chn = need(file, j, "channel", w);
    jp.channel = integer(file, chn, w + " channel");
    if (jp.channel < 0 || jp.channel >= p.channels)
      fail(file, chn,
           w + " channel " + std::to_string(jp.channel) + " outside 0.." +
               std::to_string(p.channels - 1));
    if (!used_channels.insert(jp.channel).second)
      fail(file, chn, w + " uses channel " + std::to_string(jp.channel) + " already taken");
    const YAML::Node an = j["angle"], bn = j["bone"];
    if (bool(an) == bool(bn)) fail(file, j, w + " needs exactly one of 'angle' or 'bone'");
    if (an) {
      only_keys(file, an, w + " angle", {"at", "from", "to"});
      jp.geometry.kind = JointGeometry::Kind::Angle;
      jp.geometry.at = text(file, need(file, an, "at", w + " angle"), "at");
      jp.geometry.from = text(file, need(file, an, "from", w + " angle"), "from");
      jp.geometry.to = text(file, need(file, an, "to", w + " angle"), "to");
    } else {
      only_keys(file, bn, w + " bone", {"from", "to", "reference"});
      jp.geometry.kind = JointGeometry::Kind::Bone;
      jp.geometry.from = text(file, need(file, bn, "from", w + " bone"), "from");
      jp.geometry.to = text(file, need(file, bn, "to", w + " bone"), "to");
      if (const YAML::Node r = bn["reference"]) {
        jp.geometry.reference = text(file, r, "reference");
        const std::string& ref = jp.geometry.reference;
        if (ref != "down" && ref != "up" && ref != "left" && ref != "right")
          fail(file, r, w + " reference must be down, up, left or right, not '" + ref + "'");
      }
    }
    if (const YAML::Node z = j["zero"]) jp.geometry.zero = number(file, z, w + " zero");
    const YAML::Node cal = need(file, j, "calibration", w);
    only_keys(file, cal, w + " calibration", {"scale", "offset", "direction"});
    jp.calibration.scale = number(file, need(file, cal, "scale", w + " calibration"), "scale");
    jp.calibration.offset = number(file, need(file, cal, "offset", w + " calibration"), "offset");
    if (const YAML::Node d = cal["direction"]) {
      jp.calibration.direction = integer(file, d, w + " direction");
      if (jp.calibration.direction != 1 && jp.calibration.direction != -1)
        fail(file, d, w + " direction must be 1 or -1");
    }
    if (!(jp.calibration.scale > 0)) fail(file, cal["scale"], w + " scale must be positive");
    const YAML::Node lim = need(file, j, "limits", w);
    only_keys(file, lim, w + " limits", {"min", "max", "velocity", "acceleration"});
    jp.limits.min = number(file, need(file, lim, "min", w + " limits"), "min");
    jp.limits.max = number(file, need(file, lim, "max", w + " limits"), "max");
    jp.limits.max_velocity = number(file, need(file, lim, "velocity", w + " limits"), "velocity");
    jp.limits.max_acceleration =
        number(file, need(file, lim, "acceleration", w + " limits"), "acceleration");
    if (jp.limits.min >= jp.limits.max) fail(file, lim, w + " limits need min < max");
    if (!(jp.limits.max_velocity > 0))
      fail(file, lim["velocity"], w + " velocity must be positive");
    if (!(jp.limits.max_acceleration > 0))
      fail(file, lim["acceleration"], w + " acceleration must be positive");
    if (jp.limits.max_velocity > kMaxVelocityLimit)
      fail(file, lim["velocity"],
           w + " velocity " + fmt(jp.limits.max_velocity) + " is over " + fmt(kMaxVelocityLimit) +
               " degrees/s");
    if (jp.limits.max_acceleration > kMaxAccelerationLimit)
      fail(file, lim["acceleration"],
           w + " acceleration " + fmt(jp.limits.max_acceleration) + " is over " +
               fmt(kMaxAccelerationLimit) + " degrees/s^2");
    const YAML::Node hn = j["home"];
    jp.limits.home =
        hn ? number(file, hn, w + " home") : std::clamp(0.0, jp.limits.min, jp.limits.max);
    if (jp.limits.home < jp.limits.min || jp.limits.home > jp.limits.max)
      fail(file, hn, w + " home is outside its limits");
    // The position limits, once calibrated, must fit the device's units.
    for (double deg : {jp.limits.min, jp.limits.max}) {
      const double u =
          jp.calibration.offset + jp.calibration.direction * jp.calibration.scale * deg;
      if (u < p.unit_min - 1e-9 || u > p.unit_max + 1e-9)
        fail(file, lim,
             w + " limit " + fmt(deg) + " degrees gives " + fmt(u) +
                 " units, outside the unit range " + fmt(p.unit_min) + ".." + fmt(p.unit_max));
    }
    p.joints.push_back(std::move(jp));
  }
  return p;
}

RobotProfile RobotProfile::load(const std::string& path) {
  return parse(read_file(path, kRobotProfileFileKind), path);
}

std::vector<JointLimits> RobotProfile::limits() const {
  std::vector<JointLimits> l;
  for (const JointProfile& j : joints) l.push_back(j.limits);
  return l;
}

int RobotProfile::to_units(std::size_t joint, double degrees) const {
  const Calibration& c = joints.at(joint).calibration;
  double u = c.offset + c.direction * c.scale * degrees;
  if (!std::isfinite(u)) u = c.offset + c.direction * c.scale * joints[joint].limits.home;
  return int(std::lround(std::clamp(u, unit_min, unit_max)));
}

double RobotProfile::to_degrees(std::size_t joint, double units) const {
  const Calibration& c = joints.at(joint).calibration;
  return (units - c.offset) / (c.direction * c.scale);
}

Retargeter::Retargeter(const RobotProfile& profile, const Layout& layout) {
  auto find = [&](const JointProfile& j, const std::string& name) {
    const auto i = layout.index_of(name);
    if (!i)
      throw Error("robot profile " + profile.file + ": joint '" + j.name + "' needs marker '" +
                  name + "', which the stream's layout (" + layout.names_string() + ") lacks");
    return *i;
  };
  for (const JointProfile& j : profile.joints) {
    Resolved r;
    r.kind = j.geometry.kind;
    r.from = find(j, j.geometry.from);
    r.to = find(j, j.geometry.to);
    if (r.kind == JointGeometry::Kind::Angle) r.at = find(j, j.geometry.at);
    const std::string& ref = j.geometry.reference;
    r.ref_x = ref == "right" ? 1 : ref == "left" ? -1 : 0;
    r.ref_y = ref == "down" ? 1 : ref == "up" ? -1 : 0;
    r.zero = j.geometry.zero;
    joints_.push_back(r);
  }
}

std::vector<double> Retargeter::angles(const Frame& frame) const {
  std::vector<double> out(joints_.size(), kNaN);
  auto ok = [&](std::size_t i) {
    return i < frame.markers.size() && frame.markers[i].visible &&
           std::isfinite(frame.markers[i].p[0]) && std::isfinite(frame.markers[i].p[1]);
  };
  for (std::size_t k = 0; k < joints_.size(); ++k) {
    const Resolved& r = joints_[k];
    if (!ok(r.from) || !ok(r.to)) continue;
    const auto& f = frame.markers[r.from].p;
    const auto& t = frame.markers[r.to].p;
    double deg = kNaN;
    if (r.kind == JointGeometry::Kind::Bone) {
      const double vx = t[0] - f[0], vy = t[1] - f[1];
      if (std::hypot(vx, vy) < 1e-9) continue;
      // Signed angle from the reference to the bone; x right, y down: positive is clockwise.
      const double cross = r.ref_x * vy - r.ref_y * vx, dot = r.ref_x * vx + r.ref_y * vy;
      deg = std::atan2(cross, dot) * 180.0 / kPi;
    } else {
      if (!ok(r.at)) continue;
      const auto& a = frame.markers[r.at].p;
      const double ux = f[0] - a[0], uy = f[1] - a[1], wx = t[0] - a[0], wy = t[1] - a[1];
      if (std::hypot(ux, uy) < 1e-9 || std::hypot(wx, wy) < 1e-9) continue;
      deg = std::atan2(std::abs(ux * wy - uy * wx), ux * wx + uy * wy) * 180.0 / kPi;
    }
    deg -= r.zero;
    if (r.kind == JointGeometry::Kind::Bone) deg = std::remainder(deg, 360.0);  // -180..180
    if (std::isfinite(deg)) out[k] = deg;
  }
  return out;
}

}  // namespace mimic
