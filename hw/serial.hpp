// Byte transports for the serial servo protocols: an FTDI or Silicon Labs CP210x USB-serial chip
// or a CDC-ACM virtual COM port, all driven directly through libusb (no kernel tty, no libftdi).
#pragma once

#include <chrono>
#include <memory>
#include <span>
#include <string>

#include "hw/bytes.hpp"
#include "hw/cdc_acm.hpp"
#include "hw/cp210x.hpp"
#include "hw/ftdi.hpp"
#include "hw/usb.hpp"

namespace mimic::hw {

class SerialPort {
 public:
  virtual ~SerialPort() = default;
  virtual void write(std::span<const std::uint8_t> bytes) = 0;
  // Exactly n bytes, or UsbError(Timeout) "... got k of n bytes" after timeout_ms.
  virtual Bytes read_exact(std::size_t n, int timeout_ms) = 0;
  // Bytes up to and including `terminator` (at most max bytes), or UsbError on a timeout or when
  // max bytes came without it (UsbError::Kind::Protocol, "garbage").
  Bytes read_until(std::uint8_t terminator, std::size_t max, int timeout_ms);
  // Drops whatever is buffered, here and in the chip.
  virtual void purge() = 0;
  virtual const UsbDeviceInfo& info() const = 0;
  // The line rate the chip really runs at (from its divisor, or read back), 0 when unknown.
  int actual_baud() const { return actual_baud_; }

 protected:
  int actual_baud_ = 0;
};

struct SerialSettings {
  int baud = 115200;
  ftdi::LineFormat format = ftdi::k8N1;
  int latency_ms = 1;  // FTDI latency timer
  int timeout_ms = 100;
};

class FtdiPort : public SerialPort {
 public:
  // Takes the chip family from bcdDevice (libftdi 1.5's table), refuses a rate the chip cannot
  // reach within 3 %, then resets the chip, sets baud, line format and latency, purges both
  // buffers.
  FtdiPort(std::unique_ptr<UsbDevice> device, const SerialSettings& settings);
  void write(std::span<const std::uint8_t> bytes) override;
  Bytes read_exact(std::size_t n, int timeout_ms) override;
  void purge() override;
  const UsbDeviceInfo& info() const override { return device_->info(); }
  int modem_status() const { return status_; }
  ftdi::Chip chip() const { return chip_; }

 private:
  bool fill(int timeout_ms);  // one bulk read into pending_; false on a timeout
  std::unique_ptr<UsbDevice> device_;
  SerialSettings settings_;
  ftdi::Chip chip_;
  std::size_t packet_size_ = 64;
  Bytes pending_;
  int status_ = -1;
};

// A port whose bulk IN endpoint carries only data (no status header): CP210x and CDC-ACM.
class BulkSerialPort : public SerialPort {
 public:
  void write(std::span<const std::uint8_t> bytes) override;
  Bytes read_exact(std::size_t n, int timeout_ms) override;
  const UsbDeviceInfo& info() const override { return device_->info(); }

 protected:
  BulkSerialPort(std::unique_ptr<UsbDevice> device, const SerialSettings& settings)
      : device_(std::move(device)), settings_(settings) {}
  std::unique_ptr<UsbDevice> device_;
  SerialSettings settings_;
  std::uint8_t in_ = 0, out_ = 0;
  std::size_t read_size_ = 64;  // bytes asked of one bulk read
  Bytes pending_;
};

class Cp210xPort : public BulkSerialPort {
 public:
  // Claims interface 0, enables it, reads the part number, refuses a rate the part would run
  // more than 3 % off (AN205), sets it and reads it back (GET_BAUDRATE, refused when more than
  // 3 % off too), sets line control, purges both queues.
  Cp210xPort(std::unique_ptr<UsbDevice> device, const SerialSettings& settings);
  void purge() override;
  cp210x::Part part() const { return part_; }

 private:
  cp210x::Part part_ = cp210x::Part::Unknown;
};

class CdcAcmPort : public BulkSerialPort {
 public:
  // Claims the first communication (class 2) and data (class 10) interfaces, sets the line
  // coding and raises DTR and RTS.
  CdcAcmPort(std::unique_ptr<UsbDevice> device, const SerialSettings& settings);
  void purge() override;
};

}  // namespace mimic::hw
