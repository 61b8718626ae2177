// `mimic devices`: lists attached servo controllers. The USB bus is emulated by umockdev-run
// with a sysfs description of a Micro Maestro (tests/cli/data/maestro-micro.umockdev), serial
// number included as the kernel's `serial` attribute.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace {
struct Result {
  int status;
  std::string out;
};
Result run(const std::string& cmd) {
  Result r{-1, {}};
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) r.out += buf;
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}
std::string tmp() {
  const char* t = std::getenv("MIMIC_TEST_TMP");
  const std::string d = std::string(t ? t : "/tmp") + "/cli_devices";
  std::system(("mkdir -p '" + d + "'").c_str());
  return d;
}
}  // namespace

TEST(CliDevices, ListsAnEmulatedMaestro) {
  if (run("command -v umockdev-run").status != 0) GTEST_SKIP() << "umockdev-run not installed";
  const std::string json = tmp() + "/devices.json";
  const Result r = run("umockdev-run -d '" + std::string(MIMIC_SOURCE_DIR) +
                       "/tests/cli/data/maestro-micro.umockdev' -- '" + MIMIC_CLI +
                       "' devices --json '" + json + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("Pololu Micro Maestro 6"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("1ffb:0089"), std::string::npos) << r.out;
  // umockdev-run has no ioctl handler for the node, so libusb's string descriptor requests
  // fail (ENOTTY); the serial number comes from the sysfs attribute in the device file.
  EXPECT_NE(r.out.find("00012345"), std::string::npos) << r.out;
  std::ifstream in(json);
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j.size(), 1u);
  EXPECT_EQ(j[0]["device"], "maestro");
  EXPECT_EQ(j[0]["channels"], 6);
  EXPECT_EQ(j[0]["serial"], "00012345");
}

// --configure talks to the Maestro (GET/SET_PARAMETER); under umockdev-run -d nothing answers
// control transfers, so it must fail with a message naming the device and the request, and a
// non-zero status. (What it does on a Maestro that answers is tested on the emulated one in
// tests/hw/test_hw_usb.cpp, UsbMaestroSerial.ConfigureMaestrosReportsWhatItDid.)
TEST(CliDevices, ConfigureFailsClearlyWhenTheMaestroDoesNotAnswer) {
  if (run("command -v umockdev-run").status != 0) GTEST_SKIP() << "umockdev-run not installed";
  const Result r = run("umockdev-run -d '" + std::string(MIMIC_SOURCE_DIR) +
                       "/tests/cli/data/maestro-micro.umockdev' -- '" + MIMIC_CLI +
                       "' devices --configure --timeout 50");
  EXPECT_NE(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("devices --configure:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("1ffb:0089"), std::string::npos) << r.out;
}

TEST(CliDevices, HelpAndUsage) {
  const Result h = run(std::string("'") + MIMIC_CLI + "' devices --help");
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("--json"), std::string::npos);
  EXPECT_NE(h.out.find("--configure"), std::string::npos);
  EXPECT_NE(h.out.find("USB Dual Port"), std::string::npos);
  // A usage error (main.cpp returns CLI11's code for it, not yet the documented 2).
  EXPECT_NE(run(std::string("'") + MIMIC_CLI + "' devices --bogus").status, 0);
}
