#include "hw/servo_controller.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <thread>
#include <utility>

#include "base/numbers.hpp"
#include "hw/dynamixel.hpp"
#include "hw/kondo.hpp"
#include "hw/maestro.hpp"
#include "hw/serial.hpp"

namespace mimic::hw {

namespace {

// The boards' own speed bytes for position commands. The host already sends small slew-limited
// steps every frame, so the boards should follow each step at once.
// RCB-1: SPD 0..7 (Kondo's command reference, D. Albert's translation); 0 is the fastest in two
// public KHR-1 clients. RCB-4: the 0x10 command's speed byte is a move time in frames (iory/rcb4
// measured on an RCB-4mini: one unit is one output cycle, 15 ms by default; 1 the fastest,
// librcb4 agrees that 1 is the fastest); 1: the board follows each step within one frame.
constexpr std::uint8_t kRcb1Speed = kondo::rcb1::kSpeedFastest;
constexpr std::uint8_t kRcb4Speed = 1;

std::uint16_t u16(int v, const char* what) {
  if (v < 0 || v > 0xFFFF) throw Error(std::string(what) + ": value " + std::to_string(v));
  return std::uint16_t(v);
}

Bytes setup_packet(const ControlRequest& r) {
  return {r.request_type,         r.request,
          std::uint8_t(r.value),  std::uint8_t(r.value >> 8),
          std::uint8_t(r.index),  std::uint8_t(r.index >> 8),
          std::uint8_t(r.length), std::uint8_t(r.length >> 8)};
}

std::vector<WirePacket> encode_maestro(std::span<const ServoTarget> t) {
  std::vector<WirePacket> out;
  for (const ServoTarget& s : t)
    out.push_back(
        {{s.channel}, setup_packet(maestro::set_target(s.channel, u16(s.value, "maestro")))});
  return out;
}

std::vector<WirePacket> encode_maestro_serial(std::span<const ServoTarget> t) {
  std::vector<WirePacket> out;
  for (const ServoTarget& s : t)
    out.push_back({{s.channel}, maestro::compact::set_target(s.channel, u16(s.value, "maestro"))});
  return out;
}

std::vector<WirePacket> encode_rcb1(std::span<const ServoTarget> t) {
  std::array<std::array<std::uint8_t, 12>, 2> pos;
  for (auto& b : pos) b.fill(kondo::rcb1::kUnused);
  std::array<std::vector<int>, 2> ch;
  for (const ServoTarget& s : t) {
    if (s.channel < 0 || s.channel >= 24)
      throw Error("rcb1: channel " + std::to_string(s.channel) + " outside 0..23");
    if (s.value < 0 || s.value > 180)
      throw Error("rcb1: position " + std::to_string(s.value) + " outside 0..180 degrees");
    pos[std::size_t(s.channel / 12)][std::size_t(s.channel % 12)] = std::uint8_t(s.value);
    ch[std::size_t(s.channel / 12)].push_back(s.channel);
  }
  std::vector<WirePacket> out;
  for (int b = 0; b < 2; ++b)
    if (!ch[std::size_t(b)].empty())
      out.push_back(
          {ch[std::size_t(b)], kondo::rcb1::set_positions(b, kRcb1Speed, pos[std::size_t(b)])});
  return out;
}

std::vector<WirePacket> encode_rcb4(std::span<const ServoTarget> t) {
  std::vector<kondo::rcb4::ServoPosition> p;
  std::vector<int> ch;
  for (const ServoTarget& s : t) {
    p.push_back({s.channel, u16(s.value, "rcb4")});
    ch.push_back(s.channel);
  }
  if (p.empty()) return {};
  return {{ch, kondo::rcb4::multi_servo_same_speed(p, kRcb4Speed)}};
}

std::vector<WirePacket> encode_ics(std::span<const ServoTarget> t) {
  std::vector<WirePacket> out;
  for (const ServoTarget& s : t)
    out.push_back({{s.channel}, kondo::ics::set_position(s.channel, u16(s.value, "ics"))});
  return out;
}

std::vector<WirePacket> encode_dynamixel(std::span<const ServoTarget> t) {
  std::vector<dynamixel::SyncItem> items;
  std::vector<int> ch;
  for (const ServoTarget& s : t) {
    if (s.channel < 0 || s.channel > 252)
      throw Error("dynamixel: id " + std::to_string(s.channel) + " outside 0..252");
    if (s.value < 0 || s.value > dynamixel::kPositionMax)
      throw Error("dynamixel: position " + std::to_string(s.value) + " outside 0..4095");
    items.push_back({std::uint8_t(s.channel), std::uint32_t(s.value)});
    ch.push_back(s.channel);
  }
  if (items.empty()) return {};
  return {{ch, dynamixel::sync_write(dynamixel::addr::kGoalPosition, 4, items)}};
}

// After a failed exchange the line may still carry late or stray bytes: drop them before the
// next command (best effort: the port may be gone).
template <class F>
auto purging(SerialPort& port, F f) {
  try {
    return f();
  } catch (const Error&) {
    try {
      port.purge();
    } catch (const Error&) {
    }
    throw;
  }
}

// ---------------------------------------------------------------------------------------------

class MaestroUsb : public ServoController {
 public:
  std::string protocol() const override { return "maestro"; }
  MaestroUsb(std::unique_ptr<UsbDevice> d, maestro::Model m, int timeout_ms)
      : dev_(std::move(d)), model_(m), timeout_(timeout_ms) {
    dev_->control(maestro::clear_errors(), timeout_);
  }
  std::string model() const override { return model_.name; }
  std::string serial() const override { return dev_->info().serial; }
  int channels() const override { return model_.channels; }
  void configure(std::span<const ChannelRates> rates) override {
    for (const ChannelRates& r : rates) {
      // speed: 0.25 us per 10 ms; acceleration: 0.25 us per 10 ms per 80 ms; 0 would mean "none".
      const int sp = std::clamp(int(std::ceil(r.units_per_s * 0.01)), 1, 3000);
      const int ac = std::clamp(int(std::ceil(r.units_per_s2 * 0.01 * 0.08)), 1, 255);
      dev_->control(maestro::set_speed(r.channel, std::uint16_t(sp)), timeout_);
      dev_->control(maestro::set_acceleration(r.channel, std::uint16_t(ac)), timeout_);
    }
  }
  // One control transfer per target, so only targets that changed are sent (a USB full-speed
  // control transfer costs about a millisecond); at least one always goes, since every
  // SET_TARGET restarts the serial-timeout watchdog.
  void set_targets(std::span<const ServoTarget> t, double) override {
    bool sent = false;
    for (const ServoTarget& s : t) {
      if (s.channel >= 0 && s.channel < 24 && sent_[std::size_t(s.channel)] == s.value) continue;
      send(s);
      sent = true;
    }
    if (!sent && !t.empty()) send(t[0]);
  }
  std::optional<std::vector<int>> read_positions(std::span<const int> ch) override {
    const ControlRequest r =
        model_.micro() ? maestro::get_variables(model_) : maestro::get_servo_settings(model_);
    const auto servos = maestro::parse_servos(model_, dev_->control(r, timeout_));
    std::vector<int> out;
    for (int c : ch)
      out.push_back(c >= 0 && c < int(servos.size()) ? servos[std::size_t(c)].position : -1);
    return out;
  }
  std::string read_errors() override {
    const std::uint16_t e =
        maestro::parse_errors(dev_->control(maestro::get_variables(model_), timeout_));
    return e ? maestro::describe_errors(e) : std::string();
  }
  bool arm_watchdog(int ms) override {
    dev_->control(maestro::set_serial_timeout(ms), timeout_);
    return true;
  }
  bool relax(std::span<const int> ch) override {
    for (int c : ch) send({c, 0});  // 0 = no pulses
    return true;
  }
  void hold(std::span<const ServoTarget> current) override {
    for (const ServoTarget& s : current) send(s);
  }

