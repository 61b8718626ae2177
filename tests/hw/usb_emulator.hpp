// Emulated USB devices for tests: umockdev intercepts the usbdevfs ioctls of unmodified libusb and
// hands them to the device models below, inside the test process. Run the test binary with
// libumockdev-preload.so.0 preloaded (tests/hw/CMakeLists.txt does). Create the emulator and add
// every device BEFORE the first libusb call of the process.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "hw/bytes.hpp"

namespace mimic::test {

using hw::Bytes;

struct Setup {
  std::uint8_t request_type = 0, request = 0;
  std::uint16_t value = 0, index = 0, length = 0;
};

// Descriptor builders (hex strings for umockdev's "descriptors" attribute).
struct EndpointDesc {
  std::uint8_t address;
  std::uint8_t attributes;  // 2 bulk, 3 interrupt
  std::uint16_t max_packet;
};
struct InterfaceDesc {
  std::uint8_t cls, subclass, protocol;
  std::vector<EndpointDesc> endpoints;
};
Bytes descriptors(std::uint16_t vid, std::uint16_t pid, const std::vector<InterfaceDesc>& ifaces);

class DeviceModel {
 public:
  virtual ~DeviceModel() = default;
  virtual Bytes descriptors() const = 0;
  // Strings 1 (manufacturer), 2 (product), 3 (serial).
  virtual std::vector<std::string> strings() const = 0;
  // A vendor/class control request (standard GET_DESCRIPTOR for strings is answered by the
  // emulator). Returns the IN data (or {} for OUT), or nullopt to STALL.
  virtual std::optional<Bytes> control(const Setup& s, std::span<const std::uint8_t> out) = 0;
  virtual void bulk_out(std::uint8_t /*ep*/, std::span<const std::uint8_t> /*data*/) {}
  // Data for a bulk IN of at most max_len bytes, or nullopt while there is none (the transfer
  // then stays pending until data comes or libusb times out and discards it).
  virtual std::optional<Bytes> bulk_in(std::uint8_t /*ep*/, std::size_t /*max_len*/) {
    return std::nullopt;
  }
};

enum class Fault {
  None,
  Stall,      // every transfer ends in a STALL (LIBUSB_ERROR_PIPE)
  Hang,       // transfers are accepted and never complete (libusb times out)
  Unplugged,  // submitting fails with ENODEV (LIBUSB_ERROR_NO_DEVICE)
};

class UsbEmulator {
 public:
  UsbEmulator();
  ~UsbEmulator();
  UsbEmulator(const UsbEmulator&) = delete;
  UsbEmulator& operator=(const UsbEmulator&) = delete;
  // Adds a device at /dev/bus/usb/001/<devnum>.
  void add(std::shared_ptr<DeviceModel> model, int devnum);
  // Injects a fault into every later transfer of every device.
  void set_fault(Fault f);
  // Injects a fault after `transfers` more successful transfers (counting every URB).
  void set_fault_after(Fault f, int transfers);
  // The lock the models' state is guarded by (the ioctl handler runs in umockdev's thread).
  std::mutex& mutex();
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// ---- Device models --------------------------------------------------------------------------

// A Pololu Maestro on native USB. Positions follow targets at once; every control request is
// recorded.
class MaestroModel : public DeviceModel {
 public:
  MaestroModel(std::uint16_t pid, int channels, std::string serial);
  Bytes descriptors() const override;
  std::vector<std::string> strings() const override;
  std::optional<Bytes> control(const Setup& s, std::span<const std::uint8_t> out) override;

  struct Request {
    Setup setup;
    Bytes data;
  };
  std::vector<Request> requests;  // every vendor request received
  std::vector<std::uint16_t> target, position, speed, accel;
  std::uint16_t errors = 0;
  std::uint16_t serial_timeout = 0;       // parameter 6, 10 ms units
  bool short_replies = false;             // IN requests answer with half the bytes asked for
  std::vector<std::vector<int>> history;  // every target set: {channel, value}

