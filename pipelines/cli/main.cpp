// mimic: the command line. Subcommands register themselves (see command.hpp).
#include <unistd.h>

#include <algorithm>
#include <iostream>
#include <map>
#include <vector>

#include "base/error.hpp"
#include "pipelines/cli/command.hpp"

namespace mimic::cli {

namespace {
std::multimap<int, Setup>& registry() {
  static std::multimap<int, Setup> r;
  return r;
}
int g_exit = 0;
}  // namespace

Registrar::Registrar(int order, Setup setup) { registry().emplace(order, std::move(setup)); }

CLI::App& group(CLI::App& parent, const std::string& name, const std::string& description) {
  for (CLI::App* sub : parent.get_subcommands([](const CLI::App*) { return true; }))
    if (sub->get_name() == name) return *sub;
  CLI::App* g = parent.add_subcommand(name, description);
  g->require_subcommand(1);
  return *g;
}

void set_exit(int code) { g_exit = code; }
int exit_code() { return g_exit; }

bool stderr_is_tty() { return isatty(STDERR_FILENO) == 1; }

CLI::Option* add_quiet_flag(CLI::App* cmd, const std::string& help) {
  return cmd->add_flag_callback(
      "-q,--quiet", [] { set_progress_quiet(true); }, help);
}

}  // namespace mimic::cli

int main(int argc, char** argv) {
  CLI::App app{
      "mimic: learns behaviours by watching markers, synthesises new ones and plays them on a "
      "virtual or real robot."};
  app.name("mimic");
  app.set_version_flag("--version", std::string("mimic ") + MIMIC_VERSION);
  app.require_subcommand(1);
  for (auto& [order, setup] : mimic::cli::registry()) setup(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // app.exit prints the help or the usage error; its own codes (e.g. 106 for a missing
    // argument) are folded into the documented ones: --help gives 0, usage errors 2.
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const mimic::Error& e) {
    std::cerr << "mimic: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "mimic: error: " << e.what() << "\n";
    return 1;
  }
  return mimic::cli::exit_code();
}