 private:
  void send(const ServoTarget& s) {
    if (s.channel >= 0 && s.channel < 24)
      sent_[std::size_t(s.channel)] = -1;  // unknown if it fails
    dev_->control(maestro::set_target(s.channel, u16(s.value, "maestro")), timeout_);
    if (s.channel >= 0 && s.channel < 24) sent_[std::size_t(s.channel)] = s.value;
  }
  std::unique_ptr<UsbDevice> dev_;
  maestro::Model model_;
  int timeout_;
  std::array<int, 24> sent_ = [] {
    std::array<int, 24> a;
    a.fill(-1);
    return a;
  }();
};

class MaestroSerial : public ServoController {
 public:
  std::string protocol() const override { return "maestro-serial"; }
  // `changed`: what open changed in the Maestro's stored settings ("" = nothing), told once.
  MaestroSerial(std::unique_ptr<SerialPort> p, maestro::Model m, int timeout_ms,
                const std::string& changed)
      : port_(std::move(p)), model_(m), timeout_(timeout_ms) {
    if (!changed.empty())
      notices_.push_back("the Maestro " + port_->info().serial +
                         "'s settings were changed and stored in it: " + changed);
  }
  std::vector<std::string> take_notices() override { return std::exchange(notices_, {}); }
  std::string model() const override { return std::string(model_.name) + " (virtual COM port)"; }
  std::string serial() const override { return port_->info().serial; }
  int channels() const override { return model_.channels; }
  void configure(std::span<const ChannelRates> rates) override {
    for (const ChannelRates& r : rates) {
      const int sp = std::clamp(int(std::ceil(r.units_per_s * 0.01)), 1, 3000);
      const int ac = std::clamp(int(std::ceil(r.units_per_s2 * 0.01 * 0.08)), 1, 255);
      port_->write(maestro::compact::set_speed(r.channel, std::uint16_t(sp)));
      port_->write(maestro::compact::set_acceleration(r.channel, std::uint16_t(ac)));
    }
  }
  void set_targets(std::span<const ServoTarget> t, double) override {
    Bytes all;
    for (const WirePacket& p : encode_maestro_serial(t))
      all.insert(all.end(), p.bytes.begin(), p.bytes.end());
    if (!all.empty()) port_->write(all);
  }
  std::optional<std::vector<int>> read_positions(std::span<const int> ch) override {
    std::vector<int> out;
    for (int c : ch) {
      out.push_back(purging(*port_, [&] {
        port_->write(maestro::compact::get_position(c));
        return maestro::compact::parse_u16(port_->read_exact(2, timeout_));
      }));
    }
    return out;
  }
  std::string read_errors() override {
    const std::uint16_t e = purging(*port_, [&] {
      port_->write(maestro::compact::get_errors());
      return maestro::compact::parse_u16(port_->read_exact(2, timeout_));
    });
    return e ? maestro::describe_errors(e) : std::string();
  }
  bool relax(std::span<const int> ch) override {
    std::vector<ServoTarget> t;
    for (int c : ch) t.push_back({c, 0});
    set_targets(t, 0);
    return true;
  }
  void hold(std::span<const ServoTarget> current) override { set_targets(current, 0); }

