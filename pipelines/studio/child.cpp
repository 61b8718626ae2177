#include "pipelines/studio/child.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "base/error.hpp"

extern char** environ;

namespace mimic::studio {

namespace fs = std::filesystem;

PipelineRunner::PipelineRunner(fs::path mimic, fs::path work_dir)
    : mimic_(std::move(mimic)), work_dir_(std::move(work_dir)) {}

RunOutcome PipelineRunner::run(const fs::path& pipeline, const std::vector<std::string>& sets,
                               const std::string& tag) {
  const fs::path summary = work_dir_ / (tag + ".json");
  const fs::path log = work_dir_ / (tag + ".log");
  std::error_code ec;
  fs::remove(summary, ec);
  std::vector<std::string> args = {mimic_.string(), "run", pipeline.string()};
  for (const std::string& s : sets) {
    args.push_back("--set");
    args.push_back(s);
  }
  args.insert(args.end(), {"--json", summary.string(), "-q"});
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0600);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  // The studio blocks SIGINT/SIGTERM in its threads (one thread waits for them); the child must
  // get them back, with default handlers.
  sigset_t none, def;
  sigemptyset(&none);
  sigemptyset(&def);
  sigaddset(&def, SIGINT);
  sigaddset(&def, SIGTERM);
  sigaddset(&def, SIGPIPE);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &def);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, mimic_.c_str(), &fa, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) throw Error("cannot start " + mimic_.string() + ": " + std::strerror(rc));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    child_ = pid;
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    child_ = -1;
  }
  RunOutcome out;
  out.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream lf(log);
  std::ostringstream text;
  text << lf.rdbuf();
  out.errors = text.str();
  if (out.errors.size() > 8192) out.errors = "..." + out.errors.substr(out.errors.size() - 8192);
  std::ifstream sf(summary);
  if (sf) {
    try {
      out.summary = nlohmann::json::parse(sf);
    } catch (const nlohmann::json::exception&) {
      out.summary = nullptr;
    }
  }
  return out;
}

void PipelineRunner::interrupt() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (child_ > 0) kill(child_, SIGINT);
}

}  // namespace mimic::studio
