// Helpers for the command's tests: run the built mimic as a user would.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace mimic_run_test {

namespace fs = std::filesystem;

struct Result {
  int code = -1;
  std::string out;
  std::string err;
};

// A fresh folder under MIMIC_TEST_TMP for one test.
inline fs::path temp_dir(const std::string& name) {
  const char* base = std::getenv("MIMIC_TEST_TMP");
  fs::path dir = fs::path(base ? base : "/tmp") / ("run-" + name + "-" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

inline fs::path write(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
  return path;
}

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

// A running mimic with its stdout and stderr on pipes (or stderr on a pseudo-terminal).
class Child {
 public:
  Child(const std::vector<std::string>& args, const fs::path& cwd, bool tty_stderr = false) {
    int out[2], err[2];
    if (pipe(out) != 0) std::abort();
    int master = -1, slave = -1;
    if (tty_stderr) {
      if (openpty(&master, &slave, nullptr, nullptr, nullptr) != 0) std::abort();
      err[0] = master;
      err[1] = slave;
    } else if (pipe(err) != 0) {
      std::abort();
    }
    pid_ = fork();
    if (pid_ == 0) {
      const int null_in = open("/dev/null", O_RDONLY);  // never waits for the test's stdin
      if (null_in >= 0) dup2(null_in, 0);
      dup2(out[1], 1);
      dup2(err[1], 2);
      close(out[0]);
      close(err[0]);
      if (chdir(cwd.c_str()) != 0) _exit(127);
      std::vector<char*> argv;
      std::string cli = MIMIC_CLI;
      argv.push_back(cli.data());
      std::vector<std::string> copy = args;
      for (std::string& a : copy) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(MIMIC_CLI, argv.data());
      _exit(127);
    }
    close(out[1]);
    close(err[1]);
    out_fd_ = out[0];
    err_fd_ = err[0];
  }
  ~Child() {
    if (pid_ > 0 && code_ < 0) {
      kill(pid_, SIGKILL);
      wait();
    }
    if (out_fd_ >= 0) close(out_fd_);
    if (err_fd_ >= 0) close(err_fd_);
  }

  // Reads until stderr contains `text` or `seconds` pass; true when found.
  bool wait_for_stderr(const std::string& text, double seconds = 10) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (err_.find(text) == std::string::npos) {
      if (std::chrono::steady_clock::now() > end) return false;
      if (!pump(100)) return err_.find(text) != std::string::npos;
    }
    return true;
  }

  void signal(int sig) { kill(pid_, sig); }

  // Waits for the exit (killing after `seconds`); returns the exit status (128+N for signal N).
  Result wait(double seconds = 20) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (pump(100)) {
      if (std::chrono::steady_clock::now() > end) {
        kill(pid_, SIGKILL);
        break;
      }
    }
    int status = 0;
    waitpid(pid_, &status, 0);
    code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return {code_, out_, err_};
  }

 private:
  // Reads what is there; false once both streams are closed.
  bool pump(int timeout_ms) {
    pollfd fds[2] = {{out_fd_, POLLIN, 0}, {err_fd_, POLLIN, 0}};
    const int n = (out_fd_ >= 0) + (err_fd_ >= 0);
    if (n == 0) return false;
    if (poll(fds, 2, timeout_ms) <= 0) return true;
    char buf[4096];
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      const ssize_t r = read(fds[i].fd, buf, sizeof buf);
      if (r <= 0) {
        close(fds[i].fd);
        (i == 0 ? out_fd_ : err_fd_) = -1;
      } else {
        (i == 0 ? out_ : err_).append(buf, static_cast<std::size_t>(r));
      }
    }
    return out_fd_ >= 0 || err_fd_ >= 0;
  }

  pid_t pid_ = -1;
  int out_fd_ = -1, err_fd_ = -1;
  int code_ = -1;
  std::string out_, err_;
};

// Runs mimic in `cwd` to its end (killed after `seconds`).
inline Result mimic(const std::vector<std::string>& args, const fs::path& cwd,
                    double seconds = 120) {
  Child c(args, cwd);
  return c.wait(seconds);
}

}  // namespace mimic_run_test