 private:
  std::unique_ptr<SerialPort> port_;
  maestro::Model model_;
  int timeout_;
  std::vector<std::string> notices_;
};

class Rcb1 : public ServoController {
 public:
  std::string protocol() const override { return "rcb1"; }
  Rcb1(std::unique_ptr<SerialPort> p, int timeout_ms) : port_(std::move(p)), timeout_(timeout_ms) {}
  std::string model() const override { return "Kondo RCB-1"; }
  std::string serial() const override { return port_->info().serial; }
  int channels() const override { return 24; }
  void set_targets(std::span<const ServoTarget> t, double) override {
    for (const WirePacket& p : encode_rcb1(t)) {
      const int board = p.bytes[1];
      purging(*port_, [&] {
        port_->write(p.bytes);
        const Bytes r = port_->read_exact(kondo::rcb1::kAckReplySize, timeout_);
        try {
          kondo::rcb1::check_ack(board, r);
        } catch (const Error& e) {
          throw UsbError(UsbError::Kind::Protocol,
                         port_->info().where() + ": garbage reply: " + e.what());
        }
      });
    }
  }
  std::optional<std::vector<int>> read_positions(std::span<const int> ch) override {
    std::map<int, std::array<std::uint8_t, 12>> boards;
    std::vector<int> out;
    for (int c : ch) {
      const int b = c / 12;
      if (!boards.count(b)) {
        boards[b] = purging(*port_, [&] {
          port_->write(kondo::rcb1::read_positions(b));
          const Bytes r = port_->read_exact(kondo::rcb1::kReadReplySize, timeout_);
          try {
            return kondo::rcb1::parse_positions(b, r);
          } catch (const Error& e) {
            throw UsbError(UsbError::Kind::Protocol,
                           port_->info().where() + ": garbage reply: " + e.what());
          }
        });
      }
      out.push_back(boards[b][std::size_t(c % 12)]);
    }
    return out;
  }
  bool relax(std::span<const int>) override { return false; }  // RCB-1 has no free command
  void hold(std::span<const ServoTarget> current) override { set_targets(current, 0); }

 private:
  std::unique_ptr<SerialPort> port_;
  int timeout_;
};

class Rcb4 : public ServoController {
 public:
  std::string protocol() const override { return "rcb4"; }
  Rcb4(std::unique_ptr<SerialPort> p, int timeout_ms) : port_(std::move(p)), timeout_(timeout_ms) {
    exchange(kondo::rcb4::ack(), kondo::rcb4::kOpAck);
    // The assignment table: the ICS numbers the board talks to, and where their records are.
    constexpr std::size_t n = kondo::rcb4::kMaxIcs + 1;
    const Bytes table = read_ram(kondo::rcb4::kIcsTable, 2 * n);
    for (std::size_t i = 0; i < n; ++i)
      records_[i] = std::uint16_t(table[2 * i] | table[2 * i + 1] << 8);
  }
  std::string model() const override { return "Kondo RCB-4"; }
  std::string serial() const override { return port_->info().serial; }
  int channels() const override { return kondo::rcb4::kMaxIcs + 1; }
  void set_targets(std::span<const ServoTarget> t, double) override {
    std::vector<int> ch;
    for (const ServoTarget& s : t) ch.push_back(s.channel);
    check_assigned(ch);
    // A servo at OFF ignores targets until servo ON has come in a packet of its own.
    std::vector<int> off;
    for (int c : ch)
      if (!on_[std::size_t(c)]) off.push_back(c);
    if (!off.empty()) send_all(off, kondo::rcb4::kHold);
    for (const WirePacket& p : encode_rcb4(t)) exchange(p.bytes, kondo::rcb4::kOpMultiSame);
  }
  // The measured pulse of each record (+4), in the same frame as the targets (both exclude the
  // board's trim); -1 for a number the board has no record for.
  std::optional<std::vector<int>> read_positions(std::span<const int> ch) override {
    check_assigned(ch);
    std::vector<int> out;
    for (int c : ch) {
      const Bytes v = read_ram(std::uint16_t(records_[std::size_t(c)] + 4), 2);
      out.push_back(v[0] | v[1] << 8);
    }
    return out;
  }
  bool relax(std::span<const int> ch) override {
    check_assigned(ch);
    send_all(ch, kondo::rcb4::kFree);
    for (int c : ch) on_[std::size_t(c)] = false;
    return true;
  }
  void hold(std::span<const ServoTarget> current) override {
    std::vector<int> ch;
    for (const ServoTarget& s : current) ch.push_back(s.channel);
    check_assigned(ch);
    send_all(ch, kondo::rcb4::kHold);
  }
  std::vector<std::string> take_notices() override { return std::exchange(notices_, {}); }

