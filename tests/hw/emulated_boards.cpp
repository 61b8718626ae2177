#include "emulated_boards.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace mimic::test {

namespace {
void put16(Bytes& b, unsigned v) {
  b.push_back(std::uint8_t(v));
  b.push_back(std::uint8_t(v >> 8));
}
std::uint16_t get16(std::span<const std::uint8_t> b, std::size_t at) {
  return std::uint16_t(b[at] | b[at + 1] << 8);
}
unsigned byte_sum(std::span<const std::uint8_t> b) {
  unsigned s = 0;
  for (std::uint8_t c : b) s += c;
  return s;
}
}  // namespace

// ---- Maestro ------------------------------------------------------------------------------------

MaestroModel::MaestroModel(std::uint16_t pid, int channels, std::string serial)
    : target(std::size_t(channels), 0),
      position(std::size_t(channels), 0),
      speed(std::size_t(channels), 0),
      accel(std::size_t(channels), 0),
      pid_(pid),
      channels_(channels),
      serial_(std::move(serial)) {
  params[3] = 2;  // serial mode: UART, detect baud rate (factory default)
  params[8] = 0;  // CRC off
  params[6] = 0;  // serial timeout off
  reinit();
}

void MaestroModel::reinit() {
  serial_mode = std::uint8_t(params[3]);
  crc_enabled = params[8] != 0;
  pending_.clear();
}

std::uint16_t MaestroModel::serial_timeout() const {
  const auto it = params.find(6);
  return it == params.end() ? 0 : it->second;
}

void MaestroModel::check_timeout() {
  using namespace std::chrono;
  const auto now = steady_clock::now();
  const std::uint16_t t = serial_timeout();
  if (t && now - last_command_ > milliseconds(10 * t)) {
    errors |= 0x20;  // serial timeout; the servos go to their error setting: off
    std::fill(target.begin(), target.end(), 0);
    std::fill(position.begin(), position.end(), 0);
  }
  last_command_ = now;
}

void MaestroModel::command(std::uint16_t ch, std::uint16_t v) {
  target[ch] = v;
  position[ch] = v;
  history.push_back({ch, v});
}

Bytes MaestroModel::descriptors() const {
  return mimic::test::descriptors(0x1FFB, pid_,
                                  {{0x02, 0x02, 0x01, {{0x81, 3, 8}}},  // Command Port
                                   {0x0A, 0x00, 0x00, {{0x82, 2, 64}, {0x02, 2, 64}}},
                                   {0x02, 0x02, 0x01, {{0x83, 3, 8}}},  // TTL Port
                                   {0x0A, 0x00, 0x00, {{0x84, 2, 64}, {0x04, 2, 64}}},
                                   {0xFF, 0x00, 0x00, {}}});  // native
}
std::vector<std::string> MaestroModel::strings() const {
  return {"Pololu Corporation", "Pololu Maestro", serial_};
}

