#include "usb_emulator.hpp"

#include <errno.h>
#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>
#include <umockdev.h>

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <deque>
#include <map>

#include "hw/dynamixel.hpp"
#include "hw/kondo.hpp"

namespace mimic::test {

namespace {
void put16(Bytes& b, unsigned v) {
  b.push_back(std::uint8_t(v));
  b.push_back(std::uint8_t(v >> 8));
}
std::string hex(const Bytes& b) {
  std::string s;
  char x[3];
  for (std::uint8_t c : b) {
    std::snprintf(x, sizeof x, "%02x", c);
    s += x;
  }
  return s;
}
}  // namespace

Bytes descriptors(std::uint16_t vid, std::uint16_t pid, const std::vector<InterfaceDesc>& ifaces) {
  Bytes d{18, 1, 0x00, 0x02, 0, 0, 0, 64};
  put16(d, vid);
  put16(d, pid);
  put16(d, 0x0100);
  d.push_back(1), d.push_back(2), d.push_back(3), d.push_back(1);
  Bytes body;
  for (std::size_t i = 0; i < ifaces.size(); ++i) {
    const InterfaceDesc& f = ifaces[i];
    const Bytes itf{9,     4,          std::uint8_t(i), 0, std::uint8_t(f.endpoints.size()),
                    f.cls, f.subclass, f.protocol,      0};
    body.insert(body.end(), itf.begin(), itf.end());
    for (const EndpointDesc& e : f.endpoints) {
      body.push_back(7), body.push_back(5), body.push_back(e.address), body.push_back(e.attributes);
      put16(body, e.max_packet);
      body.push_back(e.attributes == 3 ? 10 : 0);
    }
  }
  Bytes cfg{9, 2};
  put16(cfg, unsigned(9 + body.size()));
  cfg.push_back(std::uint8_t(ifaces.size()));
  cfg.push_back(1), cfg.push_back(0), cfg.push_back(0x80), cfg.push_back(50);
  d.insert(d.end(), cfg.begin(), cfg.end());
  d.insert(d.end(), body.begin(), body.end());
  return d;
}

// ---- The ioctl handler ------------------------------------------------------------------------

struct UsbEmulator::Impl {
  UMockdevTestbed* testbed = nullptr;
  std::map<std::string, std::shared_ptr<DeviceModel>> models;  // by devnode
  std::map<std::string, UMockdevIoctlBase*> handlers;
  std::mutex mu;
  Fault fault = Fault::None;
  Fault pending_fault = Fault::None;
  int fault_countdown = -1;
  struct Urb {
    UMockdevIoctlData* data;  // the resolved struct usbdevfs_urb (holds a ref)
    std::string node;
  };
  // Per client (one per open file descriptor: each libusb handle reaps only its own URBs).
  struct Queues {
    std::deque<Urb> done;       // completed, to be reaped
    std::vector<Urb> waiting;   // bulk IN with no data yet
    std::vector<Urb> hung;      // never complete
    std::deque<Urb> discarded;  // to be reaped with -ENOENT
  };
  std::map<UMockdevIoctlClient*, Queues> queues;

  Fault current_fault() {
    if (fault_countdown == 0) {
      fault = pending_fault;
      fault_countdown = -1;
    } else if (fault_countdown > 0) {
      --fault_countdown;
    }
    return fault;
  }

