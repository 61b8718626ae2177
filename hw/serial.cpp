#include "hw/serial.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "base/numbers.hpp"

namespace mimic::hw {

namespace {
using Clock = std::chrono::steady_clock;
int remaining_ms(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
  return int(std::max<long>(1, long(left.count())));
}

[[noreturn]] void timeout(const UsbDeviceInfo& info, std::size_t got, std::size_t want,
                          int timeout_ms) {
  throw UsbError(UsbError::Kind::Timeout,
                 info.where() + ": no complete reply within " + std::to_string(timeout_ms) +
                     " ms (got " + std::to_string(got) + " of " + std::to_string(want) + " bytes)");
}
}  // namespace

Bytes SerialPort::read_until(std::uint8_t terminator, std::size_t max, int timeout_ms) {
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  Bytes out;
  while (out.size() < max) {
    Bytes b;
    try {
      if (Clock::now() >= deadline) throw UsbError(UsbError::Kind::Timeout, "");
      b = read_exact(1, remaining_ms(deadline));
    } catch (const UsbError& e) {
      if (e.kind() != UsbError::Kind::Timeout) throw;
      char t[8];
      std::snprintf(t, sizeof t, "%02x", unsigned(terminator));
      throw UsbError(UsbError::Kind::Timeout,
                     info().where() + ": no complete reply within " + std::to_string(timeout_ms) +
                         " ms (got " + std::to_string(out.size()) + " bytes" +
                         (out.empty() ? std::string() : " " + to_hex(out)) + ", no " + t + ")");
    }
    out.push_back(b[0]);
    if (b[0] == terminator) return out;
  }
  throw UsbError(UsbError::Kind::Protocol, info().where() + ": garbage reply (" + to_hex(out) +
                                               ") without the expected terminator");
}

FtdiPort::FtdiPort(std::unique_ptr<UsbDevice> device, const SerialSettings& settings)
    : device_(std::move(device)), settings_(settings) {
  const UsbDeviceInfo& info = device_->info();
  const auto chip = ftdi::chip_from_bcd(info.bcd_device, info.has_serial_string);
  if (!chip) {
    char bcd[8];
    std::snprintf(bcd, sizeof bcd, "%04x", unsigned(info.bcd_device));
    throw UsbError(UsbError::Kind::Other,
                   info.where() + ": an FTDI chip with bcdDevice " + bcd +
                       ", which mimic does not know, so it cannot compute its baud divisor "
                       "(known: 0200 AM/BM, 0400 BM, 0500 FT2232C/D, 0600 FT232R, 0700 FT2232H, "
                       "0800 FT4232H, 0900 FT232H, 1000 FT-X)");
  }
  chip_ = *chip;
  for (const auto& i : device_->interfaces())
    if (i.number == 0 && i.max_packet > 2) packet_size_ = std::size_t(i.max_packet);
  ControlRequest baud;
  try {
    baud = ftdi::set_baud(settings_.baud, chip_);
  } catch (const Error& e) {
    throw UsbError(UsbError::Kind::Other, info.where() + ": " + e.what());
  }
  actual_baud_ = ftdi::encode_baud(settings_.baud, chip_).actual_baud;
  device_->claim_interface(0);
  const int t = settings_.timeout_ms;
  device_->control(ftdi::reset(), t);
  device_->control(baud, t);
  device_->control(ftdi::set_line_format(settings_.format), t);
  device_->control(ftdi::set_latency(settings_.latency_ms), t);
  purge();
}

void FtdiPort::purge() {
  device_->control(ftdi::purge_rx(), settings_.timeout_ms);
  device_->control(ftdi::purge_tx(), settings_.timeout_ms);
  pending_.clear();
}

void FtdiPort::write(std::span<const std::uint8_t> bytes) {
  device_->bulk_write(ftdi::kEndpointOut, bytes, settings_.timeout_ms);
}

bool FtdiPort::fill(int timeout_ms) {
  bool timed_out = false;
  const Bytes raw = device_->bulk_read(ftdi::kEndpointIn, packet_size_ * 4, timeout_ms, &timed_out);
  const int st = ftdi::strip_status(raw, packet_size_, pending_);
  if (st >= 0) status_ = st;
  return !timed_out;
}

Bytes FtdiPort::read_exact(std::size_t n, int timeout_ms) {
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  while (pending_.size() < n) {
    if (Clock::now() >= deadline) timeout(info(), pending_.size(), n, timeout_ms);
    fill(remaining_ms(deadline));
  }
  Bytes out(pending_.begin(), pending_.begin() + long(n));
  pending_.erase(pending_.begin(), pending_.begin() + long(n));
  return out;
}

void BulkSerialPort::write(std::span<const std::uint8_t> bytes) {
  device_->bulk_write(out_, bytes, settings_.timeout_ms);
}

Bytes BulkSerialPort::read_exact(std::size_t n, int timeout_ms) {
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  while (pending_.size() < n) {
    if (Clock::now() >= deadline) timeout(info(), pending_.size(), n, timeout_ms);
    const Bytes b = device_->bulk_read(in_, read_size_, remaining_ms(deadline));
    pending_.insert(pending_.end(), b.begin(), b.end());
  }
  Bytes out(pending_.begin(), pending_.begin() + long(n));
  pending_.erase(pending_.begin(), pending_.begin() + long(n));
  return out;
}

Cp210xPort::Cp210xPort(std::unique_ptr<UsbDevice> device, const SerialSettings& settings)
    : BulkSerialPort(std::move(device), settings) {
  in_ = 0x81;
  out_ = 0x01;
  read_size_ = 4 * 64;
  for (const auto& i : device_->interfaces()) {
    if (i.number == 0 && i.bulk_in && i.bulk_out) {
      in_ = i.bulk_in;
      out_ = i.bulk_out;
      read_size_ = 4 * std::size_t(std::max(8, i.max_packet));
    }
  }
  device_->claim_interface(0);
  const int t = settings_.timeout_ms;
  const std::string where = device_->info().where();
  device_->control(cp210x::ifc_enable(true), t);
  // The part decides what the chip does with a rate (AN205); a part that does not answer is
  // taken as unknown, whose rates below 1 Mbaud are quantised as a CP2102's.
  try {
    const Bytes p = device_->control(cp210x::get_partnum(), t);
    if (p.size() == 1) part_ = cp210x::Part(p[0]);
  } catch (const UsbError& e) {
    if (e.kind() == UsbError::Kind::NoDevice || e.kind() == UsbError::Kind::Timeout) throw;
  }
  const auto baud = std::uint32_t(settings_.baud);
  const std::uint32_t will_run = cp210x::actual_rate(part_, baud);
  auto off = [&](std::uint32_t r) { return std::abs(double(r) - double(baud)) > 0.03 * baud; };
  if (will_run == 0 || off(will_run)) {
    const std::string pct = fixed_text(100.0 * std::abs(double(will_run) - baud) / baud, 1);
    throw UsbError(UsbError::Kind::Other,
                   where + ": a " + cp210x::part_name(part_) + " cannot run at " +
                       std::to_string(baud) + " baud" +
                       (will_run ? " (it would run at " + std::to_string(will_run) + ", " + pct +
                                       " % off, per Silicon Labs AN205; at most 3 % is accepted)"
                                 : " (outside its range, per Silicon Labs AN205)") +
                       ": use an FTDI adapter, a CP2104 or CP2102N, or set the servos to a rate "
                       "the chip has");
  }
  device_->control(cp210x::set_baudrate(baud), t);
  actual_baud_ = int(cp210x::parse_baudrate(device_->control(cp210x::get_baudrate(), t)));
  if (off(std::uint32_t(actual_baud_)))
    throw UsbError(UsbError::Kind::Other, where + ": the " + cp210x::part_name(part_) +
                                              " reports " + std::to_string(actual_baud_) +
                                              " baud after being set to " + std::to_string(baud) +
                                              " (more than 3 % off)");
  device_->control(cp210x::set_line_ctl(settings_.format), t);
  purge();
}

void Cp210xPort::purge() {
  device_->control(cp210x::purge(), settings_.timeout_ms);
  pending_.clear();
}

CdcAcmPort::CdcAcmPort(std::unique_ptr<UsbDevice> device, const SerialSettings& settings)
    : BulkSerialPort(std::move(device), settings) {
  int comm = -1, data = -1;
  for (const auto& i : device_->interfaces()) {
    if (i.cls == 0x02 && comm < 0) comm = i.number;
    if (i.cls == 0x0A && data < 0 && i.bulk_in && i.bulk_out) {
      data = i.number;
      in_ = i.bulk_in;
      out_ = i.bulk_out;
      read_size_ = std::size_t(std::max(8, i.max_packet));
    }
  }
  if (comm < 0 || data < 0)
    throw UsbError(UsbError::Kind::NotFound,
                   device_->info().where() + ": no CDC-ACM communication and data interfaces");
  device_->claim_interface(comm);
  device_->claim_interface(data);
  const auto parity = settings_.format.parity == ftdi::Parity::Even  ? cdc_acm::Parity::Even
                      : settings_.format.parity == ftdi::Parity::Odd ? cdc_acm::Parity::Odd
                                                                     : cdc_acm::Parity::None;
  const auto stop = settings_.format.stop == ftdi::StopBits::Two ? cdc_acm::StopBits::Two
                                                                 : cdc_acm::StopBits::One;
  device_->control(cdc_acm::set_line_coding(std::uint32_t(settings_.baud), settings_.format.bits,
                                            parity, stop, comm),
                   settings_.timeout_ms);
  device_->control(cdc_acm::set_control_line_state(true, true, comm), settings_.timeout_ms);
}

void CdcAcmPort::purge() { pending_.clear(); }

}  // namespace mimic::hw