 private:
  void check_assigned(std::span<const int> ch) const {
    for (int c : ch) {
      if (c < 0 || c > kondo::rcb4::kMaxIcs)
        throw Error("rcb4: channel " + std::to_string(c) + " is not an ICS number (0.." +
                    std::to_string(kondo::rcb4::kMaxIcs) +
                    "; the channel is 2 x servo ID + port, port 0 for SIO1-4, 1 for SIO5-8)");
      if (records_[std::size_t(c)] == kondo::rcb4::kUnassigned)
        throw Error(port_->info().where() + ": the RCB-4 has no servo assigned to ICS number " +
                    std::to_string(c) + " (its assignment table at 0x0044 says none; the " +
                    "channel is 2 x servo ID + port, port 0 for SIO1-4, 1 for SIO5-8, and the " +
                    "numbers in use are set by the board's project)");
    }
  }
  void send_all(std::span<const int> ch, std::uint16_t v) {
    std::vector<kondo::rcb4::ServoPosition> p;
    for (int c : ch) p.push_back({c, v});
    if (p.empty()) return;
    exchange(kondo::rcb4::multi_servo_same_speed(p, kRcb4Speed), kondo::rcb4::kOpMultiSame);
    if (v == kondo::rcb4::kHold)
      for (int c : ch) on_[std::size_t(c)] = true;
  }
  // One request and its reply of `reply_size` bytes; a NAK (04 xx 15 xx) is resent once.
  Bytes transact(const Bytes& request, std::size_t reply_size) {
    return purging(*port_, [&] {
      for (int attempt = 0;; ++attempt) {
        port_->write(request);
        const Bytes r = read_reply(reply_size);
        if (!kondo::rcb4::is_nak(r)) return r;
        if (attempt == 1)
          throw UsbError(UsbError::Kind::Protocol, port_->info().where() + ": the RCB-4 refused " +
                                                       to_hex(request) + " twice (NAK " +
                                                       to_hex(r) + ")");
        notices_.push_back("the RCB-4 refused a request (NAK " + to_hex(r) + "); sent it again");
      }
    });
  }
  // The length byte first: a reply is `reply_size` bytes, or 4 for a NAK.
  Bytes read_reply(std::size_t reply_size) {
    using Clock = std::chrono::steady_clock;
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_);
    Bytes r = port_->read_exact(1, timeout_);
    if (r[0] != reply_size && r[0] != kondo::rcb4::kReplySize)
      throw UsbError(UsbError::Kind::Protocol,
                     port_->info().where() + ": garbage reply from the RCB-4: length byte " +
                         to_hex(r) + ", expected " + to_hex(Bytes{std::uint8_t(reply_size)}) +
                         " (or 04, a NAK)");
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    const Bytes rest = port_->read_exact(r[0] - 1u, int(std::max<long>(1, long(left.count()))));
    r.insert(r.end(), rest.begin(), rest.end());
    return r;
  }
  void exchange(const Bytes& request, std::uint8_t opcode) {
    const Bytes r = transact(request, kondo::rcb4::kReplySize);
    try {
      kondo::rcb4::parse_reply(opcode, r);
    } catch (const Error& e) {
      throw UsbError(UsbError::Kind::Protocol, port_->info().where() + ": " + e.what());
    }
  }
  Bytes read_ram(std::uint16_t address, std::size_t size) {
    const Bytes r = transact(kondo::rcb4::read_ram(address, std::uint8_t(size)), size + 3);
    try {
      return kondo::rcb4::parse_ram_reply(r, size);
    } catch (const Error& e) {
      throw UsbError(UsbError::Kind::Protocol, port_->info().where() + ": " + e.what());
    }
  }
  std::unique_ptr<SerialPort> port_;
  int timeout_;
  std::array<std::uint16_t, kondo::rcb4::kMaxIcs + 1> records_{};
  std::array<bool, kondo::rcb4::kMaxIcs + 1> on_{};  // servo ON sent since open / the last OFF
  std::vector<std::string> notices_;
};

class Ics : public ServoController {
 public:
  std::string protocol() const override { return "ics"; }
  Ics(std::unique_ptr<SerialPort> p, int timeout_ms, int baud)
      : port_(std::move(p)), timeout_(timeout_ms), baud_(baud) {}
  std::string model() const override { return "Kondo ICS 3.5 bus"; }
  std::string serial() const override { return port_->info().serial; }
  int channels() const override { return kondo::ics::kMaxId + 1; }
  void set_targets(std::span<const ServoTarget> t, double) override {
    for (const ServoTarget& s : t) send(s.channel, u16(s.value, "ics"));
  }
  bool relax(std::span<const int> ch) override {
    for (int c : ch) send(c, kondo::ics::kFree);
    return true;
  }
  void hold(std::span<const ServoTarget> current) override { set_targets(current, 0); }

