// Emulated USB devices for tests: umockdev intercepts the usbdevfs ioctls of unmodified libusb and
// hands them to device models (emulated_boards.hpp), inside the test process. Run the test binary
// with libumockdev-preload.so.0 preloaded (tests/hw/CMakeLists.txt does). Create the emulator and
// add every device BEFORE the first libusb call of the process.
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
struct DeviceDesc {
  std::uint16_t vid = 0, pid = 0;
  std::uint16_t bcd_device = 0x0100;
  bool serial_string = true;  // iSerialNumber = 3, else 0
};
Bytes descriptors(const DeviceDesc& device, const std::vector<InterfaceDesc>& ifaces);
Bytes descriptors(std::uint16_t vid, std::uint16_t pid, const std::vector<InterfaceDesc>& ifaces);

class DeviceModel {
 public:
  virtual ~DeviceModel() = default;
  virtual Bytes descriptors() const = 0;
  // Strings 1 (manufacturer), 2 (product), 3 (serial).
  virtual std::vector<std::string> strings() const = 0;
  // The bus speed the kernel reports in sysfs (12 full speed, 480 high speed).
  virtual int speed_mbps() const { return 12; }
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

}  // namespace mimic::test
