// mimic devices: the servo controllers attached over USB (model, serial, channels), and the
// servosink device= value that drives each. --configure sets every Maestro's serial mode to USB
// Dual Port (and CRC off), which device=maestro-serial needs.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "hw/servo_controller.hpp"
#include "pipelines/cli/command.hpp"

namespace {

struct DevicesOptions {
  std::string json;
  bool configure = false;
  std::string serial;
  int timeout_ms = 200;
};

void run_configure(const DevicesOptions& o) {
  std::vector<std::string> done;
  try {
    done = mimic::hw::configure_maestros(o.serial, o.timeout_ms);
  } catch (const mimic::Error& e) {
    throw mimic::Error(std::string("devices --configure: ") + e.what());
  }
  nlohmann::json j = nlohmann::json::array();
  for (const std::string& d : done) {
    std::cout << d << "\n";
    j.push_back(d);
  }
  if (!o.json.empty()) mimic::write_file_atomically(o.json, j.dump(2) + "\n");
}

void run_devices(const DevicesOptions& o) {
  if (o.configure) return run_configure(o);
  std::vector<mimic::hw::DetectedController> found;
  try {
    found = mimic::hw::detect_controllers();
  } catch (const mimic::Error& e) {
    throw mimic::Error(std::string("cannot list USB devices: ") + e.what() +
                       " (is /dev/bus/usb there and readable?)");
  }
  nlohmann::json j = nlohmann::json::array();
  for (const auto& d : found) {
    char id[16];
    std::snprintf(id, sizeof id, "%04x:%04x", d.usb.vendor_id, d.usb.product_id);
    j.push_back({{"device", d.device},
                 {"model", d.model},
                 {"serial", d.serial},
                 {"channels", d.channels},
                 {"usb_id", id},
                 {"bus", d.usb.bus},
                 {"address", d.usb.address}});
  }
  if (!o.json.empty()) mimic::write_file_atomically(o.json, j.dump(2) + "\n");
  if (found.empty()) {
    std::cout << "no servo controllers found (Pololu Maestro 1ffb:0089-008c, Kondo 165c:*, FTDI "
                 "0403:6001/6010/6011/6014/6015, Silicon Labs CP210x 10c4:ea60)\n";
    return;
  }
  std::printf("%-24s %-44s %-12s %-8s %s\n", "DEVICE", "MODEL", "SERIAL", "CHANNELS", "USB");
  for (const auto& d : found) {
    char id[16];
    std::snprintf(id, sizeof id, "%04x:%04x", d.usb.vendor_id, d.usb.product_id);
    const std::string ch = d.channels ? std::to_string(d.channels) : "bus";
    std::printf("%-24s %-44s %-12s %-8s %s bus %d address %d\n", d.device.c_str(), d.model.c_str(),
                d.serial.empty() ? "-" : d.serial.c_str(), ch.c_str(), id, d.usb.bus,
                d.usb.address);
  }
}

}  // namespace

MIMIC_COMMAND(80, [](CLI::App& root) {
  auto opts = std::make_shared<DevicesOptions>();
  CLI::App* c = root.add_subcommand(
      "devices",
      "List the servo controllers attached over USB: model, serial number, channels, and the "
      "servosink device= that drives each (CHANNELS 'bus' = as many as the servo bus behind an "
      "adapter holds)");
  c->add_option("--json", opts->json,
                "Also write the list (or, with --configure, what was done) "
                "as JSON to FILE");
  c->add_flag("--configure", opts->configure,
              "Set each attached Pololu Maestro's serial mode to USB Dual Port and CRC off (stored "
              "in the Maestro), so that servosink device=maestro-serial can drive it through its "
              "virtual COM port; prints what each was and what it is now");
  c->add_option("--serial", opts->serial,
                "With --configure: only the Maestro with this serial "
                "number");
  c->add_option("--timeout", opts->timeout_ms, "USB request timeout in ms")
      ->check(CLI::Range(1, 10000));
  c->callback([opts] { run_devices(*opts); });
});