 private:
  void send(int id, std::uint16_t v) {
    purging(*port_, [&] { send_once(id, v); });
  }
  void send_once(int id, std::uint16_t v) {
    const Bytes cmd = kondo::ics::set_position(id, v);
    port_->write(cmd);
    const Bytes r = port_->read_exact(6, timeout_);  // the adapter's echo, then the servo
    if (!std::equal(cmd.begin(), cmd.end(), r.begin()))
      throw UsbError(UsbError::Kind::Protocol, port_->info().where() + ": ICS echo " +
                                                   to_hex(std::span(r).first(3)) +
                                                   " differs from the command " + to_hex(cmd));
    try {
      kondo::ics::parse_position_reply(id, std::span(r).subspan(3), baud_);
    } catch (const Error& e) {
      throw UsbError(UsbError::Kind::Protocol, port_->info().where() + ": " + e.what());
    }
  }
  std::unique_ptr<SerialPort> port_;
  int timeout_;
  int baud_;
};

class Dynamixel : public ServoController {
 public:
  std::string protocol() const override { return "dynamixel"; }
  Dynamixel(std::unique_ptr<SerialPort> p, int timeout_ms)
      : port_(std::move(p)), timeout_(timeout_ms) {}
  std::string model() const override { return "Dynamixel 2.0 bus"; }
  std::string serial() const override { return port_->info().serial; }
  int channels() const override { return 253; }
  void configure(std::span<const ChannelRates> rates) override {
    for (const ChannelRates& r : rates) {
      // Profile velocity in 0.229 rpm, acceleration in 214.577 rev/min^2; 4096 units per turn.
      const double rpm = r.units_per_s / 4096.0 * 60.0;
      const double rpm2 = r.units_per_s2 / 4096.0 * 3600.0;
      Profile& pr = profiles_[r.channel];
      pr.velocity = std::uint32_t(std::max(1.0, std::ceil(rpm / 0.229)));
      pr.acceleration = std::uint32_t(std::max(1.0, std::ceil(rpm2 / 214.577)));
      write_profile(r.channel, pr);
    }
  }
  void set_targets(std::span<const ServoTarget> t, double) override {
    for (const ServoTarget& s : t) enable(s.channel);
    check_watchdogs();
    for (const WirePacket& p : encode_dynamixel(t)) send(p.bytes);  // no status reply
  }
  std::optional<std::vector<int>> read_positions(std::span<const int> ch) override {
    std::vector<int> out;
    for (int c : ch) {
      send(dynamixel::read(std::uint8_t(c), dynamixel::addr::kPresentPosition, 4));
      const dynamixel::Status s = status(c, 4);
      out.push_back(int(std::int32_t(dynamixel::le32(s.params))));
    }
    return out;
  }
  bool arm_watchdog(int ms) override {
    watchdog_ = std::clamp((ms + 19) / 20, 1, 127);
    for (int id : enabled_) {
      clear_trip(id, false);
      write_u8(id, dynamixel::addr::kBusWatchdog, std::uint8_t(watchdog_));
    }
    return true;
  }
  bool relax(std::span<const int> ch) override {
    for (int c : ch) {
      write_u8(c, dynamixel::addr::kTorqueEnable, 0);
      enabled_.erase(std::remove(enabled_.begin(), enabled_.end(), c), enabled_.end());
    }
    return true;
  }
  void hold(std::span<const ServoTarget> current) override { set_targets(current, 0); }
  std::vector<std::string> take_notices() override { return std::exchange(notices_, {}); }

