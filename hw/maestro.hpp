// Pololu Maestro (Micro 6, Mini 12/18/24): native USB vendor requests and the compact serial
// protocol spoken on its virtual COM port. Pure encoders/decoders; see servo-protocols.md.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "hw/bytes.hpp"

namespace mimic::hw::maestro {

inline constexpr std::uint16_t kVendorId = 0x1FFB;

struct Model {
  std::uint16_t product_id;
  int channels;
  const char* name;
  bool micro() const { return channels == 6; }
};
// Micro 6 (0x0089), Mini 12 (0x008A), Mini 18 (0x008B), Mini 24 (0x008C).
std::optional<Model> model_for(std::uint16_t product_id);
std::span<const Model> models();

// Targets are in quarter-microseconds: 1500 us = 6000.
inline constexpr int kQuarterUsPerUs = 4;

// Native USB requests.
ControlRequest set_target(int channel, std::uint16_t target);
ControlRequest set_speed(int channel, std::uint16_t speed);         // 0.25 us / 10 ms, 0 = none
ControlRequest set_acceleration(int channel, std::uint16_t accel);  // 0.25 us / 10 ms / 80 ms
ControlRequest clear_errors();
ControlRequest set_parameter(std::uint8_t param, std::uint16_t value, int nbytes);
ControlRequest get_parameter(std::uint8_t param, int nbytes);
// Micro: GET_VARIABLES (98-byte header + 7 bytes per servo); Mini: GET_VARIABLES (header only,
// for the error bits) and GET_SERVO_SETTINGS (7 bytes per servo).
ControlRequest get_variables(const Model& model);
ControlRequest get_servo_settings(const Model& model);

// Serial timeout: parameter 6, 2 bytes, in 10 ms units; 0 disables it. Rounded up.
inline constexpr std::uint8_t kParamSerialTimeout = 6;
ControlRequest set_serial_timeout(int milliseconds);

// Serial mode: parameter 3, 1 byte, an init parameter (it takes effect at REINITIALIZE or power
// up). pololu-usb-sdk Usc_protocol.cs uscSerialMode; the Maestro User's Guide §5.a: in the UART
// modes "bytes sent from the Command Port will be ignored", so the virtual COM port only drives
// the servos in USB Dual Port and USB Chained. The factory default is UART, detect baud rate
// (guide §3, "Default Settings").
inline constexpr std::uint8_t kParamSerialMode = 3;
inline constexpr std::uint8_t kParamSerialEnableCrc = 8;  // 1 byte; commands then need a CRC byte
enum class SerialMode : std::uint8_t {
  UsbDualPort = 0,
  UsbChained = 1,
  UartDetectBaudRate = 2,
  UartFixedBaudRate = 3,
};
std::string describe(SerialMode mode);  // "USB Dual Port", ..., or "unknown mode 7"
bool command_port_works(SerialMode mode);
ControlRequest get_serial_mode();                 // GET_PARAMETER 3, 1 byte
ControlRequest set_serial_mode(SerialMode mode);  // SET_PARAMETER 3, value, 1 byte
ControlRequest get_crc_enabled();                 // GET_PARAMETER 8, 1 byte
ControlRequest set_crc_enabled(bool on);
// The one-byte value of a GET_PARAMETER reply; throws unless exactly 1 byte came.
std::uint8_t parse_u8_parameter(std::span<const std::uint8_t> reply, const char* what);
// REINITIALIZE 0x40 / 0x90: applies the init parameters; Usc.cs waits 50 ms after it.
ControlRequest reinitialize();
inline constexpr int kReinitializeWaitMs = 50;

inline constexpr std::size_t kVariablesHeader = 98;
inline constexpr std::size_t kServoStatusSize = 7;
struct ServoStatus {
  std::uint16_t position = 0;
  std::uint16_t target = 0;
  std::uint16_t speed = 0;
  std::uint8_t acceleration = 0;
};
// Parses the servo statuses: from GET_VARIABLES on a Micro, GET_SERVO_SETTINGS on a Mini. Throws
// mimic::Error when the reply is too short for `channels` servos.
std::vector<ServoStatus> parse_servos(const Model& model, std::span<const std::uint8_t> reply);
// The error bits from a GET_VARIABLES reply (u16 LE at offset 2). Throws when too short.
std::uint16_t parse_errors(std::span<const std::uint8_t> variables);
// "signal error, serial timeout" (bits 0 signal, 1 overrun, 2 RX buffer full, 3 CRC, 4 protocol,
// 5 serial timeout).
std::string describe_errors(std::uint16_t bits);

// Compact serial protocol (the virtual COM port).
namespace compact {
Bytes set_target(int channel, std::uint16_t target);       // 84 ch lo7 hi7
Bytes set_speed(int channel, std::uint16_t speed);         // 87 ch lo7 hi7
Bytes set_acceleration(int channel, std::uint16_t accel);  // 89 ch lo7 hi7
// 9F count first lo hi ... (Mini only).
Bytes set_multiple_targets(int first_channel, std::span<const std::uint16_t> targets);
Bytes get_position(int channel);                               // 90 ch -> 2 bytes LE
Bytes get_errors();                                            // A1 -> 2 bytes LE
Bytes go_home();                                               // A2
std::uint16_t parse_u16(std::span<const std::uint8_t> reply);  // throws unless 2 bytes
}  // namespace compact

}  // namespace mimic::hw::maestro