  // Runs a URB against its model: true when it completed (status/actual_length set).
  bool run(Urb& u, bool first_time, const Bytes& out_data) {
    auto* urb = reinterpret_cast<usbdevfs_urb*>(u.data->data);
    DeviceModel& m = *models[u.node];
    auto* buffer = static_cast<std::uint8_t*>(urb->buffer);  // same address space
    if (urb->type == USBDEVFS_URB_TYPE_CONTROL) {
      Setup s;
      s.request_type = out_data[0];
      s.request = out_data[1];
      s.value = std::uint16_t(out_data[2] | out_data[3] << 8);
      s.index = std::uint16_t(out_data[4] | out_data[5] << 8);
      s.length = std::uint16_t(out_data[6] | out_data[7] << 8);
      std::optional<Bytes> in;
      if (s.request_type == 0x80 && s.request == 6 && (s.value >> 8) == 3) {
        const int idx = s.value & 0xFF;
        if (idx == 0) {
          in = Bytes{4, 3, 0x09, 0x04};
        } else {
          const auto strs = m.strings();
          if (idx > int(strs.size())) {
            in = std::nullopt;
          } else {
            Bytes d{std::uint8_t(2 + 2 * strs[std::size_t(idx - 1)].size()), 3};
            for (char c : strs[std::size_t(idx - 1)]) d.push_back(std::uint8_t(c)), d.push_back(0);
            in = d;
          }
        }
      } else {
        const std::span<const std::uint8_t> data(out_data.data() + 8, out_data.size() - 8);
        in = m.control(s, (s.request_type & 0x80) ? std::span<const std::uint8_t>() : data);
      }
      if (!in) {
        urb->status = -EPIPE;
        urb->actual_length = 0;
        return true;
      }
      std::size_t n = 0;
      if (s.request_type & 0x80) {
        n = std::min<std::size_t>(in->size(), s.length);
        std::memcpy(buffer + 8, in->data(), n);
      } else {
        n = s.length;
      }
      urb->status = 0;
      urb->actual_length = int(n);
      return true;
    }
    if (urb->endpoint & 0x80) {
      std::optional<Bytes> in = m.bulk_in(urb->endpoint, std::size_t(urb->buffer_length));
      if (!in) return false;
      const std::size_t n = std::min<std::size_t>(in->size(), std::size_t(urb->buffer_length));
      std::memcpy(buffer, in->data(), n);
      urb->status = 0;
      urb->actual_length = int(n);
      return true;
    }
    if (first_time) m.bulk_out(urb->endpoint, out_data);
    urb->status = 0;
    urb->actual_length = urb->buffer_length;
    return true;
  }