 private:
  std::uint16_t pid_;
  int channels_;
  std::string serial_;
};

// The serial side of an FTDI adapter: what the bus behind it does with bytes.
class SerialBus {
 public:
  virtual ~SerialBus() = default;
  // Bytes from the host; returns the bytes the bus sends back.
  virtual Bytes feed(std::span<const std::uint8_t> bytes) = 0;
  Bytes wire;  // every byte received, in order
  enum class Reply { Normal, Garbage, Short, Silent } reply = Reply::Normal;
};

class FtdiModel : public DeviceModel {
 public:
  FtdiModel(std::uint16_t vid, std::uint16_t pid, std::string serial,
            std::shared_ptr<SerialBus> bus);
  Bytes descriptors() const override;
  std::vector<std::string> strings() const override;
  std::optional<Bytes> control(const Setup& s, std::span<const std::uint8_t> out) override;
  void bulk_out(std::uint8_t ep, std::span<const std::uint8_t> data) override;
  std::optional<Bytes> bulk_in(std::uint8_t ep, std::size_t max_len) override;

  std::vector<Setup> requests;  // vendor requests (reset, purge, baud, line, latency)
  std::shared_ptr<SerialBus> bus;
  Bytes rx;  // waiting to be read by the host

 private:
  std::uint16_t vid_, pid_;
  std::string serial_;
};

// A Silicon Labs CP210x (10c4:ea60) with a serial bus behind it: vendor requests 0x41 to
// interface 0 (IFC_ENABLE, SET_BAUDRATE, SET_LINE_CTL, PURGE), bulk OUT 0x01, bulk IN 0x81
// without a status header. Data is only passed while the interface is enabled.
class Cp210xModel : public DeviceModel {
 public:
  Cp210xModel(std::string serial, std::shared_ptr<SerialBus> bus);
  Bytes descriptors() const override;
  std::vector<std::string> strings() const override;
  std::optional<Bytes> control(const Setup& s, std::span<const std::uint8_t> out) override;
  void bulk_out(std::uint8_t ep, std::span<const std::uint8_t> data) override;
  std::optional<Bytes> bulk_in(std::uint8_t ep, std::size_t max_len) override;

  std::vector<Setup> requests;  // the vendor requests, in order
  Bytes baud_data;              // the last SET_BAUDRATE payload
  bool enabled = false;
  std::shared_ptr<SerialBus> bus;
  Bytes rx;

 private:
  std::string serial_;
};

// A Maestro seen through its CDC-ACM virtual COM port, speaking the compact protocol.
class MaestroCdcModel : public DeviceModel {
 public:
  MaestroCdcModel(std::uint16_t pid, int channels, std::string serial);
  Bytes descriptors() const override;
  std::vector<std::string> strings() const override;
  std::optional<Bytes> control(const Setup& s, std::span<const std::uint8_t> out) override;
  void bulk_out(std::uint8_t ep, std::span<const std::uint8_t> data) override;
  std::optional<Bytes> bulk_in(std::uint8_t ep, std::size_t max_len) override;
  std::vector<Setup> requests;
  Bytes line_coding;
  Bytes wire;
  std::vector<std::uint16_t> target;

 private:
  std::uint16_t pid_;
  int channels_;
  std::string serial_;
  Bytes pending_, rx_;
};

// Buses behind the FTDI adapter.
class Rcb1Bus : public SerialBus {
 public:
  Bytes feed(std::span<const std::uint8_t> bytes) override;
  std::uint8_t pos[2][12];
  Rcb1Bus();

 private:
  Bytes buf_;
};
class Rcb4Bus : public SerialBus {
 public:
  Bytes feed(std::span<const std::uint8_t> bytes) override;
  std::uint16_t pos[36] = {};

 private:
  Bytes buf_;
};
class IcsBus : public SerialBus {
 public:
  Bytes feed(std::span<const std::uint8_t> bytes) override;
  std::uint16_t pos[32];
  IcsBus();

 private:
  Bytes buf_;
};
class DynamixelBus : public SerialBus {
 public:
  explicit DynamixelBus(std::vector<int> ids);
  Bytes feed(std::span<const std::uint8_t> bytes) override;
  struct Servo {
    std::uint8_t table[256] = {};
  };
  Servo servo[253];
  std::vector<int> ids;
  int packets = 0;

 private:
  Bytes buf_;
};

}  // namespace mimic::test