std::optional<Bytes> MaestroModel::control(const Setup& s, std::span<const std::uint8_t> out) {
  // CDC-ACM class requests to the ports' communication interfaces.
  if (s.request_type == 0x21 || s.request_type == 0xA1) {
    cdc_requests.push_back(s);
    if (s.request == 0x20) {
      line_coding.assign(out.begin(), out.end());
      return Bytes{};
    }
    if (s.request == 0x21) return line_coding.empty() ? Bytes(7, 0) : line_coding;
    if (s.request == 0x22) return Bytes{};
    return std::nullopt;
  }
  requests.push_back({s, Bytes(out.begin(), out.end())});
  check_timeout();
  const bool micro = channels_ == 6;
  auto status = [&](std::size_t ch, Bytes& b) {
    put16(b, position[ch]);
    put16(b, target[ch]);
    put16(b, speed[ch]);
    b.push_back(std::uint8_t(accel[ch]));
  };
  auto shorten = [&](Bytes b) {
    if (short_replies) b.resize(b.size() / 2);
    return b;
  };
  if (s.request_type == 0x40) {
    switch (s.request) {
      case 0x85:  // SET_TARGET
        if (s.index >= channels_) return std::nullopt;
        command(s.index, s.value);
        return Bytes{};
      case 0x84: {  // SET_SERVO_VARIABLE: speed, or acceleration with bit 7 of the index
        const int ch = s.index & 0x7F;
        if (ch >= channels_) return std::nullopt;
        (s.index & 0x80 ? accel : speed)[std::size_t(ch)] = s.value;
        return Bytes{};
      }
      case 0x86:  // CLEAR_ERRORS
        errors = 0;
        return Bytes{};
      case 0x82: {  // SET_PARAMETER: wIndex = bytes << 8 | parameter
        const int bytes = s.index >> 8;
        if (bytes != 1 && bytes != 2) return std::nullopt;
        params[std::uint8_t(s.index)] = bytes == 1 ? (s.value & 0xFF) : s.value;
        return Bytes{};
      }
      case 0x90:  // REINITIALIZE
        ++reinitialized;
        reinit();
        return Bytes{};
      default:
        return std::nullopt;
    }
  }
  if (s.request_type == 0xC0) {
    switch (s.request) {
      case 0x81: {  // GET_PARAMETER: wIndex = parameter, wLength = its size
        const auto it = params.find(std::uint8_t(s.index));
        const std::uint16_t v = it == params.end() ? 0 : it->second;
        Bytes b{std::uint8_t(v)};
        if (s.length >= 2) b.push_back(std::uint8_t(v >> 8));
        return shorten(b);
      }
      case 0x83: {  // GET_VARIABLES
        Bytes b(98, 0);
        b[2] = std::uint8_t(errors), b[3] = std::uint8_t(errors >> 8);
        if (micro)
          for (std::size_t c = 0; c < std::size_t(channels_); ++c) status(c, b);
        return shorten(b);
      }
      case 0x87: {  // GET_SERVO_SETTINGS (Mini only)
        if (micro) return std::nullopt;
        Bytes b;
        for (std::size_t c = 0; c < std::size_t(channels_); ++c) status(c, b);
        return shorten(b);
      }
      default:
        return std::nullopt;
    }
  }
  return std::nullopt;
}

void MaestroModel::bulk_out(std::uint8_t ep, std::span<const std::uint8_t> data) {
  if (ep != 0x02) return;  // the TTL Port goes to the TX line
  command_port.insert(command_port.end(), data.begin(), data.end());
  if (serial_mode >= 2) return;  // UART modes: "bytes sent from the Command Port will be ignored"
  if (crc_enabled) {
    errors |= 0x08;  // a command without its CRC byte
    return;
  }
  pending_.insert(pending_.end(), data.begin(), data.end());
  for (;;) {
    if (pending_.empty()) return;
    const std::uint8_t c = pending_[0];
    std::size_t need = 1;
    if (c == 0x84 || c == 0x87 || c == 0x89)
      need = 4;
    else if (c == 0x90)
      need = 2;
    else if (c == 0x9F)
      need = pending_.size() >= 2 ? 3 + 2 * std::size_t(pending_[1]) : 2;
    else if (c != 0xA1 && c != 0xA2 && c != 0x93)
      errors |= 0x10;  // serial protocol error: not a command byte
    if (pending_.size() < need) return;
    check_timeout();
    const std::span<const std::uint8_t> p(pending_.data(), need);
    if (c == 0x84 && p[1] < channels_) command(p[1], std::uint16_t(p[2] | p[3] << 7));
    if (c == 0x87 && p[1] < channels_) speed[p[1]] = std::uint16_t(p[2] | p[3] << 7);
    if (c == 0x89 && p[1] < channels_) accel[p[1]] = std::uint16_t(p[2] | p[3] << 7);
    if (c == 0x9F && channels_ > 6)
      for (std::size_t k = 0; k < p[1] && p[2] + k < std::size_t(channels_); ++k)
        command(std::uint16_t(p[2] + k), std::uint16_t(p[3 + 2 * k] | p[4 + 2 * k] << 7));
    if (c == 0x90) put16(reply_, p[1] < channels_ ? position[p[1]] : 0);
    if (c == 0x93) reply_.push_back(0);  // nothing moves in the emulator
    if (c == 0xA1) {
      put16(reply_, errors);
      errors = 0;
    }
    pending_.erase(pending_.begin(), pending_.begin() + long(need));
  }
}

std::optional<Bytes> MaestroModel::bulk_in(std::uint8_t ep, std::size_t max_len) {
  if (ep != 0x82 || reply_.empty()) return std::nullopt;
  const std::size_t n = std::min(max_len, reply_.size());
  Bytes out(reply_.begin(), reply_.begin() + long(n));
  reply_.erase(reply_.begin(), reply_.begin() + long(n));
  return out;
}

