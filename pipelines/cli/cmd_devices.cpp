// mimic devices: the servo controllers attached over USB (model, serial, channels), and the
// servosink device= value that drives each.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "hw/servo_controller.hpp"
#include "pipelines/cli/command.hpp"

namespace {

struct DevicesOptions {
  std::string json;
};

void run_devices(const DevicesOptions& o) {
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
  c->add_option("--json", opts->json, "Also write the list as JSON to FILE");
  c->callback([opts] { run_devices(*opts); });
});
