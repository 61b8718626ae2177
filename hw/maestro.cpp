#include "hw/maestro.hpp"

#include <array>

#include "base/error.hpp"

namespace mimic::hw::maestro {

namespace {
constexpr std::array<Model, 4> kModels{{{0x0089, 6, "Micro Maestro 6"},
                                        {0x008A, 12, "Mini Maestro 12"},
                                        {0x008B, 18, "Mini Maestro 18"},
                                        {0x008C, 24, "Mini Maestro 24"}}};

constexpr std::uint8_t kOut = 0x40, kIn = 0xC0;
constexpr std::uint8_t kReqSetParameter = 0x82, kReqGetParameter = 0x81, kReqGetVariables = 0x83,
                       kReqSetSpeedAccel = 0x84, kReqSetTarget = 0x85, kReqClearErrors = 0x86,
                       kReqGetServoSettings = 0x87, kReqReinitialize = 0x90;

void check_channel(int channel) {
  if (channel < 0 || channel > 23)
    throw Error("maestro: channel " + std::to_string(channel) + " out of range 0..23");
}

std::uint16_t le16(std::span<const std::uint8_t> b, std::size_t at) {
  return std::uint16_t(b[at] | b[at + 1] << 8);
}

Bytes seven_bit(std::uint8_t cmd, int channel, std::uint16_t v) {
  check_channel(channel);
  if (v > 0x3FFF) throw Error("maestro: value " + std::to_string(v) + " exceeds 14 bits");
  return {cmd, std::uint8_t(channel), std::uint8_t(v & 0x7F), std::uint8_t(v >> 7 & 0x7F)};
}
}  // namespace

std::span<const Model> models() { return kModels; }

std::optional<Model> model_for(std::uint16_t product_id) {
  for (const Model& m : kModels)
    if (m.product_id == product_id) return m;
  return std::nullopt;
}

ControlRequest set_target(int channel, std::uint16_t target) {
  check_channel(channel);
  return {kOut, kReqSetTarget, target, std::uint16_t(channel), 0, {}};
}

ControlRequest set_speed(int channel, std::uint16_t speed) {
  check_channel(channel);
  return {kOut, kReqSetSpeedAccel, speed, std::uint16_t(channel), 0, {}};
}

ControlRequest set_acceleration(int channel, std::uint16_t accel) {
  check_channel(channel);
  return {kOut, kReqSetSpeedAccel, accel, std::uint16_t(channel | 0x80), 0, {}};
}

ControlRequest clear_errors() { return {kOut, kReqClearErrors, 0, 0, 0, {}}; }

ControlRequest set_parameter(std::uint8_t param, std::uint16_t value, int nbytes) {
  if (nbytes != 1 && nbytes != 2) throw Error("maestro: a parameter has 1 or 2 bytes");
  return {kOut, kReqSetParameter, value, std::uint16_t(nbytes << 8 | param), 0, {}};
}

ControlRequest get_parameter(std::uint8_t param, int nbytes) {
  return {kIn, kReqGetParameter, 0, param, std::uint16_t(nbytes), {}};
}

ControlRequest get_variables(const Model& model) {
  const std::size_t n = model.micro()
                            ? kVariablesHeader + kServoStatusSize * std::size_t(model.channels)
                            : kVariablesHeader;
  return {kIn, kReqGetVariables, 0, 0, std::uint16_t(n), {}};
}

ControlRequest get_servo_settings(const Model& model) {
  return {kIn,
          kReqGetServoSettings,
          0,
          0,
          std::uint16_t(kServoStatusSize * std::size_t(model.channels)),
          {}};
}

ControlRequest set_serial_timeout(int milliseconds) {
  if (milliseconds < 0 || milliseconds > 655350)
    throw Error("maestro: serial timeout " + std::to_string(milliseconds) +
                " ms out of range 0..655350");
  return set_parameter(kParamSerialTimeout, std::uint16_t((milliseconds + 9) / 10), 2);
}

std::string describe(SerialMode mode) {
  switch (mode) {
    case SerialMode::UsbDualPort:
      return "USB Dual Port";
    case SerialMode::UsbChained:
      return "USB Chained";
    case SerialMode::UartDetectBaudRate:
      return "UART, detect baud rate";
    case SerialMode::UartFixedBaudRate:
      return "UART, fixed baud rate";
  }
  return "unknown mode " + std::to_string(int(mode));
}

bool command_port_works(SerialMode mode) {
  return mode == SerialMode::UsbDualPort || mode == SerialMode::UsbChained;
}

ControlRequest get_serial_mode() { return get_parameter(kParamSerialMode, 1); }
ControlRequest set_serial_mode(SerialMode mode) {
  return set_parameter(kParamSerialMode, std::uint16_t(mode), 1);
}
ControlRequest get_crc_enabled() { return get_parameter(kParamSerialEnableCrc, 1); }
ControlRequest set_crc_enabled(bool on) {
  return set_parameter(kParamSerialEnableCrc, on ? 1 : 0, 1);
}

std::uint8_t parse_u8_parameter(std::span<const std::uint8_t> reply, const char* what) {
  if (reply.size() != 1)
    throw Error(std::string("maestro: ") + what + ": a 1-byte reply expected, got " +
                std::to_string(reply.size()) + " bytes");
  return reply[0];
}

ControlRequest reinitialize() { return {kOut, kReqReinitialize, 0, 0, 0, {}}; }

std::vector<ServoStatus> parse_servos(const Model& model, std::span<const std::uint8_t> reply) {
  const std::size_t offset = model.micro() ? kVariablesHeader : 0;
  const std::size_t need = offset + kServoStatusSize * std::size_t(model.channels);
  if (reply.size() < need)
    throw Error(std::string("maestro: short reply from ") + model.name + ": " +
                std::to_string(reply.size()) + " bytes, expected " + std::to_string(need));
  std::vector<ServoStatus> out(std::size_t(model.channels));
  for (std::size_t i = 0; i < out.size(); ++i) {
    const std::size_t at = offset + i * kServoStatusSize;
    out[i] = {le16(reply, at), le16(reply, at + 2), le16(reply, at + 4), reply[at + 6]};
  }
  return out;
}

std::uint16_t parse_errors(std::span<const std::uint8_t> variables) {
  if (variables.size() < 4)
    throw Error("maestro: short variables reply: " + std::to_string(variables.size()) + " bytes");
  return le16(variables, 2);
}

std::string describe_errors(std::uint16_t bits) {
  static const char* names[] = {"signal", "overrun",  "RX buffer full",
                                "CRC",    "protocol", "serial timeout"};
  std::string s;
  for (int i = 0; i < 16; ++i) {
    if (!(bits >> i & 1)) continue;
    if (!s.empty()) s += ", ";
    s += i < 6 ? std::string(names[i]) + " error" : "bit " + std::to_string(i);
  }
  return s.empty() ? "no error" : s;
}

namespace compact {
Bytes set_target(int channel, std::uint16_t target) { return seven_bit(0x84, channel, target); }
Bytes set_speed(int channel, std::uint16_t speed) { return seven_bit(0x87, channel, speed); }
Bytes set_acceleration(int channel, std::uint16_t accel) { return seven_bit(0x89, channel, accel); }
Bytes set_multiple_targets(int first_channel, std::span<const std::uint16_t> targets) {
  check_channel(first_channel);
  if (targets.empty() || first_channel + int(targets.size()) > 24)
    throw Error("maestro: set multiple targets: bad channel range");
  Bytes b{0x9F, std::uint8_t(targets.size()), std::uint8_t(first_channel)};
  for (std::uint16_t t : targets) {
    if (t > 0x3FFF) throw Error("maestro: target exceeds 14 bits");
    b.push_back(std::uint8_t(t & 0x7F));
    b.push_back(std::uint8_t(t >> 7 & 0x7F));
  }
  return b;
}
Bytes get_position(int channel) {
  check_channel(channel);
  return {0x90, std::uint8_t(channel)};
}
Bytes get_errors() { return {0xA1}; }
Bytes go_home() { return {0xA2}; }
std::uint16_t parse_u16(std::span<const std::uint8_t> reply) {
  if (reply.size() != 2)
    throw Error("maestro: expected a 2-byte reply, got " + std::to_string(reply.size()));
  return le16(reply, 0);
}
}  // namespace compact

}  // namespace mimic::hw::maestro