// ---- Lines and buses ----------------------------------------------------------------------------

std::string describe(const Line& l) {
  char b[64];
  std::snprintf(b, sizeof b, "%.0f %d%c%s", l.baud, l.bits, l.parity,
                l.stop == 15  ? "1.5"
                : l.stop == 2 ? "2"
                              : "1");
  return b;
}

Bytes SerialBus::feed(std::span<const std::uint8_t> bytes, const Line& line) {
  wire.insert(wire.end(), bytes.begin(), bytes.end());
  const Line want = listens_at();
  const bool heard = line.bits == want.bits && line.parity == want.parity &&
                     line.stop == want.stop && std::abs(line.baud - want.baud) <= 0.03 * want.baud;
  if (!heard) ++misheard;
  return on_bytes(bytes, heard);
}

Bytes SerialBus::mangle(Bytes r) const {
  switch (reply) {
    case Reply::Normal:
      return r;
    case Reply::Silent:
      return {};
    case Reply::Short:
      r.resize(r.size() / 2);
      return r;
    case Reply::Garbage:
      for (auto& b : r) b = std::uint8_t(b ^ 0x5A);
      r.resize(std::max<std::size_t>(r.size(), 20), 0xA5);
      return r;
  }
  return r;
}

// ---- FTDI ---------------------------------------------------------------------------------------

FtdiModel::FtdiModel(std::uint16_t vid, std::uint16_t pid, std::uint16_t bcd, std::string serial,
                     std::shared_ptr<SerialBus> b)
    : bus(std::move(b)), vid_(vid), pid_(pid), bcd_(bcd), serial_(std::move(serial)) {
  line = {9600, 8, 'N', 1};  // before any request (emulator's choice)
}

bool FtdiModel::h_type() const {
  return bcd_ == kBcdFt2232h || bcd_ == kBcdFt4232h || bcd_ == kBcdFt232h;
}

int FtdiModel::ports() const {
  if (bcd_ == kBcdFt4232h) return 4;
  return bcd_ == kBcdFt2232c || bcd_ == kBcdFt2232h ? 2 : 1;
}

Bytes FtdiModel::descriptors() const {
  std::vector<InterfaceDesc> itf;
  const auto mp = std::uint16_t(packet());
  for (int p = 0; p < ports(); ++p)
    itf.push_back({0xFF,
                   0xFF,
                   0xFF,
                   {{std::uint8_t(0x81 + 2 * p), 2, mp}, {std::uint8_t(0x02 + 2 * p), 2, mp}}});
  return mimic::test::descriptors(DeviceDesc{vid_, pid_, bcd_, !serial_.empty()}, itf);
}

std::vector<std::string> FtdiModel::strings() const {
  const char* product = bcd_ == kBcdFt232h    ? "FT232H"
                        : bcd_ == kBcdFt2232c ? "Dual RS232"
                        : bcd_ == kBcdFt2232h ? "Dual RS232-HS"
                        : bcd_ == kBcdFt4232h ? "Quad RS232-HS"
                        : bcd_ == kBcdFtX     ? "FT230X Basic UART"
                                              : "FT232R USB UART";
  return {"FTDI", product, serial_};
}

std::optional<Bytes> FtdiModel::control(const Setup& s, std::span<const std::uint8_t>) {
  if (s.request_type != 0x40) return std::nullopt;
  requests.push_back(s);
  switch (s.request) {
    case 0x00:  // SIO_RESET: 0 reset, 1 flush host-to-device, 2 flush device-to-host (TCIFLUSH)
      if (s.value == 0 || s.value == 2) rx.clear();
      return Bytes{};
    case 0x03: {  // SET_BAUDRATE
      const int n = s.value & 0x3FFF;
      int code = (s.value >> 14) & 3;
      double clock = 3e6;
      if (h_type()) {
        code |= ((s.index >> 8) & 1) << 2;
        if (s.index & 0x200) clock = 12e6;
      } else if (bcd_ != kBcdAm) {
        code |= (s.index & 1) << 2;
      }
      static const double kFrac[8] = {0, 0.5, 0.25, 0.125, 0.375, 0.625, 0.75, 0.875};
      const double frac = kFrac[code];
      line.baud = n == 0 && frac == 0   ? clock
                  : n == 1 && frac == 0 ? clock / 1.5
                                        : clock / (n + frac);
      return Bytes{};
    }
    case 0x04: {  // SET_DATA: bits | parity << 8 | stop << 11
      static const char kParity[5] = {'N', 'O', 'E', 'M', 'S'};
      const int par = (s.value >> 8) & 7, stop = (s.value >> 11) & 3;
      if (par > 4 || stop > 2) return std::nullopt;
      line.bits = s.value & 0xFF;
      line.parity = kParity[par];
      line.stop = stop == 0 ? 1 : stop == 1 ? 15 : 2;
      return Bytes{};
    }
    case 0x09:  // SET_LATENCY_TIMER
      latency = s.value & 0xFF;
      return Bytes{};
    case 0x01:
    case 0x02:
    case 0x0B:
      return Bytes{};  // modem control, flow control, bitmode
    default:
      return std::nullopt;
  }
}

