#include "base/atomic_batch.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "base/atomic_file.hpp"
#include "base/error.hpp"

namespace mimic {

namespace {
[[noreturn]] void fail(const std::string& path, const char* what, int err) {
  throw Error(path + ": " + what + ": " + std::strerror(err));
}
}  // namespace

AtomicFileBatch::~AtomicFileBatch() {
  for (const Pending& p : pending_) ::unlink(p.tmp.c_str());
}

void AtomicFileBatch::add(const std::string& path, std::string_view contents) {
  const std::filesystem::path target(path);
  const std::filesystem::path dir =
      target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  std::string tmpl = temporary_pattern(path);
  int fd = ::mkstemp(tmpl.data());
  if (fd < 0) fail(path, "cannot create a temporary file beside it", errno);
  const char* p = contents.data();
  std::size_t left = contents.size();
  int err = 0;
  while (left > 0) {
    ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      err = errno;
      break;
    }
    p += n;
    left -= std::size_t(n);
  }
  if (!err && ::fchmod(fd, 0644) != 0) err = errno;
  if (::close(fd) != 0 && !err) err = errno;
  if (err) {
    ::unlink(tmpl.c_str());
    fail(path, "cannot write", err);
  }
  pending_.push_back({tmpl, path, dir.string()});
}

void AtomicFileBatch::commit() {
  std::vector<std::string> dirs;
  for (const Pending& p : pending_)
    if (std::find(dirs.begin(), dirs.end(), p.dir) == dirs.end()) dirs.push_back(p.dir);
  // One sync per folder's filesystem makes every temporary durable before any rename.
  for (const std::string& d : dirs) {
    int fd = ::open(d.c_str(), O_RDONLY | O_DIRECTORY);
    if (fd < 0) fail(d, "cannot open the folder", errno);
    if (::syncfs(fd) != 0) {
      int err = errno;
      ::close(fd);
      fail(d, "cannot sync", err);
    }
    ::close(fd);
  }
  while (!pending_.empty()) {
    const Pending& p = pending_.back();
    if (::rename(p.tmp.c_str(), p.target.c_str()) != 0)
      fail(p.target, "cannot rename the temporary file over it", errno);
    pending_.pop_back();
  }
  for (const std::string& d : dirs) {
    int fd = ::open(d.c_str(), O_RDONLY | O_DIRECTORY);
    if (fd < 0) fail(d, "cannot open the folder", errno);
    ::fsync(fd);
    ::close(fd);
  }
}

}  // namespace mimic
