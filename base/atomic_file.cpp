#include "base/atomic_file.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "base/error.hpp"

namespace mimic {

namespace {
[[noreturn]] void fail(const std::string& path, const char* what, int err) {
  throw Error(path + ": " + what + ": " + std::strerror(err));
}

std::filesystem::path folder_of(const std::filesystem::path& target) {
  return target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
}
}  // namespace

std::string temporary_pattern(const std::string& path) {
  const std::filesystem::path target(path);
  return (folder_of(target) / ("." + target.filename().string() + ".tmp-XXXXXX")).string();
}

void write_file_atomically(const std::string& path, std::string_view contents) {
  const std::filesystem::path dir = folder_of(path);
  std::string tmpl = temporary_pattern(path);
  int fd = mkstemp(tmpl.data());
  if (fd < 0) fail(path, "cannot create a temporary file beside it", errno);
  const char* p = contents.data();
  std::size_t left = contents.size();
  while (left > 0) {
    ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      int err = errno;
      ::close(fd);
      ::unlink(tmpl.c_str());
      fail(path, "cannot write", err);
    }
    p += n;
    left -= std::size_t(n);
  }
  if (::fchmod(fd, 0644) != 0 || ::fsync(fd) != 0) {
    int err = errno;
    ::close(fd);
    ::unlink(tmpl.c_str());
    fail(path, "cannot sync", err);
  }
  if (::close(fd) != 0) {
    int err = errno;
    ::unlink(tmpl.c_str());
    fail(path, "cannot close", err);
  }
  if (::rename(tmpl.c_str(), path.c_str()) != 0) {
    int err = errno;
    ::unlink(tmpl.c_str());
    fail(path, "cannot rename the temporary file over it", err);
  }
  int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

std::size_t remove_stale_temporaries(const std::string& path) {
  const std::filesystem::path target(path);
  const std::filesystem::path dir = folder_of(target);
  const std::string prefix = "." + target.filename().string() + ".tmp-";
  std::size_t removed = 0;
  DIR* d = ::opendir(dir.c_str());
  if (!d) return 0;
  while (dirent* e = ::readdir(d)) {
    const std::string_view name = e->d_name;
    // mkstemp's suffix is six characters.
    if (name.size() == prefix.size() + 6 && name.substr(0, prefix.size()) == prefix &&
        ::unlinkat(::dirfd(d), e->d_name, 0) == 0)
      ++removed;
  }
  ::closedir(d);
  return removed;
}

std::string WriterLock::lock_path(const std::string& path) {
  const std::filesystem::path target(path);
  return (folder_of(target) / ("." + target.filename().string() + ".lock")).string();
}

WriterLock WriterLock::acquire(const std::string& path, std::string_view who) {
  const std::string lp = lock_path(path);
  int fd = ::open(lp.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd < 0) fail(path, "cannot create its lock file", errno);
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    std::string holder;
    if (err == EWOULDBLOCK) {
      char buf[256];
      const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
      if (n > 0) {
        holder.assign(buf, std::size_t(n));
        while (!holder.empty() && (holder.back() == '\n' || holder.back() == '\0'))
          holder.pop_back();
      }
    }
    ::close(fd);
    if (err != EWOULDBLOCK) fail(path, "cannot lock it", err);
    throw Error(path + " is being written by another process" +
                (holder.empty() ? std::string() : " (" + holder + ")") +
                "; two writers would lose one's learning. Stop the other one or write to another "
                "file (lock file " +
                lp + ")");
  }
  // Say who holds it, for the message the next writer gets.
  const std::string text = "pid " + std::to_string(::getpid()) + ", " + std::string(who) + "\n";
  if (::ftruncate(fd, 0) == 0) {
    [[maybe_unused]] const ssize_t n = ::pwrite(fd, text.data(), text.size(), 0);
  }
  WriterLock l;
  l.fd_ = fd;
  l.path_ = path;
  return l;
}

WriterLock::WriterLock(WriterLock&& o) noexcept : fd_(o.fd_), path_(std::move(o.path_)) {
  o.fd_ = -1;
}

WriterLock& WriterLock::operator=(WriterLock&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    path_ = std::move(o.path_);
    o.fd_ = -1;
  }
  return *this;
}

WriterLock::~WriterLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the flock
}

}  // namespace mimic
