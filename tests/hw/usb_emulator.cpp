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
  return descriptors(DeviceDesc{vid, pid, 0x0100, true}, ifaces);
}

Bytes descriptors(const DeviceDesc& dev, const std::vector<InterfaceDesc>& ifaces) {
  Bytes d{18, 1, 0x00, 0x02, 0, 0, 0, 64};
  put16(d, dev.vid);
  put16(d, dev.pid);
  put16(d, dev.bcd_device);
  d.push_back(1), d.push_back(2), d.push_back(dev.serial_string ? 3 : 0), d.push_back(1);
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
  std::string s =
      std::string("P: ") + sys + "\nN: bus/usb/001/" + num +
      "\nE: SUBSYSTEM=usb\nE: DEVTYPE=usb_device\nE: DRIVER=usb\nE: BUSNUM=001\nE: "
      "DEVNUM=" +
      num + "\nE: DEVNAME=" + node + "\nA: busnum=1\\n\nA: devnum=" + std::to_string(devnum) +
      "\\n\nA: speed=" + std::to_string(model->speed_mbps()) + "\\n\nA: bConfigurationValue=1\\n\n";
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

}  // namespace mimic::test