  gboolean handle(UMockdevIoctlClient* client) {
    const gulong request = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
    const std::string node = umockdev_ioctl_client_get_devnode(client);
    std::lock_guard<std::mutex> lock(mu);
    Queues& q = queues[client];
    auto& done = q.done;
    auto& waiting = q.waiting;
    auto& hung = q.hung;
    auto& discarded = q.discarded;
    switch (request) {
      case USBDEVFS_GET_CAPABILITIES: {
        UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(guint32), nullptr);
        const guint32 caps = USBDEVFS_CAP_BULK_SCATTER_GATHER | USBDEVFS_CAP_BULK_CONTINUATION |
                             USBDEVFS_CAP_NO_PACKET_SIZE_LIM | USBDEVFS_CAP_REAP_AFTER_DISCONNECT |
                             USBDEVFS_CAP_ZERO_PACKET;
        std::memcpy(d->data, &caps, sizeof caps);
        umockdev_ioctl_data_unref(d);
        umockdev_ioctl_client_complete(client, 0, 0);
        return TRUE;
      }
      case USBDEVFS_CLAIMINTERFACE:
      case USBDEVFS_RELEASEINTERFACE:
      case USBDEVFS_CLEAR_HALT:
      case USBDEVFS_RESET:
      case USBDEVFS_RESETEP:
      case USBDEVFS_SETINTERFACE:
        umockdev_ioctl_client_complete(client, 0, 0);
        return TRUE;
      case USBDEVFS_GETDRIVER:
      case USBDEVFS_IOCTL:
        umockdev_ioctl_client_complete(client, -1, ENODATA);
        return TRUE;
      case USBDEVFS_SUBMITURB: {
        const Fault f = current_fault();
        if (f == Fault::Unplugged) {
          umockdev_ioctl_client_complete(client, -1, ENODEV);
          return TRUE;
        }
        UMockdevIoctlData* ud = umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), nullptr);
        auto* urb = reinterpret_cast<usbdevfs_urb*>(ud->data);
        UMockdevIoctlData* buf = umockdev_ioctl_data_resolve(
            ud, offsetof(usbdevfs_urb, buffer), std::size_t(urb->buffer_length), nullptr);
        Bytes out;
        const bool control = urb->type == USBDEVFS_URB_TYPE_CONTROL;
        if (control || !(urb->endpoint & 0x80)) {
          std::size_t n = std::size_t(urb->buffer_length);
          if (control && n >= 8) {
            const std::size_t wlen = std::size_t(buf->data[6] | buf->data[7] << 8);
            n = (buf->data[0] & 0x80) ? 8 : std::min(n, 8 + wlen);
          }
          out.assign(buf->data, buf->data + n);
        }
        umockdev_ioctl_data_unref(buf);
        Urb u{ud, node};
        if (f == Fault::Hang) {
          hung.push_back(u);
        } else if (f == Fault::Stall) {
          urb->status = -EPIPE;
          urb->actual_length = 0;
          done.push_back(u);
        } else if (run(u, true, out)) {
          done.push_back(u);
        } else {
          waiting.push_back(u);
        }
        umockdev_ioctl_client_complete(client, 0, 0);
        return TRUE;
      }
      case USBDEVFS_REAPURB:
      case USBDEVFS_REAPURBNDELAY: {
        std::optional<Urb> u;
        if (!discarded.empty()) {
          u = discarded.front();
          discarded.pop_front();
          reinterpret_cast<usbdevfs_urb*>(u->data->data)->status = -ENOENT;
        } else if (!done.empty()) {
          u = done.front();
          done.pop_front();
        } else {
          for (auto it = waiting.begin(); it != waiting.end(); ++it) {
            if (fault == Fault::Hang) break;
            if (run(*it, false, {})) {
              u = *it;
              waiting.erase(it);
              break;
            }
          }
        }
        if (!u) {
          umockdev_ioctl_client_complete(client, -1, EAGAIN);
          return TRUE;
        }
        UMockdevIoctlData* p = umockdev_ioctl_data_resolve(arg, 0, sizeof(gpointer), nullptr);
        umockdev_ioctl_data_set_ptr(p, 0, u->data);
        umockdev_ioctl_data_unref(p);
        umockdev_ioctl_data_unref(u->data);
        umockdev_ioctl_client_complete(client, 0, 0);
        return TRUE;
      }
      case USBDEVFS_DISCARDURB: {
        // The argument is the URB's address itself (the ioctl has size 0): never resolve it.
        const gulong addr = *reinterpret_cast<gulong*>(arg->data);
        for (auto* list : {&waiting, &hung}) {
          for (auto it = list->begin(); it != list->end(); ++it) {
            if (it->data->client_addr == addr) {
              discarded.push_back(*it);
              list->erase(it);
              umockdev_ioctl_client_complete(client, 0, 0);
              return TRUE;
            }
          }
        }
        umockdev_ioctl_client_complete(client, -1, EINVAL);
        return TRUE;
      }
      default:
        return FALSE;
    }
  }
};

namespace {
gboolean on_ioctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer user) {
  return static_cast<UsbEmulator::Impl*>(user)->handle(client);
}
}  // namespace

UsbEmulator::UsbEmulator() : impl_(std::make_unique<Impl>()) {
  impl_->testbed = umockdev_testbed_new();
}

UsbEmulator::~UsbEmulator() {
  for (auto& [node, h] : impl_->handlers) {
    umockdev_testbed_detach_ioctl(impl_->testbed, node.c_str(), nullptr);
    g_object_unref(h);
  }
  for (auto& [client, q] : impl_->queues) {
    for (auto* l : {&q.done, &q.discarded})
      for (auto& u : *l) umockdev_ioctl_data_unref(u.data);
    for (auto* l : {&q.waiting, &q.hung})
      for (auto& u : *l) umockdev_ioctl_data_unref(u.data);
  }
  g_object_unref(impl_->testbed);
}