void FtdiModel::bulk_out(std::uint8_t ep, std::span<const std::uint8_t> data) {
  if (ep != 0x02) return;  // port A only has a bus
  const Bytes r = bus->feed(data, line);
  rx.insert(rx.end(), r.begin(), r.end());
}

std::optional<Bytes> FtdiModel::bulk_in(std::uint8_t ep, std::size_t max_len) {
  if (ep != 0x81 || rx.empty()) return std::nullopt;
  const std::size_t mp = packet();
  Bytes out;
  while (!rx.empty() && out.size() + 3 <= max_len) {
    const std::size_t n = std::min<std::size_t>({rx.size(), mp - 2, max_len - out.size() - 2});
    out.push_back(0x01);  // modem status
    out.push_back(0x60);  // line status: transmitter empty
    out.insert(out.end(), rx.begin(), rx.begin() + long(n));
    rx.erase(rx.begin(), rx.begin() + long(n));
    if (n < mp - 2) break;  // a short packet ends the transfer
  }
  return out;
}

// ---- CP210x -------------------------------------------------------------------------------------

namespace {
// AN205 Table 1: requests from `low` to `high` run at `rate` (CP2101/2/3).
struct An205Range {
  std::uint32_t low, high, rate;
};
constexpr An205Range kAn205Table1[] = {
    {0, 300, 300},
    {301, 600, 600},
    {601, 1200, 1200},
    {1201, 1800, 1800},
    {1801, 2400, 2400},
    {2401, 4000, 4000},
    {4001, 4803, 4800},
    {4804, 7207, 7200},
    {7208, 9612, 9600},
    {9613, 14428, 14400},
    {14429, 16062, 16000},
    {16063, 19250, 19200},
    {19251, 28912, 28800},
    {28913, 38601, 38400},
    {38602, 51558, 51200},
    {51559, 56280, 56000},
    {56281, 58053, 57600},
    {58054, 64111, 64000},
    {64112, 77608, 76800},
    {77609, 117028, 115200},
    {117029, 129347, 128000},
    {129348, 156868, 153600},
    {156869, 237832, 230400},
    {237833, 254234, 250000},
    {254235, 273066, 256000},
    {273067, 491520, 460800},
    {491521, 567138, 500000},
    {567139, 670254, 576000},
    {670255, 1053257, 921600},
};
}  // namespace

Cp210xModel::Cp210xModel(std::string serial, std::shared_ptr<SerialBus> b, std::uint8_t part)
    : bus(std::move(b)), serial_(std::move(serial)), part_(part) {
  line = {9600, 8, 'N', 1};
}

Bytes Cp210xModel::descriptors() const {
  return mimic::test::descriptors(0x10C4, 0xEA60,
                                  {{0xFF, 0x00, 0x00, {{0x81, 2, 64}, {0x01, 2, 64}}}});
}
std::vector<std::string> Cp210xModel::strings() const {
  return {"Silicon Labs", "CP2102 USB to UART Bridge Controller", serial_};
}

