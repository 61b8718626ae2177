// How subcommands of `mimic` plug in: each file under pipelines/cli/ defines its commands and
// registers them with MIMIC_COMMAND, so adding a command touches no other file.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <functional>
#include <string>

#include "pipelines/cli/progress.hpp"

namespace mimic::cli {

// Adds one or more subcommands to `root`. A subcommand's callback does the work and sets the exit
// code with set_exit(); failures are reported by throwing mimic::Error (printed as "mimic: error:
// ...", exit status 1) or CLI::Error (usage, exit status 2).
using Setup = std::function<void(CLI::App& root)>;

struct Registrar {
  Registrar(int order, Setup setup);
};

// Returns the subcommand `name` of `parent`, creating it (as a group that requires a subcommand of
// its own) on first use, so several files can add to `mimic markers ...`.
CLI::App& group(CLI::App& parent, const std::string& name, const std::string& description);

void set_exit(int code);
int exit_code();

// True when stderr is a terminal.
bool stderr_is_tty();

// Adds `-q,--quiet` to a subcommand whose work can take long: no progress display (progress.hpp).
// Returns the option so a command can also use the flag for its own output.
CLI::Option* add_quiet_flag(CLI::App* cmd, const std::string& help = "No progress display");

}  // namespace mimic::cli

#define MIMIC_CLI_CAT2(a, b) a##b
#define MIMIC_CLI_CAT(a, b) MIMIC_CLI_CAT2(a, b)
// MIMIC_COMMAND(order, [](CLI::App& root) { ... }); order sorts `mimic --help`.
#define MIMIC_COMMAND(order, fn) \
  static const ::mimic::cli::Registrar MIMIC_CLI_CAT(mimic_command_, __LINE__)(order, fn)