 private:
  using Clock = std::chrono::steady_clock;
  struct Profile {
    std::uint32_t velocity = 0, acceleration = 0;
  };
  void send(std::span<const std::uint8_t> bytes) {
    port_->write(bytes);
    last_sent_ = Clock::now();
  }
  void enable(int id) {
    if (std::find(enabled_.begin(), enabled_.end(), id) != enabled_.end()) return;
    clear_trip(id, true);  // a trip left over from an earlier run blocks every goal
    write_u8(id, dynamixel::addr::kTorqueEnable, 1);
    if (watchdog_) write_u8(id, dynamixel::addr::kBusWatchdog, std::uint8_t(watchdog_));
    enabled_.push_back(id);
    next_check_ = Clock::now() + kCheckEvery;  // just looked at
  }
  // Register 98 reads -1 after a trip: goals are then ignored (sync writes get no reply to say
  // so) until 0 is written there. Returns true when it had tripped.
  bool clear_trip(int id, bool earlier_run) {
    send(dynamixel::read(std::uint8_t(id), dynamixel::addr::kBusWatchdog, 1));
    const dynamixel::Status s = status(id, 1);
    if (s.params.size() != 1 || s.params[0] != dynamixel::kWatchdogTripped) return false;
    write_u8(id, dynamixel::addr::kBusWatchdog, 0);
    notices_.push_back("Dynamixel id " + std::to_string(id) +
                       (earlier_run ? ": its bus watchdog had tripped before this run"
                                    : ": its bus watchdog had tripped (register 98 read -1; the "
                                      "servo stopped and ignored goal positions)") +
                       "; cleared and re-armed");
    return true;
  }
  // Before a sync write: after a pause the watchdog may have run out (check every servo);
  // otherwise one servo in turn every kCheckEvery.
  void check_watchdogs() {
    if (!watchdog_ || enabled_.empty()) return;
    const auto now = Clock::now();
    const auto period = std::chrono::milliseconds(20 * watchdog_);
    std::vector<int> ids;
    if (now - last_sent_ >= period * 4 / 5) {
      ids = enabled_;
    } else if (now >= next_check_) {
      ids.push_back(enabled_[next_index_++ % enabled_.size()]);
    } else {
      return;
    }
    next_check_ = now + kCheckEvery;
    for (int id : ids) {
      if (!clear_trip(id, false)) continue;
      // The trip stopped the servo with the profile limits at 0: set them again, then re-arm.
      if (auto it = profiles_.find(id); it != profiles_.end()) write_profile(id, it->second);
      write_u8(id, dynamixel::addr::kBusWatchdog, std::uint8_t(watchdog_));
    }
  }
  void write_profile(int id, const Profile& p) {
    write_u32(id, dynamixel::addr::kProfileVelocity, p.velocity);
    write_u32(id, dynamixel::addr::kProfileAcceleration, p.acceleration);
  }
  dynamixel::Status status(int id, std::size_t nparams) {
    return purging(*port_, [&] {
      try {
        return status_once(id, nparams);
      } catch (...) {
        rx_.clear();
        throw;
      }
    });
  }
  // Status packets as the SDK reads them: header resync, LEN, CRC; packets from other IDs are
  // passed over.
  dynamixel::Status status_once(int id, std::size_t nparams) {
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_);
    for (;;) {
      std::size_t need = 0, dropped = 0;
      std::optional<dynamixel::Status> s;
      try {
        s = dynamixel::take_status(rx_, &need, &dropped);
      } catch (const Error& e) {
        throw UsbError(UsbError::Kind::Protocol, port_->info().where() + ": " + e.what());
      }
      if (!s) {
        const auto left =
            std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
        if (left.count() <= 0)
          throw UsbError(UsbError::Kind::Timeout,
                         port_->info().where() + ": no complete reply within " +
                             std::to_string(timeout_) + " ms from Dynamixel id " +
                             std::to_string(id) + " (got " + std::to_string(rx_.size()) + " bytes" +
                             (rx_.empty() ? std::string() : ": " + to_hex(rx_)) + ")");
        Bytes more;
        try {
          more = port_->read_exact(need - rx_.size(), int(left.count()));
        } catch (const UsbError& e) {
          if (e.kind() != UsbError::Kind::Timeout) throw;
          throw UsbError(UsbError::Kind::Timeout,
                         port_->info().where() + ": no complete reply within " +
                             std::to_string(timeout_) + " ms from Dynamixel id " +
                             std::to_string(id) + " (got " + std::to_string(rx_.size()) + " bytes" +
                             (rx_.empty() ? std::string() : ": " + to_hex(rx_)) + ")");
        }
        rx_.insert(rx_.end(), more.begin(), more.end());
        continue;
      }
      if (s->id != id) continue;  // another servo's late reply
      if (s->error & 0x7F)
        throw UsbError(UsbError::Kind::Protocol, port_->info().where() + ": Dynamixel id " +
                                                     std::to_string(id) + " reports " +
                                                     dynamixel::describe_error(s->error));
      if (s->params.size() != nparams)
        throw UsbError(UsbError::Kind::Protocol,
                       port_->info().where() + ": Dynamixel id " + std::to_string(id) + " sent " +
                           std::to_string(s->params.size()) + " bytes of data, " + "expected " +
                           std::to_string(nparams));
      return *s;
    }
  }
  void write_u8(int id, std::uint16_t address, std::uint8_t v) {
    const std::uint8_t d[1] = {v};
    send(dynamixel::write(std::uint8_t(id), address, d));
    status(id, 0);
  }
  void write_u32(int id, std::uint16_t address, std::uint32_t v) {
    send(dynamixel::write_u32(std::uint8_t(id), address, v));
    status(id, 0);
  }
  static constexpr std::chrono::milliseconds kCheckEvery{500};
  std::unique_ptr<SerialPort> port_;
  int timeout_;
  int watchdog_ = 0;
  std::vector<int> enabled_;
  std::map<int, Profile> profiles_;
  Bytes rx_;
  Clock::time_point last_sent_ = Clock::now();
  Clock::time_point next_check_ = Clock::now();
  std::size_t next_index_ = 0;
  std::vector<std::string> notices_;
};

class LogBackend : public ServoController {
 public:
  std::string protocol() const override { return "log"; }
  LogBackend(const std::string& path, const std::string& protocol, int channels)
      : encode_(encoder_for(protocol)), protocol_(protocol), channels_(channels) {
    if (path.empty()) throw Error("log backend: no log-location given");
    f_ = std::fopen(path.c_str(), "w");
    if (!f_) throw Error("log backend: cannot write " + path);
    std::fputs("time,channel,target,raw\n", f_);
    std::fflush(f_);
  }
  ~LogBackend() override {
    if (f_) std::fclose(f_);
  }
  std::string model() const override { return "log (" + protocol_ + " bytes)"; }
  std::string serial() const override { return {}; }
  int channels() const override { return channels_; }
  void set_targets(std::span<const ServoTarget> t, double time) override {
    for (const WirePacket& p : encode_(t)) {
      const std::string raw = to_hex(p.bytes);
      for (const ServoTarget& s : t)
        if (std::find(p.channels.begin(), p.channels.end(), s.channel) != p.channels.end())
          std::fprintf(f_, "%s,%d,%d,%s\n", fixed_text(time, 6).c_str(), s.channel, s.value,
                       raw.c_str());
    }
    if (std::fflush(f_) != 0) throw Error("log backend: write failed");
  }
  bool relax(std::span<const int> ch) override {
    for (int c : ch) std::fprintf(f_, ",%d,relax,\n", c);
    std::fflush(f_);
    return true;
  }
  void hold(std::span<const ServoTarget> current) override {
    for (const ServoTarget& s : current) std::fprintf(f_, ",%d,hold,\n", s.channel);
    std::fflush(f_);
  }

 private:
  TargetEncoder encode_;
  std::string protocol_;
  int channels_;
  std::FILE* f_ = nullptr;
};