std::optional<Bytes> Cp210xModel::control(const Setup& s, std::span<const std::uint8_t> out) {
  if (s.request_type == 0xC0 && s.request == 0xFF && s.value == 0x370B) {  // GET_PARTNUM
    requests.push_back(s);
    if (!answers_partnum) return std::nullopt;
    return Bytes{part_};
  }
  if ((s.request_type != 0x41 && s.request_type != 0xC1) || s.index != 0) return std::nullopt;
  requests.push_back(s);
  switch (s.request) {
    case 0x00:  // IFC_ENABLE
      enabled = s.value == 1;
      return Bytes{};
    case 0x03: {  // SET_LINE_CTL: stop bits 0-3, parity 4-7, data bits 8-15
      static const char kParity[5] = {'N', 'O', 'E', 'M', 'S'};
      const int stop = s.value & 0xF, par = (s.value >> 4) & 0xF;
      if (stop > 2 || par > 4) return std::nullopt;
      line.bits = s.value >> 8;
      line.parity = kParity[par];
      line.stop = stop == 0 ? 1 : stop == 1 ? 15 : 2;
      return Bytes{};
    }
    case 0x12:  // PURGE
      if (s.value & 0x0A) rx.clear();
      return Bytes{};
    case 0x1E: {  // SET_BAUDRATE
      if (out.size() != 4) return std::nullopt;
      baud_data.assign(out.begin(), out.end());
      requested = std::uint32_t(out[0] | out[1] << 8 | out[2] << 16 | std::uint32_t(out[3]) << 24);
      if (part_ == 0x04 || part_ >= 0x20) {  // CP2104, CP2102N: 48 MHz / (2 prescale div)
        const double prescale = requested <= 365 ? 4 : 1;
        const double div = std::round(48e6 / (2 * prescale * requested));
        line.baud = std::round(48e6 / (2 * prescale * div));
      } else {
        line.baud = 921600;  // above 1053257: undefined in AN205 (emulator's choice)
        for (const An205Range& r : kAn205Table1)
          if (requested >= r.low && requested <= r.high) line.baud = r.rate;
      }
      return Bytes{};
    }
    case 0x1D: {  // GET_BAUDRATE
      const auto v = reports_request ? requested : std::uint32_t(line.baud);
      return Bytes{std::uint8_t(v), std::uint8_t(v >> 8), std::uint8_t(v >> 16),
                   std::uint8_t(v >> 24)};
    }
    default:
      return std::nullopt;  // STALL
  }
}

void Cp210xModel::bulk_out(std::uint8_t ep, std::span<const std::uint8_t> data) {
  if (ep != 0x01 || !enabled) return;
  const Bytes r = bus->feed(data, line);
  rx.insert(rx.end(), r.begin(), r.end());
}

std::optional<Bytes> Cp210xModel::bulk_in(std::uint8_t ep, std::size_t max_len) {
  if (ep != 0x81 || rx.empty() || !enabled) return std::nullopt;
  const std::size_t n = std::min(max_len, rx.size());
  Bytes out(rx.begin(), rx.begin() + long(n));
  rx.erase(rx.begin(), rx.begin() + long(n));
  return out;
}

// ---- Kondo RCB-1 --------------------------------------------------------------------------------

Rcb1Bus::Rcb1Bus() { std::memset(pos, 90, sizeof pos); }

Bytes Rcb1Bus::on_bytes(std::span<const std::uint8_t> bytes, bool heard) {
  if (!heard) return {};
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
  Bytes reply;
  auto ck = [](std::span<const std::uint8_t> b) { return std::uint8_t(byte_sum(b) & 0x7F); };
  for (;;) {
    if (buf_.empty()) break;
    const std::size_t need = buf_[0] == 0xFD ? 16 : buf_[0] == 0xFC ? 3 : 1;
    if (buf_.size() < need) break;
    const std::span<const std::uint8_t> p(buf_.data(), need);
    const bool ok = need > 1 && ck(p.first(need - 1)) == p[need - 1];
    if (ok && buf_[0] == 0xFD && buf_[1] < 2) {
      for (int i = 0; i < 12; ++i)
        if (buf_[std::size_t(3 + i)] != 255) pos[buf_[1]][i] = buf_[std::size_t(3 + i)];
      reply.push_back(buf_[1]);  // "ID ACK"
      reply.push_back(0x06);
    } else if (ok && buf_[0] == 0xFC && buf_[1] < 2) {
      Bytes r{buf_[1]};  // ID, 12 positions, checksum
      for (int i = 0; i < 12; ++i) r.push_back(pos[buf_[1]][i]);
      r.push_back(ck(r));
      reply.insert(reply.end(), r.begin(), r.end());
    }
    buf_.erase(buf_.begin(), buf_.begin() + long(need));
  }
  return mangle(reply);
}

// ---- Kondo RCB-4 --------------------------------------------------------------------------------

Rcb4Bus::Rcb4Bus() = default;