void UsbEmulator::add(std::shared_ptr<DeviceModel> model, int devnum) {
  char node[64], sys[128], num[8];
  std::snprintf(node, sizeof node, "/dev/bus/usb/001/%03d", devnum);
  std::snprintf(sys, sizeof sys, "/devices/pci0000:00/0000:00:14.0/usb1/1-%d", devnum);
  std::snprintf(num, sizeof num, "%03d", devnum);
  UMockdevIoctlBase* h = umockdev_ioctl_base_new();
  g_signal_connect(h, "handle-ioctl", G_CALLBACK(on_ioctl), impl_.get());
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->models[node] = model;
    impl_->handlers[node] = h;
  }
  GError* err = nullptr;
  if (!umockdev_testbed_attach_ioctl(impl_->testbed, node, h, &err)) {
    std::fprintf(stderr, "umockdev attach: %s\n", err ? err->message : "?");
    std::abort();
  }
  std::string s = std::string("P: ") + sys + "\nN: bus/usb/001/" + num +
                  "\nE: SUBSYSTEM=usb\nE: DEVTYPE=usb_device\nE: DRIVER=usb\nE: BUSNUM=001\nE: "
                  "DEVNUM=" +
                  num + "\nE: DEVNAME=" + node +
                  "\nA: busnum=1\\n\nA: devnum=" + std::to_string(devnum) +
                  "\\n\nA: speed=12\\n\nA: bConfigurationValue=1\\n\n";
  // The kernel's copies of the string descriptors, as real sysfs has them.
  const auto strs = model->strings();
  const char* names[3] = {"manufacturer", "product", "serial"};
  for (std::size_t i = 0; i < strs.size() && i < 3; ++i)
    if (!strs[i].empty()) s += std::string("A: ") + names[i] + "=" + strs[i] + "\\n\n";
  s += "H: descriptors=" + hex(model->descriptors()) + "\n";
  if (!umockdev_testbed_add_from_string(impl_->testbed, s.c_str(), &err)) {
    std::fprintf(stderr, "umockdev add: %s\n", err ? err->message : "?");
    std::abort();
  }
}

void UsbEmulator::set_fault(Fault f) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->fault = f;
  impl_->fault_countdown = -1;
}

void UsbEmulator::set_fault_after(Fault f, int transfers) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->pending_fault = f;
  impl_->fault_countdown = transfers;
}

std::mutex& UsbEmulator::mutex() { return impl_->mu; }

// ---- Maestro ------------------------------------------------------------------------------------

MaestroModel::MaestroModel(std::uint16_t pid, int channels, std::string serial)
    : target(std::size_t(channels), 0),
      position(std::size_t(channels), 0),
      speed(std::size_t(channels), 0),
      accel(std::size_t(channels), 0),
      pid_(pid),
      channels_(channels),
      serial_(std::move(serial)) {}

Bytes MaestroModel::descriptors() const {
  return mimic::test::descriptors(0x1FFB, pid_, {{0xFF, 0, 0, {}}});
}
std::vector<std::string> MaestroModel::strings() const {
  return {"Pololu Corporation", "Pololu Maestro", serial_};
}