constexpr std::uint16_t kFtdiPids[] = {ftdi::kProductFt232r, ftdi::kProductFt2232,
                                       ftdi::kProductFt4232h, ftdi::kProductFt232h,
                                       ftdi::kProductFtX};
constexpr std::uint16_t kMaestroPids[] = {0x0089, 0x008A, 0x008B, 0x008C};

// The USB-serial adapter for a serial protocol: a Kondo (FTDI) adapter first unless a U2D2 is
// preferred, then a plain FTDI chip, then a Silicon Labs CP210x. NotFound lists what was tried.
std::unique_ptr<SerialPort> open_serial(const OpenOptions& o, bool prefer_u2d2,
                                        const SerialSettings& s) {
  std::string tried;
  auto note = [&](const UsbError& e) {
    if (e.kind() != UsbError::Kind::NotFound) throw;
    tried += (tried.empty() ? "" : "; ") + std::string(e.what());
  };
  if (!prefer_u2d2) {
    try {
      return std::make_unique<FtdiPort>(UsbDevice::open(kondo::kVendorId, {}, o.serial), s);
    } catch (const UsbError& e) {
      note(e);
    }
  }
  try {
    return std::make_unique<FtdiPort>(UsbDevice::open(ftdi::kVendorId, kFtdiPids, o.serial), s);
  } catch (const UsbError& e) {
    note(e);
  }
  const std::uint16_t cp[1] = {cp210x::kProductCp210x};
  try {
    return std::make_unique<Cp210xPort>(UsbDevice::open(cp210x::kVendorId, cp, o.serial), s);
  } catch (const UsbError& e) {
    note(e);
  }
  throw UsbError(UsbError::Kind::NotFound, tried);
}

}  // namespace

std::string ensure_maestro_command_port(UsbDevice& d, bool configure, int t) {
  using maestro::SerialMode;
  auto read = [&](SerialMode* mode, bool* crc) {
    *mode = SerialMode(
        maestro::parse_u8_parameter(d.control(maestro::get_serial_mode(), t), "serial mode"));
    *crc = maestro::parse_u8_parameter(d.control(maestro::get_crc_enabled(), t), "CRC setting");
  };
  SerialMode mode;
  bool crc;
  read(&mode, &crc);
  const std::string found = "serial mode " + maestro::describe(mode) + (crc ? ", CRC on" : "");
  if (maestro::command_port_works(mode) && !crc) return found;
  if (!configure)
    throw Error(d.info().where() + ": the Maestro's " + found +
                " makes its Command Port (the virtual COM port maestro-serial uses) ignore "
                "commands (Maestro User's Guide 5.a). Set Serial mode to USB Dual Port" +
                (crc ? " and clear Enable CRC" : "") +
                " in the Maestro Control Center's Serial Settings tab or run `mimic devices "
                "--configure`; or use device=maestro, the native USB interface, which works in "
                "every serial mode");
  if (!maestro::command_port_works(mode))
    d.control(maestro::set_serial_mode(SerialMode::UsbDualPort), t);
  if (crc) d.control(maestro::set_crc_enabled(false), t);
  d.control(maestro::reinitialize(), t);
  std::this_thread::sleep_for(std::chrono::milliseconds(maestro::kReinitializeWaitMs));
  read(&mode, &crc);
  if (!maestro::command_port_works(mode) || crc)
    throw Error(d.info().where() + ": the Maestro did not take the setting: it still reads " +
                "serial mode " + maestro::describe(mode) + (crc ? ", CRC on" : ""));
  return found + "; set to serial mode " + maestro::describe(mode) + ", CRC off";
}

std::vector<std::string> configure_maestros(const std::string& serial, int timeout_ms) {
  std::vector<std::string> out;
  for (const UsbDeviceInfo& u : list_usb_devices(maestro::kVendorId)) {
    const auto m = maestro::model_for(u.product_id);
    if (!m || (!serial.empty() && u.serial != serial)) continue;
    const std::uint16_t pid[1] = {u.product_id};
    auto d = UsbDevice::open(maestro::kVendorId, pid, u.serial);
    out.push_back(std::string(m->name) + " " + (u.serial.empty() ? "-" : u.serial) + ": " +
                  ensure_maestro_command_port(*d, true, timeout_ms));
  }
  if (out.empty())
    throw UsbError(UsbError::Kind::NotFound,
                   "no Pololu Maestro (1ffb:0089..008c)" +
                       (serial.empty() ? std::string() : " with serial " + serial) + " attached");
  return out;
}

bool same_units(const std::string& profile_controller, const std::string& protocol) {
  auto family = [](const std::string& p) {
    if (p == "maestro-serial") return std::string("maestro");
    if (p == "ics") return std::string("rcb4");
    return p;
  };
  return protocol == "log" || profile_controller == "log" ||
         family(profile_controller) == family(protocol);
}

TargetEncoder encoder_for(const std::string& protocol) {
  if (protocol == "maestro") return encode_maestro;
  if (protocol == "maestro-serial") return encode_maestro_serial;
  if (protocol == "rcb1") return encode_rcb1;
  if (protocol == "rcb4") return encode_rcb4;
  if (protocol == "ics") return encode_ics;
  if (protocol == "dynamixel") return encode_dynamixel;
  throw Error("unknown servo protocol '" + protocol +
              "' (expected maestro, maestro-serial, rcb1, rcb4, ics or dynamixel)");
}

