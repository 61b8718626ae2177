// Runs `mimic run PIPELINE --set ...` as a child process: the studio drives the shipped pipelines
// through exactly the code `mimic run` uses, and a crash or a hang in a pipeline cannot take the
// page's server with it.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace mimic::studio {

struct RunOutcome {
  int exit_code = -1;      // mimic run's exit status (0 = done); -1 when it did not exit normally
  std::string errors;      // what it printed on stderr (its error lines), trimmed to 8 KiB
  nlohmann::json summary;  // its --json summary (element_messages, frames, ...), or null
};

class PipelineRunner {
 public:
  // `mimic` is the executable to run (this one); `work_dir` holds the summaries and logs.
  PipelineRunner(std::filesystem::path mimic, std::filesystem::path work_dir);

  // Runs `mimic run <pipeline> --set k=v ... --json <summary> -q` and waits for it. Throws
  // mimic::Error when the child cannot be started.
  RunOutcome run(const std::filesystem::path& pipeline, const std::vector<std::string>& sets,
                 const std::string& tag);
  // Asks the running child (if any) to stop, as Ctrl-C would (it ends cleanly, saving files).
  void interrupt();

 private:
  std::filesystem::path mimic_, work_dir_;
  std::mutex mutex_;
  pid_t child_ = -1;
};

}  // namespace mimic::studio