std::optional<Bytes> MaestroModel::control(const Setup& s, std::span<const std::uint8_t> out) {
  requests.push_back({s, Bytes(out.begin(), out.end())});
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
      case 0x85:
        if (s.index >= channels_) return std::nullopt;
        target[s.index] = s.value;
        position[s.index] = s.value;
        history.push_back({s.index, s.value});
        return Bytes{};
      case 0x84: {
        const int ch = s.index & 0x7F;
        if (ch >= channels_) return std::nullopt;
        (s.index & 0x80 ? accel : speed)[std::size_t(ch)] = s.value;
        return Bytes{};
      }
      case 0x86:
        errors = 0;
        return Bytes{};
      case 0x82:
        if ((s.index & 0xFF) == 6 && (s.index >> 8) == 2) serial_timeout = s.value;
        return Bytes{};
      default:
        return std::nullopt;
    }
  }
  if (s.request_type == 0xC0) {
    switch (s.request) {
      case 0x81: {
        Bytes b;
        put16(b, (s.index & 0xFF) == 6 ? serial_timeout : 0);
        return shorten(b);
      }
      case 0x83: {
        Bytes b(98, 0);
        b[2] = std::uint8_t(errors), b[3] = std::uint8_t(errors >> 8);
        if (micro)
          for (std::size_t c = 0; c < std::size_t(channels_); ++c) status(c, b);
        return shorten(b);
      }
      case 0x87: {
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

// ---- FTDI ---------------------------------------------------------------------------------------

FtdiModel::FtdiModel(std::uint16_t vid, std::uint16_t pid, std::string serial,
                     std::shared_ptr<SerialBus> b)
    : bus(std::move(b)), vid_(vid), pid_(pid), serial_(std::move(serial)) {}

Bytes FtdiModel::descriptors() const {
  return mimic::test::descriptors(vid_, pid_, {{0xFF, 0xFF, 0xFF, {{0x81, 2, 64}, {0x02, 2, 64}}}});
}
std::vector<std::string> FtdiModel::strings() const { return {"FTDI", "FT232R USB UART", serial_}; }

std::optional<Bytes> FtdiModel::control(const Setup& s, std::span<const std::uint8_t>) {
  if (s.request_type != 0x40) return std::nullopt;
  requests.push_back(s);
  if (s.request == 0x00 && (s.value == 0 || s.value == 2)) rx.clear();  // reset / purge RX
  if (s.request > 0x0B) return std::nullopt;
  return Bytes{};
}

void FtdiModel::bulk_out(std::uint8_t ep, std::span<const std::uint8_t> data) {
  if (ep != 0x02) return;
  bus->wire.insert(bus->wire.end(), data.begin(), data.end());
  const Bytes r = bus->feed(data);
  rx.insert(rx.end(), r.begin(), r.end());
}

std::optional<Bytes> FtdiModel::bulk_in(std::uint8_t ep, std::size_t max_len) {
  if (ep != 0x81 || rx.empty()) return std::nullopt;
  // Packets of 64 bytes, each starting with the two modem status bytes.
  Bytes out;
  while (!rx.empty() && out.size() + 3 <= max_len) {
    const std::size_t n = std::min<std::size_t>({rx.size(), 62, max_len - out.size() - 2});
    out.push_back(0x01);
    out.push_back(0x60);
    out.insert(out.end(), rx.begin(), rx.begin() + long(n));
    rx.erase(rx.begin(), rx.begin() + long(n));
  }
  return out;
}

// ---- CP210x -------------------------------------------------------------------------------------

Cp210xModel::Cp210xModel(std::string serial, std::shared_ptr<SerialBus> b)
    : bus(std::move(b)), serial_(std::move(serial)) {}

Bytes Cp210xModel::descriptors() const {
  return mimic::test::descriptors(0x10C4, 0xEA60,
                                  {{0xFF, 0x00, 0x00, {{0x81, 2, 64}, {0x01, 2, 64}}}});
}
std::vector<std::string> Cp210xModel::strings() const {
  return {"Silicon Labs", "CP2102 USB to UART Bridge Controller", serial_};
}

std::optional<Bytes> Cp210xModel::control(const Setup& s, std::span<const std::uint8_t> out) {
  if (s.request_type != 0x41 || s.index != 0) return std::nullopt;
  switch (s.request) {
    case 0x00:  // IFC_ENABLE
      enabled = s.value == 1;
      break;
    case 0x03:  // SET_LINE_CTL
      break;
    case 0x12:  // PURGE
      if (s.value & 0x0A) rx.clear();
      break;
    case 0x1E:  // SET_BAUDRATE
      if (out.size() != 4) return std::nullopt;
      baud_data.assign(out.begin(), out.end());
      break;
    default:
      return std::nullopt;  // STALL
  }
  requests.push_back(s);
  return Bytes{};
}

void Cp210xModel::bulk_out(std::uint8_t ep, std::span<const std::uint8_t> data) {
  if (ep != 0x01 || !enabled) return;
  bus->wire.insert(bus->wire.end(), data.begin(), data.end());
  const Bytes r = bus->feed(data);
  rx.insert(rx.end(), r.begin(), r.end());
}

std::optional<Bytes> Cp210xModel::bulk_in(std::uint8_t ep, std::size_t max_len) {
  if (ep != 0x81 || rx.empty() || !enabled) return std::nullopt;
  const std::size_t n = std::min(max_len, rx.size());
  Bytes out(rx.begin(), rx.begin() + long(n));
  rx.erase(rx.begin(), rx.begin() + long(n));
  return out;
}

// ---- Maestro CDC ------------------------------------------------------------------------------

MaestroCdcModel::MaestroCdcModel(std::uint16_t pid, int channels, std::string serial)
    : target(std::size_t(channels), 0),
      pid_(pid),
      channels_(channels),
      serial_(std::move(serial)) {}

Bytes MaestroCdcModel::descriptors() const {
  return mimic::test::descriptors(
      0x1FFB, pid_,
      {{0x02, 0x02, 0x01, {{0x83, 3, 8}}}, {0x0A, 0, 0, {{0x84, 2, 64}, {0x04, 2, 64}}}});
}
std::vector<std::string> MaestroCdcModel::strings() const {
  return {"Pololu Corporation", "Pololu Maestro", serial_};
}

std::optional<Bytes> MaestroCdcModel::control(const Setup& s, std::span<const std::uint8_t> out) {
  if (s.request_type != 0x21) return std::nullopt;
  requests.push_back(s);
  if (s.request == 0x20) line_coding.assign(out.begin(), out.end());
  return Bytes{};
}

void MaestroCdcModel::bulk_out(std::uint8_t ep, std::span<const std::uint8_t> data) {
  if (ep != 0x04) return;
  wire.insert(wire.end(), data.begin(), data.end());
  pending_.insert(pending_.end(), data.begin(), data.end());
  for (;;) {
    if (pending_.empty()) return;
    const std::uint8_t c = pending_[0];
    std::size_t need = c == 0x84 || c == 0x87 || c == 0x89 ? 4 : c == 0x90 ? 2 : 1;
    if (pending_.size() < need) return;
    if (c == 0x84 && pending_[1] < channels_)
      target[pending_[1]] = std::uint16_t(pending_[2] | pending_[3] << 7);
    if (c == 0x90) {
      const std::uint16_t v = pending_[1] < channels_ ? target[pending_[1]] : 0;
      rx_.push_back(std::uint8_t(v)), rx_.push_back(std::uint8_t(v >> 8));
    }
    if (c == 0xA1) rx_.push_back(0), rx_.push_back(0);
    pending_.erase(pending_.begin(), pending_.begin() + long(need));
  }
}

std::optional<Bytes> MaestroCdcModel::bulk_in(std::uint8_t ep, std::size_t max_len) {
  if (ep != 0x84 || rx_.empty()) return std::nullopt;
  const std::size_t n = std::min(max_len, rx_.size());
  Bytes out(rx_.begin(), rx_.begin() + long(n));
  rx_.erase(rx_.begin(), rx_.begin() + long(n));
  return out;
}

// ---- Buses --------------------------------------------------------------------------------------

namespace {
bool kondo_checksum_ok(std::span<const std::uint8_t> p) {
  return hw::kondo::rcb1::checksum(p.first(p.size() - 1)) == p.back();
}

Bytes mangle(SerialBus::Reply mode, Bytes reply) {
  switch (mode) {
    case SerialBus::Reply::Normal:
      return reply;
    case SerialBus::Reply::Silent:
      return {};
    case SerialBus::Reply::Short:
      reply.resize(reply.size() / 2);
      return reply;
    case SerialBus::Reply::Garbage:
      for (auto& b : reply) b = std::uint8_t(b ^ 0x5A);
      reply.resize(std::max<std::size_t>(reply.size(), 20), 0xA5);
      return reply;
  }
  return reply;
}
}  // namespace

Rcb1Bus::Rcb1Bus() { std::memset(pos, 90, sizeof pos); }

Bytes Rcb1Bus::feed(std::span<const std::uint8_t> bytes) {
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
  Bytes reply;
  for (;;) {
    if (buf_.empty()) break;
    const std::size_t need = buf_[0] == 0xFD ? 16 : buf_[0] == 0xFC ? 3 : 1;
    if (buf_.size() < need) break;
    const std::span<const std::uint8_t> p(buf_.data(), need);
    const bool ok = need > 1 && kondo_checksum_ok(p);
    if (ok && buf_[0] == 0xFD && buf_[1] < 2) {
      for (int i = 0; i < 12; ++i)
        if (buf_[std::size_t(3 + i)] != 255) pos[buf_[1]][i] = buf_[std::size_t(3 + i)];
      reply.push_back(buf_[1]);  // "ID ACK"
      reply.push_back(0x06);
    } else if (ok && buf_[0] == 0xFC && buf_[1] < 2) {
      Bytes r{buf_[1]};  // ID, 12 positions, checksum
      for (int i = 0; i < 12; ++i) r.push_back(pos[buf_[1]][i]);
      r.push_back(hw::kondo::rcb1::checksum(r));
      reply.insert(reply.end(), r.begin(), r.end());
    }
    buf_.erase(buf_.begin(), buf_.begin() + long(need));
  }
  return mangle(this->reply, reply);
}

Bytes Rcb4Bus::feed(std::span<const std::uint8_t> bytes) {
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
  Bytes reply;
  while (!buf_.empty() && buf_.size() >= buf_[0]) {
    const std::size_t n = buf_[0] ? buf_[0] : 1;
    const std::span<const std::uint8_t> p(buf_.data(), n);
    bool ok = n >= 3;
    try {
      if (ok) hw::kondo::rcb4::check_packet(p);
    } catch (const std::exception&) {
      ok = false;
    }
    if (ok && p[1] == 0x10 && n >= 8) {
      std::size_t k = 8;
      for (int id = 0; id < 40 && k + 1 < n; ++id)
        if (p[std::size_t(2 + id / 8)] >> (id % 8) & 1) {
          if (id < 36) pos[id] = std::uint16_t(p[k] | p[k + 1] << 8);
          k += 2;
        }
    }
    if (ok) {
      const Bytes a = hw::kondo::rcb4::ack();
      reply.insert(reply.end(), a.begin(), a.end());
    }
    buf_.erase(buf_.begin(), buf_.begin() + long(n));
  }
  return mangle(this->reply, reply);
}

IcsBus::IcsBus() {
  for (auto& p : pos) p = 7500;
}

Bytes IcsBus::feed(std::span<const std::uint8_t> bytes) {
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
  Bytes reply;
  while (buf_.size() >= 3) {
    const std::uint8_t c = buf_[0];
    if ((c & 0xE0) == 0x80) {
      const int id = c & 0x1F;
      const std::uint16_t v = std::uint16_t(buf_[1] << 7 | buf_[2]);
      if (v != 0) pos[id] = v;
      Bytes r{buf_[0], buf_[1], buf_[2]};  // the adapter's echo (half duplex)
      const Bytes s{std::uint8_t(id), std::uint8_t(pos[id] >> 7 & 0x7F),
                    std::uint8_t(pos[id] & 0x7F)};
      const Bytes m = mangle(this->reply, s);
      r.insert(r.end(), m.begin(), m.end());
      reply.insert(reply.end(), r.begin(), r.end());
    }
    buf_.erase(buf_.begin(), buf_.begin() + 3);
  }
  return reply;
}

DynamixelBus::DynamixelBus(std::vector<int> i) : ids(std::move(i)) {
  for (int id : ids) {
    servo[id].table[hw::dynamixel::addr::kPresentPosition] = 0x00;
    servo[id].table[hw::dynamixel::addr::kPresentPosition + 1] = 0x08;  // 2048
  }
}

Bytes DynamixelBus::feed(std::span<const std::uint8_t> bytes) {
  namespace dx = hw::dynamixel;
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
  Bytes reply;
  for (;;) {
    if (buf_.size() < 10) break;
    const std::size_t len = std::size_t(buf_[5] | buf_[6] << 8);
    if (buf_.size() < 7 + len) break;
    const std::span<const std::uint8_t> p(buf_.data(), 7 + len);
    const bool crc_ok =
        dx::crc16(p.first(p.size() - 2)) == std::uint16_t(p[p.size() - 2] | p[p.size() - 1] << 8);
    const std::uint8_t id = p[4];
    const Bytes payload = dx::unstuff(p.subspan(7, len - 2));
    buf_.erase(buf_.begin(), buf_.begin() + long(7 + len));
    ++packets;
    if (!crc_ok || payload.empty()) continue;
    const bool known = std::find(ids.begin(), ids.end(), id) != ids.end();
    auto status = [&](std::uint8_t sid, Bytes params) {
      Bytes sp{0};
      sp.insert(sp.end(), params.begin(), params.end());
      const Bytes s = dx::packet(sid, dx::kStatus, sp);
      const Bytes m = mangle(this->reply, s);
      reply.insert(reply.end(), m.begin(), m.end());
    };
    const std::uint8_t inst = payload[0];
    if (inst == dx::kPing && known) status(id, {0x06, 0x04, 0x2A});
    if (inst == dx::kWrite && known && payload.size() >= 3) {
      const std::size_t a = std::size_t(payload[1] | payload[2] << 8);
      for (std::size_t k = 3; k < payload.size() && a + k - 3 < 256; ++k)
        servo[id].table[a + k - 3] = payload[k];
      status(id, {});
    }
    if (inst == dx::kRead && known && payload.size() >= 5) {
      const std::size_t a = std::size_t(payload[1] | payload[2] << 8);
      const std::size_t n = std::size_t(payload[3] | payload[4] << 8);
      Bytes d;
      for (std::size_t k = 0; k < n && a + k < 256; ++k) d.push_back(servo[id].table[a + k]);
      status(id, d);
    }
    if (inst == dx::kSyncWrite && payload.size() >= 5) {
      const std::size_t a = std::size_t(payload[1] | payload[2] << 8);
      const std::size_t n = std::size_t(payload[3] | payload[4] << 8);
      for (std::size_t k = 5; k + n < payload.size() + 1; k += 1 + n) {
        const std::uint8_t sid = payload[k];
        if (sid > 252) break;
        // The watchdog's rule: a servo with torque off ignores goal positions.
        if (a == dx::addr::kGoalPosition && !servo[sid].table[dx::addr::kTorqueEnable]) continue;
        for (std::size_t j = 0; j < n && a + j < 256; ++j)
          servo[sid].table[a + j] = payload[k + 1 + j];
        if (a == dx::addr::kGoalPosition)
          for (std::size_t j = 0; j < 4; ++j)
            servo[sid].table[dx::addr::kPresentPosition + j] = payload[k + 1 + j];
      }
    }
  }
  return reply;
}

}  // namespace mimic::test