Bytes Rcb4Bus::ram() const {
  Bytes r(0x0490, 0);
  for (int n = 0; n < kNumbers; ++n) {
    const unsigned rec = 0x0090 + 20 * unsigned(n);
    const unsigned entry = servo[std::size_t(n)].assigned ? rec : 0xFFFF;
    r[0x0044 + 2 * std::size_t(n)] = std::uint8_t(entry);
    r[0x0045 + 2 * std::size_t(n)] = std::uint8_t(entry >> 8);
    const Servo& s = servo[std::size_t(n)];
    r[rec + 1] = std::uint8_t(n / 2);  // the ICS ID (number = 2 x ID + port)
    r[rec + 2] = std::uint8_t(s.trim), r[rec + 3] = std::uint8_t(std::uint16_t(s.trim) >> 8);
    r[rec + 4] = std::uint8_t(s.measured), r[rec + 5] = std::uint8_t(s.measured >> 8);
    r[rec + 6] = std::uint8_t(s.reference), r[rec + 7] = std::uint8_t(s.reference >> 8);
    r[rec + 14] = r[rec + 15] = 0xFF, r[rec + 16] = 0x01;
    r[rec + 17] = r[rec + 18] = 0xFF, r[rec + 19] = 0x01;
  }
  return r;
}

Bytes Rcb4Bus::on_bytes(std::span<const std::uint8_t> bytes, bool heard) {
  if (!heard) return {};
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
  Bytes reply;
  auto answer = [&](Bytes r) {
    r.push_back(std::uint8_t(byte_sum(r) & 0xFF));
    reply.insert(reply.end(), r.begin(), r.end());
  };
  while (!buf_.empty()) {
    const std::size_t n = buf_[0];
    if (n < 3) {  // not a length byte: resync
      buf_.erase(buf_.begin());
      continue;
    }
    if (buf_.size() < n) break;
    const Bytes p(buf_.begin(), buf_.begin() + long(n));
    buf_.erase(buf_.begin(), buf_.begin() + long(n));
    if ((byte_sum(std::span(p).first(n - 1)) & 0xFF) != p[n - 1]) continue;  // no answer
    packets.push_back(p);
    if (nak_next > 0) {
      --nak_next;
      answer({0x04, 0x01, 0x15});  // refused, not carried out
      continue;
    }
    const std::uint8_t op = p[1];
    if (op == 0xFE && n == 4 && p[2] == 0x06) {
      answer({0x04, 0xFE, 0x06});
    } else if (op == 0x10 && n >= 9) {
      std::vector<int> numbers;
      for (int i = 0; i < 40; ++i)
        if (p[2 + std::size_t(i / 8)] >> (i % 8) & 1) numbers.push_back(i);
      if (n != 9 + 2 * numbers.size()) continue;
      for (std::size_t k = 0; k < numbers.size(); ++k) {
        const int id = numbers[k];
        if (id >= kNumbers || !servo[std::size_t(id)].assigned) continue;
        Servo& s = servo[std::size_t(id)];
        const std::uint16_t v = get16(p, 8 + 2 * k);
        if (v == 0x7FFF)
          s.reference = s.measured;  // servo ON where the horn is
        else if (v == 0x8000)
          s.reference = 0x8000;  // OFF
        else if (s.reference != 0x8000)
          s.reference = s.measured = v;  // from OFF the board does not move
      }
      answer({0x04, 0x10, 0x06});
    } else if (op == 0x00 && n == 10 && p[2] == 0x20) {  // MOV RAM -> COM
      const std::size_t addr = get16(p, 6), size = p[8];
      const Bytes r = ram();
      if (addr + size > r.size()) continue;
      Bytes out{std::uint8_t(size + 3), 0x00};
      out.insert(out.end(), r.begin() + long(addr), r.begin() + long(addr + size));
      answer(out);
    }
  }
  return mangle(reply);
}

// ---- Kondo ICS ----------------------------------------------------------------------------------

IcsBus::IcsBus() {
  for (auto& p : pos) p = 7500;
  for (int i = 0; i < 32; ++i) present.insert(i);
}