std::unique_ptr<ServoController> make_log_backend(const std::string& path,
                                                  const std::string& protocol, int channels) {
  return std::make_unique<LogBackend>(path, protocol, channels);
}

std::vector<DetectedController> detect_controllers() {
  std::vector<DetectedController> out;
  for (const UsbDeviceInfo& u : list_usb_devices()) {
    DetectedController d;
    d.usb = u;
    d.serial = u.serial;
    if (u.vendor_id == maestro::kVendorId) {
      const auto m = maestro::model_for(u.product_id);
      if (!m) continue;
      d.device = "maestro";
      d.model = std::string("Pololu ") + m->name;
      d.channels = m->channels;
    } else if (u.vendor_id == kondo::kVendorId) {
      d.device = u.product_id == kondo::kProductRcb4Cable ? "rcb4" : "rcb1|rcb4|ics";
      d.model = u.product_id == kondo::kProductRcb4Cable   ? "Kondo RCB-4 cable (FTDI)"
                : u.product_id == kondo::kProductDualUsbHs ? "Kondo Dual USB Adapter HS (FTDI)"
                                                           : "Kondo USB adapter (FTDI)";
    } else if (u.vendor_id == ftdi::kVendorId &&
               std::find(std::begin(kFtdiPids), std::end(kFtdiPids), u.product_id) !=
                   std::end(kFtdiPids)) {
      d.device = u.product_id == ftdi::kProductFt232h ? "dynamixel" : "rcb1|rcb4|ics|dynamixel";
      d.model =
          u.product_id == ftdi::kProductFt232h ? "FTDI FT232H (Robotis U2D2?)" : "FTDI USB-serial";
    } else if (u.vendor_id == cp210x::kVendorId && u.product_id == cp210x::kProductCp210x) {
      d.device = "rcb1|rcb4|ics|dynamixel";
      d.model = "Silicon Labs CP210x USB-serial";
    } else {
      continue;
    }
    if (!u.product.empty()) d.model += " \"" + u.product + "\"";
    out.push_back(d);
  }
  return out;
}

std::unique_ptr<ServoController> open_for_profile(OpenOptions o, const std::string& controller,
                                                  const std::string& file) {
  o.log_protocol = controller == "log" ? "maestro" : controller;
  auto device = open_controller(o);
  if (!same_units(controller, device->protocol()))
    throw Error("profile " + file + " is written for controller '" + controller +
                "' but the device speaks '" + device->protocol() +
                "': its units would be wrong (use a profile for this controller)");
  return device;
}

std::unique_ptr<ServoController> open_controller(const OpenOptions& o) {
  std::string dev = o.device;
  if (dev == "log") return make_log_backend(o.log_location, o.log_protocol, o.channels);
  if (dev == "auto") {
    std::string seen;
    for (const DetectedController& d : detect_controllers()) {
      if (!o.serial.empty() && d.serial != o.serial) continue;
      if (d.device == "maestro" || d.device == "rcb4" || d.device == "dynamixel") {
        dev = d.device;
        break;
      }
      seen += (seen.empty() ? "" : ", ") + d.model + " (" + d.usb.where() + ")";
    }
    if (dev == "auto")
      throw UsbError(
          UsbError::Kind::NotFound,
          "device=auto found no Maestro, RCB-4 cable or U2D2" +
              (seen.empty() ? std::string()
                            : "; found " + seen + ": set device= to the protocol behind it") +
              " (see `mimic devices`)");
  }
  SerialSettings s;
  s.timeout_ms = o.timeout_ms;
  if (dev == "maestro") {
    auto d = UsbDevice::open(maestro::kVendorId, kMaestroPids, o.serial);
    const auto m = *maestro::model_for(d->info().product_id);
    return std::make_unique<MaestroUsb>(std::move(d), m, o.timeout_ms);
  }
  if (dev == "maestro-serial") {
    auto d = UsbDevice::open(maestro::kVendorId, kMaestroPids, o.serial);
    const auto m = *maestro::model_for(d->info().product_id);
    const std::string found = ensure_maestro_command_port(*d, o.configure, o.timeout_ms);
    const std::size_t set = found.find("; set to ");
    s.baud = o.baud ? o.baud : 115200;
    return std::make_unique<MaestroSerial>(std::make_unique<CdcAcmPort>(std::move(d), s), m,
                                           o.timeout_ms,
                                           set == std::string::npos ? "" : "was " + found);
  }
  if (dev == "rcb1" || dev == "rcb4" || dev == "ics") {
    s.baud = o.baud ? o.baud : 115200;
    s.format = dev == "rcb1" ? ftdi::k8N1 : ftdi::k8E1;
    auto port = open_serial(o, false, s);
    if (dev == "rcb1") return std::make_unique<Rcb1>(std::move(port), o.timeout_ms);
    if (dev == "rcb4") return std::make_unique<Rcb4>(std::move(port), o.timeout_ms);
    return std::make_unique<Ics>(std::move(port), o.timeout_ms, s.baud);
  }
  if (dev == "dynamixel") {
    s.baud = o.baud ? o.baud : 57600;
    s.format = ftdi::k8N1;
    return std::make_unique<Dynamixel>(open_serial(o, true, s), o.timeout_ms);
  }
  throw Error("unknown device '" + dev +
              "' (expected log, maestro, maestro-serial, rcb1, rcb4, ics, dynamixel or auto)");
}

}  // namespace mimic::hw
