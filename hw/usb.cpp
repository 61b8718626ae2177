#include "hw/usb.hpp"

#include <libusb.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>

namespace mimic::hw {

namespace {
std::string hex4(unsigned v) {
  char b[8];
  std::snprintf(b, sizeof b, "%04x", v & 0xFFFF);
  return b;
}

std::string read_string(libusb_device_handle* h, std::uint8_t index) {
  if (!index) return {};
  unsigned char buf[256];
  const int n = libusb_get_string_descriptor_ascii(h, index, buf, sizeof buf);
  return n > 0 ? std::string(reinterpret_cast<char*>(buf), std::size_t(n)) : std::string();
}

// The kernel's copy of the string descriptors: /sys/bus/usb/devices/<port>/{serial,
// manufacturer,product}, found by bus number and address. It is world-readable, so it names a
// device the user may not open (no udev rule yet), and it is what an emulated bus (umockdev-run
// with a sysfs description and no ioctl handler) provides.
std::string read_attribute(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::string s;
  if (!in || !std::getline(in, s)) return {};
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

int read_int_attribute(const std::filesystem::path& p) {
  const std::string s = read_attribute(p);
  if (s.empty()) return -1;
  try {
    return std::stoi(s);
  } catch (const std::exception&) {
    return -1;
  }
}

void fill_from_sysfs(UsbDeviceInfo& i) {
  std::error_code ec;
  for (std::filesystem::directory_iterator it("/sys/bus/usb/devices", ec), end; !ec && it != end;
       it.increment(ec)) {
    const std::filesystem::path d = it->path();
    if (read_int_attribute(d / "busnum") != i.bus || read_int_attribute(d / "devnum") != i.address)
      continue;
    if (i.serial.empty()) i.serial = read_attribute(d / "serial");
    if (i.manufacturer.empty()) i.manufacturer = read_attribute(d / "manufacturer");
    if (i.product.empty()) i.product = read_attribute(d / "product");
    return;
  }
}

UsbDeviceInfo describe(libusb_device* dev, libusb_device_handle* h,
                       const libusb_device_descriptor& d) {
  UsbDeviceInfo i;
  i.vendor_id = d.idVendor;
  i.product_id = d.idProduct;
  i.bcd_device = d.bcdDevice;
  i.has_serial_string = d.iSerialNumber != 0;
  i.bus = libusb_get_bus_number(dev);
  i.address = libusb_get_device_address(dev);
  if (h) {
    i.serial = read_string(h, d.iSerialNumber);
    i.manufacturer = read_string(h, d.iManufacturer);
    i.product = read_string(h, d.iProduct);
  }
  // Not opened, or the string requests failed: the kernel's copy, where the device has strings.
  if ((d.iSerialNumber && i.serial.empty()) || (d.iManufacturer && i.manufacturer.empty()) ||
      (d.iProduct && i.product.empty()))
    fill_from_sysfs(i);
  return i;
}

struct DeviceList {
  libusb_device** list = nullptr;
  ssize_t n = 0;
  DeviceList() {
    n = libusb_get_device_list(usb_context(), &list);
    check_usb(int(n < 0 ? n : 0), "listing USB devices");
  }
  ~DeviceList() {
    if (list) libusb_free_device_list(list, 1);
  }
};
}  // namespace

void check_usb(int rc, const std::string& what, int timeout_ms) {
  if (rc >= 0) return;
  using K = UsbError::Kind;
  switch (rc) {
    case LIBUSB_ERROR_PIPE:
      throw UsbError(K::Stall, what + ": the device refused the request (USB STALL)");
    case LIBUSB_ERROR_TIMEOUT:
      throw UsbError(K::Timeout, what + ": no answer within " + std::to_string(timeout_ms) +
                                     " ms (USB timeout)");
    case LIBUSB_ERROR_NO_DEVICE:
      throw UsbError(K::NoDevice, what + ": the device is gone (unplugged?)");
    case LIBUSB_ERROR_NOT_FOUND:
      throw UsbError(K::NotFound, what + ": not found");
    case LIBUSB_ERROR_ACCESS:
      throw UsbError(K::Access, what + ": permission denied (add a udev rule for the device)");
    case LIBUSB_ERROR_BUSY:
      throw UsbError(K::Busy, what + ": the device is in use by another program");
    case LIBUSB_ERROR_IO:
      throw UsbError(K::Io, what + ": I/O error");
    case LIBUSB_ERROR_OVERFLOW:
      throw UsbError(K::Protocol, what + ": the device sent more than asked for (overflow)");
    default:
      throw UsbError(K::Other, what + ": " + libusb_strerror(rc));
  }
}

std::string UsbDeviceInfo::where() const {
  std::string s = hex4(vendor_id) + ":" + hex4(product_id);
  if (!serial.empty()) s += " serial " + serial;
  return s + " (bus " + std::to_string(bus) + " address " + std::to_string(address) + ")";
}

libusb_context* usb_context() {
  static std::once_flag once;
  static libusb_context* ctx = nullptr;
  static int rc = 0;
  std::call_once(once, [] { rc = libusb_init(&ctx); });
  check_usb(rc, "starting libusb");
  return ctx;
}

std::vector<UsbDeviceInfo> list_usb_devices(std::uint16_t vendor_id, std::uint16_t product_id) {
  std::vector<UsbDeviceInfo> out;
  DeviceList l;
  for (ssize_t k = 0; k < l.n; ++k) {
    libusb_device_descriptor d;
    if (libusb_get_device_descriptor(l.list[k], &d) != 0) continue;
    if (vendor_id && d.idVendor != vendor_id) continue;
    if (product_id && d.idProduct != product_id) continue;
    libusb_device_handle* h = nullptr;
    if (libusb_open(l.list[k], &h) != 0) h = nullptr;
    out.push_back(describe(l.list[k], h, d));
    if (h) libusb_close(h);
  }
  return out;
}

std::unique_ptr<UsbDevice> UsbDevice::open(std::uint16_t vendor_id,
                                           std::span<const std::uint16_t> product_ids,
                                           const std::string& serial) {
  DeviceList l;
  std::string seen;
  int last_rc = 0;
  for (ssize_t k = 0; k < l.n; ++k) {
    libusb_device_descriptor d;
    if (libusb_get_device_descriptor(l.list[k], &d) != 0 || d.idVendor != vendor_id) continue;
    bool pid_ok = product_ids.empty();
    for (std::uint16_t p : product_ids) pid_ok = pid_ok || p == d.idProduct;
    if (!pid_ok) continue;
    libusb_device_handle* h = nullptr;
    const int rc = libusb_open(l.list[k], &h);
    if (rc != 0) {
      last_rc = rc;
      seen += (seen.empty() ? "" : ", ") + hex4(d.idVendor) + ":" + hex4(d.idProduct) +
              " (cannot open: " + libusb_strerror(rc) + ")";
      continue;
    }
    UsbDeviceInfo info = describe(l.list[k], h, d);
    if (!serial.empty() && info.serial != serial) {
      seen += (seen.empty() ? "" : ", ") + info.where();
      libusb_close(h);
      continue;
    }
    return std::unique_ptr<UsbDevice>(new UsbDevice(h, std::move(info)));
  }
  std::string want = hex4(vendor_id) + ":";
  if (product_ids.empty()) want += "*";
  for (std::size_t i = 0; i < product_ids.size(); ++i)
    want += (i ? "|" : "") + hex4(product_ids[i]);
  if (!serial.empty()) want += " serial " + serial;
  if (last_rc == LIBUSB_ERROR_ACCESS && seen.find(',') == std::string::npos)
    check_usb(last_rc, "opening " + want);
  throw UsbError(UsbError::Kind::NotFound,
                 "no USB device " + want + " attached" + (seen.empty() ? "" : "; saw " + seen));
}

UsbDevice::~UsbDevice() {
  for (int i : claimed_) libusb_release_interface(handle_, i);
  libusb_close(handle_);
}

Bytes UsbDevice::control(const ControlRequest& r, int timeout_ms) {
  Bytes buf = r.is_in() ? Bytes(r.length) : r.data;
  char what[64];
  std::snprintf(what, sizeof what, "USB control request %02x/%02x (value %04x, index %04x)",
                r.request_type, r.request, r.value, r.index);
  const int n =
      libusb_control_transfer(handle_, r.request_type, r.request, r.value, r.index, buf.data(),
                              std::uint16_t(buf.size()), unsigned(timeout_ms));
  check_usb(n, info_.where() + ": " + what, timeout_ms);
  if (!r.is_in()) return {};
  buf.resize(std::size_t(n));
  return buf;
}

void UsbDevice::bulk_write(std::uint8_t endpoint, std::span<const std::uint8_t> data,
                           int timeout_ms) {
  Bytes buf(data.begin(), data.end());
  int done = 0;
  const int rc = libusb_bulk_transfer(handle_, endpoint, buf.data(), int(buf.size()), &done,
                                      unsigned(timeout_ms));
  check_usb(rc, info_.where() + ": bulk write of " + std::to_string(buf.size()) + " bytes",
            timeout_ms);
  if (done != int(buf.size()))
    throw UsbError(UsbError::Kind::Io, info_.where() + ": bulk write sent " + std::to_string(done) +
                                           " of " + std::to_string(buf.size()) + " bytes");
}

Bytes UsbDevice::bulk_read(std::uint8_t endpoint, std::size_t max_length, int timeout_ms,
                           bool* timed_out) {
  Bytes buf(max_length);
  int done = 0;
  const int rc = libusb_bulk_transfer(handle_, endpoint, buf.data(), int(buf.size()), &done,
                                      unsigned(timeout_ms));
  if (timed_out) *timed_out = rc == LIBUSB_ERROR_TIMEOUT;
  if (rc != LIBUSB_ERROR_TIMEOUT) check_usb(rc, info_.where() + ": bulk read", timeout_ms);
  buf.resize(std::size_t(done));
  return buf;
}

void UsbDevice::claim_interface(int interface) {
  libusb_set_auto_detach_kernel_driver(handle_, 1);
  check_usb(libusb_claim_interface(handle_, interface),
            info_.where() + ": claiming interface " + std::to_string(interface));
  claimed_.push_back(interface);
}

std::vector<UsbDevice::Interface> UsbDevice::interfaces() const {
  std::vector<Interface> out;
  libusb_config_descriptor* cfg = nullptr;
  if (libusb_get_active_config_descriptor(libusb_get_device(handle_), &cfg) != 0 || !cfg)
    return out;
  for (int i = 0; i < cfg->bNumInterfaces; ++i) {
    const libusb_interface& itf = cfg->interface[i];
    if (itf.num_altsetting < 1) continue;
    const libusb_interface_descriptor& a = itf.altsetting[0];
    Interface x;
    x.number = a.bInterfaceNumber;
    x.cls = a.bInterfaceClass;
    for (int e = 0; e < a.bNumEndpoints; ++e) {
      const libusb_endpoint_descriptor& ep = a.endpoint[e];
      if ((ep.bmAttributes & 3) != LIBUSB_TRANSFER_TYPE_BULK) continue;
      if (ep.bEndpointAddress & 0x80) {
        x.bulk_in = ep.bEndpointAddress;
        x.max_packet = ep.wMaxPacketSize;
      } else {
        x.bulk_out = ep.bEndpointAddress;
      }
    }
    out.push_back(x);
  }
  libusb_free_config_descriptor(cfg);
  return out;
}

}  // namespace mimic::hw