Bytes IcsBus::on_bytes(std::span<const std::uint8_t> bytes, bool heard) {
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
  Bytes reply;
  while (!buf_.empty()) {
    const std::uint8_t c = buf_[0];
    if ((c & 0xE0) != 0x80) {  // not a position command: looped back, nobody answers
      reply.push_back(c);
      buf_.erase(buf_.begin());
      continue;
    }
    if (buf_.size() < 3) break;
    const Bytes cmd(buf_.begin(), buf_.begin() + 3);
    buf_.erase(buf_.begin(), buf_.begin() + 3);
    reply.insert(reply.end(), cmd.begin(), cmd.end());  // the loopback
    const int id = c & 0x1F;
    if (!heard || !present.count(id)) continue;
    const std::uint8_t r_cmd = id == 0 && baud == 115200 ? 0x80 : std::uint8_t(c & 0x7F);
    const Bytes r{r_cmd, std::uint8_t(pos[id] >> 7 & 0x7F), std::uint8_t(pos[id] & 0x7F)};
    const Bytes m = mangle(r);
    reply.insert(reply.end(), m.begin(), m.end());
    const std::uint16_t v = std::uint16_t(cmd[1] << 7 | cmd[2]);
    if (v == 0) {
      free[id] = true;
    } else {
      pos[id] = v;
      free[id] = false;
    }
  }
  return reply;
}

// ---- Robotis Dynamixel --------------------------------------------------------------------------

namespace {
// CRC-16 of the e-Manual (polynomial 0x8005, initial 0), table driven.
std::uint16_t dxl_crc(std::span<const std::uint8_t> data) {
  static const auto table = [] {
    std::array<std::uint16_t, 256> t{};
    for (unsigned i = 0; i < 256; ++i) {
      unsigned c = i << 8;
      for (int k = 0; k < 8; ++k) c = (c & 0x8000) ? (c << 1) ^ 0x8005 : c << 1;
      t[i] = std::uint16_t(c);
    }
    return t;
  }();
  std::uint16_t crc = 0;
  for (std::uint8_t b : data) crc = std::uint16_t((crc << 8) ^ table[((crc >> 8) ^ b) & 0xFF]);
  return crc;
}
}  // namespace

DynamixelBus::DynamixelBus(std::vector<int> i) : ids(std::move(i)) {
  for (int id : ids) {
    std::uint8_t* t = servo[id].table;
    t[0] = 0x06, t[1] = 0x04;  // model number 1030
    t[6] = 0x26;               // firmware 38
    t[7] = std::uint8_t(id);
    set_present(id, 2048);
  }
}

void DynamixelBus::set_present(int id, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) servo[id].table[132 + k] = std::uint8_t(v >> (8 * k));
}

void DynamixelBus::watchdogs() {
  const auto now = std::chrono::steady_clock::now();
  for (int id : ids) {
    Servo& s = servo[id];
    const std::uint8_t w = s.table[98];
    if (s.tripped || w == 0 || w > 127) continue;
    if (now - s.last_rx <= std::chrono::milliseconds(20 * w)) continue;
    s.tripped = true;
    s.table[98] = 0xFF;
    std::memcpy(s.table + 116, s.table + 132, 4);  // stopped where it was
    std::memset(s.table + 108, 0, 8);              // profile acceleration and velocity: 0
  }
}

Bytes DynamixelBus::status(std::uint8_t id, std::uint8_t error, const Bytes& params) const {
  Bytes body{0x55, error};
  body.insert(body.end(), params.begin(), params.end());
  Bytes stuffed;  // FF FF FD -> FF FF FD FD
  for (std::uint8_t b : body) {
    stuffed.push_back(b);
    const std::size_t k = stuffed.size();
    if (k >= 3 && stuffed[k - 3] == 0xFF && stuffed[k - 2] == 0xFF && stuffed[k - 1] == 0xFD)
      stuffed.push_back(0xFD);
  }
  Bytes p{0xFF, 0xFF, 0xFD, 0x00, id};
  put16(p, unsigned(stuffed.size() + 2));
  p.insert(p.end(), stuffed.begin(), stuffed.end());
  put16(p, dxl_crc(p));
  Bytes out = junk;
  out.insert(out.end(), p.begin(), p.end());
  return mangle(out);
}

