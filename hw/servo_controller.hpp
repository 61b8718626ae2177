// Servo controllers behind one interface: the Maestro over native USB or its virtual COM port,
// Kondo RCB-1 / RCB-4 / ICS and Robotis Dynamixel 2.0 behind an FTDI chip, and the `log`
// backend (a CSV of every command: the dry run). Targets are in each device's own units (see
// docs/robots.md); the safety limiting happens before, in core/servo_safety.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hw/bytes.hpp"
#include "hw/usb.hpp"

namespace mimic::hw {

struct ServoTarget {
  int channel = 0;
  int value = 0;  // device units
};

// Device-side limits where the controller has them (Maestro speed/acceleration, Dynamixel
// profile velocity/acceleration), in device units per second and per second squared.
struct ChannelRates {
  int channel = 0;
  double units_per_s = 0;
  double units_per_s2 = 0;
};

// The bytes a protocol puts on the wire for a set of targets: one packet per entry, with the
// channels it carries. The log backend and the real controllers share these encoders.
struct WirePacket {
  std::vector<int> channels;
  Bytes bytes;
};
using TargetEncoder = std::function<std::vector<WirePacket>(std::span<const ServoTarget>)>;
// protocol: maestro (the 8-byte SETUP packets of SET_TARGET), maestro-serial (compact), rcb1,
// rcb4, ics, dynamixel. Throws mimic::Error for another name.
TargetEncoder encoder_for(const std::string& protocol);

class ServoController {
 public:
  virtual ~ServoController() = default;
  virtual std::string model() const = 0;
  // The protocol spoken, as a profile's `controller` names it (maestro, maestro-serial, rcb1,
  // rcb4, ics, dynamixel, log): the device's units follow from it.
  virtual std::string protocol() const = 0;
  virtual std::string serial() const = 0;
  virtual int channels() const = 0;
  // Device-side rate limits, where the device has them (default: none).
  virtual void configure(std::span<const ChannelRates> /*rates*/) {}
  // Sends targets; `stream_time` (seconds) is only recorded by the log backend.
  virtual void set_targets(std::span<const ServoTarget> targets, double stream_time) = 0;
  // Present positions of `channels` in device units, or nullopt when the device cannot tell.
  virtual std::optional<std::vector<int>> read_positions(std::span<const int> /*channels*/) {
    return std::nullopt;
  }
  // Device error bits as text, or "" when none / not supported.
  virtual std::string read_errors() { return {}; }
  // Arms the device's own watchdog so the servos stop when the host stops talking; returns
  // false when the device has none (RCB-1, RCB-4, ICS, log).
  virtual bool arm_watchdog(int /*milliseconds*/) { return false; }
  // Frees the servos (no torque) where possible; returns false when the device cannot, in which
  // case the caller holds instead.
  virtual bool relax(std::span<const int> channels) = 0;
  // Keeps the servos at `current` (the last commanded positions).
  virtual void hold(std::span<const ServoTarget> current) = 0;
  // What the driver noticed and recovered from since the last call (a Dynamixel bus watchdog
  // trip cleared, an RCB-4 request resent after a NAK), for the caller to post as warnings.
  virtual std::vector<std::string> take_notices() { return {}; }
};

struct OpenOptions {
  // maestro | maestro-serial | rcb1 | rcb4 | ics | dynamixel | log | auto
  std::string device = "auto";
  std::string serial;  // match this USB serial number (empty: the first found)
  int timeout_ms = 100;
  int baud = 0;                          // 0: the protocol's default
  std::string log_location;              // log backend: the CSV file
  std::string log_protocol = "maestro";  // log backend: whose bytes to record
  int channels = 24;                     // log backend: channel count to report
  // maestro-serial: when the Maestro's serial mode drops Command Port commands (the factory
  // default, UART), set it to USB Dual Port (and CRC off) instead of refusing. The setting is
  // stored in the Maestro.
  bool configure = false;
};

// A Maestro's virtual COM port (the Command Port) only drives the servos in the USB Dual Port and
// USB Chained serial modes, and without the CRC option. Reads both settings with native requests;
// when they would make the Command Port drop commands, sets USB Dual Port and CRC off (with
// `configure`, then REINITIALIZE and a read-back) or throws mimic::Error saying how to change
// them. Returns what it found and did ("serial mode USB Dual Port", "serial mode UART, detect
// baud rate; set to serial mode USB Dual Port, CRC off").
std::string ensure_maestro_command_port(UsbDevice& maestro, bool configure, int timeout_ms);

// `mimic devices --configure`: for each attached Maestro (or the one with `serial`), what
// ensure_maestro_command_port(configure = true) found and did, one line each.
std::vector<std::string> configure_maestros(const std::string& serial, int timeout_ms);

// True when a profile written for `profile_controller` may drive a device speaking `protocol`:
// the same units (maestro and maestro-serial share quarter-microseconds, rcb4 and ics share
// 3500..11500); the log takes any profile.
bool same_units(const std::string& profile_controller, const std::string& protocol);

// Opens a controller; throws UsbError / mimic::Error with a readable message.
std::unique_ptr<ServoController> open_controller(const OpenOptions& options);

// Opens a controller for a robot profile written for `controller` (its `controller` key; `file`
// names it in the message): the log backend records that protocol's bytes (a Maestro's for
// controller: log), and a device whose units differ from the profile's (same_units) is refused
// with a mimic::Error.
std::unique_ptr<ServoController> open_for_profile(OpenOptions options,
                                                  const std::string& controller,
                                                  const std::string& file);

// The devices open_controller() takes (OpenOptions::device), with what each is (servosink's
// `device` property lists them in this order).
struct DeviceKind {
  const char* name;
  const char* description;
};
inline constexpr std::array<DeviceKind, 8> kDeviceKinds{{
    {"auto", "The first Maestro, RCB-4 cable or U2D2 found"},
    {"log", "No hardware: write every command to log-location (CSV)"},
    {"maestro", "Pololu Maestro, native USB"},
    {"maestro-serial", "Pololu Maestro, virtual COM port (compact protocol)"},
    {"rcb1", "Kondo RCB-1 (KHR-1) behind an FTDI adapter"},
    {"rcb4", "Kondo RCB-4 behind an FTDI adapter"},
    {"ics", "Kondo ICS 3.5 servo bus behind an FTDI adapter"},
    {"dynamixel", "Robotis Dynamixel 2.0 (X series) behind an FTDI adapter (U2D2)"},
}};
// The index of device `name` in kDeviceKinds (its size when there is none).
constexpr std::size_t device_index(std::string_view name) {
  std::size_t i = 0;
  while (i < kDeviceKinds.size() && kDeviceKinds[i].name != name) ++i;
  return i;
}

// A servo controller seen on the USB bus.
struct DetectedController {
  std::string device;  // the servosink device= value to use: maestro, rcb1, dynamixel, ...
  std::string model;
  std::string serial;
  int channels = 0;  // 0 = depends on the bus behind the adapter
  UsbDeviceInfo usb;
};
std::vector<DetectedController> detect_controllers();

// The log backend on its own (also used by the bench): every target a row of
// time,channel,target,raw (hex of the packet that carries it).
std::unique_ptr<ServoController> make_log_backend(const std::string& path,
                                                  const std::string& protocol, int channels);

}  // namespace mimic::hw
