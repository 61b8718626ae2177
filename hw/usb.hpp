// The libusb-1.0 transport: find devices by VID/PID/serial, open them, control and bulk
// transfers with timeouts; every failure becomes a readable mimic::hw::UsbError (STALL, TIMEOUT,
// NO_DEVICE for an unplugged device, ...). Unplugging shows up as NO_DEVICE on the next transfer.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "base/error.hpp"
#include "hw/bytes.hpp"

struct libusb_context;
struct libusb_device_handle;

namespace mimic::hw {

class UsbError : public Error {
 public:
  enum class Kind { Stall, Timeout, NoDevice, NotFound, Access, Busy, Io, Protocol, Other };
  UsbError(Kind kind, const std::string& message) : Error(message), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

// Throws UsbError for a negative libusb return code: "<what>: <reason>".
void check_usb(int rc, const std::string& what, int timeout_ms = 0);

struct UsbDeviceInfo {
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;
  std::uint16_t bcd_device = 0;    // the device release number (FTDI: the chip family)
  bool has_serial_string = false;  // iSerialNumber != 0
  int bus = 0;
  int address = 0;
  std::string serial;  // from the device, else the kernel's sysfs copy; empty when it has none
  std::string manufacturer;
  std::string product;
  std::string where() const;  // "1ffb:0089 serial 00123456 (bus 1 address 2)"
};

// One libusb context for the process, created on first use.
libusb_context* usb_context();

// Every attached device whose vendor (and product, when given) match; 0 matches any.
std::vector<UsbDeviceInfo> list_usb_devices(std::uint16_t vendor_id = 0,
                                            std::uint16_t product_id = 0);

class UsbDevice {
 public:
  // Opens the first device with `vendor_id` and one of `product_ids` (any when empty) and, when
  // `serial` is not empty, that serial number. Throws UsbError(NotFound) listing what was seen.
  static std::unique_ptr<UsbDevice> open(std::uint16_t vendor_id,
                                         std::span<const std::uint16_t> product_ids,
                                         const std::string& serial);
  ~UsbDevice();
  UsbDevice(const UsbDevice&) = delete;
  UsbDevice& operator=(const UsbDevice&) = delete;

  const UsbDeviceInfo& info() const { return info_; }
  // OUT: sends r.data, returns {}. IN: returns what the device sent (at most r.length bytes).
  Bytes control(const ControlRequest& r, int timeout_ms);
  void bulk_write(std::uint8_t endpoint, std::span<const std::uint8_t> data, int timeout_ms);
  // Reads up to max_length bytes; on a timeout returns what arrived (possibly nothing) and sets
  // *timed_out.
  Bytes bulk_read(std::uint8_t endpoint, std::size_t max_length, int timeout_ms,
                  bool* timed_out = nullptr);
  void claim_interface(int interface);  // detaches a kernel driver first when there is one
  // Interfaces of the active configuration: class, and bulk IN/OUT endpoints (0 when absent).
  struct Interface {
    int number = 0;
    int cls = 0;
    std::uint8_t bulk_in = 0, bulk_out = 0;
    int max_packet = 64;
  };
  std::vector<Interface> interfaces() const;

 private:
  UsbDevice(libusb_device_handle* h, UsbDeviceInfo info) : handle_(h), info_(std::move(info)) {}
  libusb_device_handle* handle_;
  UsbDeviceInfo info_;
  std::vector<int> claimed_;
};

}  // namespace mimic::hw