Bytes DynamixelBus::on_bytes(std::span<const std::uint8_t> bytes, bool heard) {
  if (!heard) return {};
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
  Bytes reply;
  auto emit = [&](const Bytes& b) { reply.insert(reply.end(), b.begin(), b.end()); };
  for (;;) {
    // Resync on the header.
    std::size_t at = 0;
    while (at + 4 <= buf_.size() &&
           !(buf_[at] == 0xFF && buf_[at + 1] == 0xFF && buf_[at + 2] == 0xFD && buf_[at + 3] == 0))
      ++at;
    buf_.erase(buf_.begin(), buf_.begin() + long(std::min(at, buf_.size())));
    if (buf_.size() < 10) break;
    const std::size_t len = get16(buf_, 5);
    if (buf_.size() < 7 + len) break;
    const Bytes p(buf_.begin(), buf_.begin() + long(7 + len));
    buf_.erase(buf_.begin(), buf_.begin() + long(7 + len));
    ++packets;
    if (len < 3 || dxl_crc(std::span(p).first(p.size() - 2)) != get16(p, p.size() - 2)) continue;
    Bytes payload;  // FF FF FD FD -> FF FF FD
    for (std::size_t k = 7; k < p.size() - 2; ++k) {
      payload.push_back(p[k]);
      const std::size_t q = payload.size();
      if (q >= 3 && payload[q - 3] == 0xFF && payload[q - 2] == 0xFF && payload[q - 1] == 0xFD &&
          k + 1 < p.size() - 2 && p[k + 1] == 0xFD)
        ++k;
    }
    watchdogs();
    const std::uint8_t id = p[4];
    const auto now = std::chrono::steady_clock::now();
    if (id == 0xFE)
      for (int i : ids) servo[i].last_rx = now;
    else if (id < 253)
      servo[id].last_rx = now;
    const bool known = std::find(ids.begin(), ids.end(), id) != ids.end();
    const std::uint8_t inst = payload[0];
    // A write of `data` at `a` by a servo; returns the status error (0 = done).
    auto write = [&](int sid, std::size_t a, std::span<const std::uint8_t> data) -> std::uint8_t {
      Servo& s = servo[sid];
      if (a + data.size() > 256) return 0x07;  // access error
      const bool goal = a < 120 && a + data.size() > 100;
      if (s.tripped && goal) return 0x04;  // goal values read-only: Range Error
      if (a <= 98 && a + data.size() > 98) {
        const std::uint8_t w = data[98 - a];
        if (s.tripped && w != 0) return 0x04;  // only 0 clears the trip (emulator's choice)
        if (s.tripped) s.tripped = false;
        s.last_rx = now;
      }
      const bool was_on = s.table[64] != 0;
      std::memcpy(s.table + a, data.data(), data.size());
      if (s.table[64] && !was_on)
        std::memcpy(s.table + 116, s.table + 132, 4);  // torque on: it holds where it is
      else if (s.table[64] && a < 120 && a + data.size() > 116)
        std::memcpy(s.table + 132, s.table + 116, 4);  // it moves to the goal at once
      return 0;
    };
    if (inst == 0x01 && known) {
      emit(status(id, 0, {servo[id].table[0], servo[id].table[1], servo[id].table[6]}));
    } else if (inst == 0x02 && known && payload.size() >= 5) {
      const std::size_t a = get16(payload, 1), n = get16(payload, 3);
      if (a + n > 256) {
        emit(status(id, 0x07, {}));
      } else {
        emit(status(id, 0, Bytes(servo[id].table + a, servo[id].table + a + n)));
      }
    } else if (inst == 0x03 && known && payload.size() >= 3) {
      const std::uint8_t e = write(id, get16(payload, 1), std::span(payload).subspan(3));
      emit(status(id, e, {}));
    } else if (inst == 0x83 && payload.size() >= 5) {  // sync write: no status
      const std::size_t a = get16(payload, 1), n = get16(payload, 3);
      for (std::size_t k = 5; n && k + 1 + n <= payload.size(); k += 1 + n) {
        const std::uint8_t sid = payload[k];
        if (std::find(ids.begin(), ids.end(), sid) == ids.end()) continue;
        servo[sid].last_rx = now;
        write(sid, a, std::span(payload).subspan(k + 1, n));
      }
    } else if (inst == 0x82 && payload.size() >= 5) {  // sync read: statuses in ID order given
      const std::size_t a = get16(payload, 1), n = get16(payload, 3);
      for (std::size_t k = 5; k < payload.size(); ++k) {
        const std::uint8_t sid = payload[k];
        if (std::find(ids.begin(), ids.end(), sid) == ids.end() || a + n > 256) continue;
        servo[sid].last_rx = now;
        emit(status(sid, 0, Bytes(servo[sid].table + a, servo[sid].table + a + n)));
      }
    }
  }
  return reply;
}

}  // namespace mimic::test
