// Writing files so that a crash never leaves a half-written one: temp file in the same folder,
// fsync, rename over the target, fsync the folder. And the advisory lock that keeps two processes
// from writing one file.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace mimic {

// Throws mimic::Error naming the path and the system's reason.
void write_file_atomically(const std::string& path, std::string_view contents);

// The temporary name write_file_atomically uses beside `path`: ".NAME.tmp-XXXXXX".
std::string temporary_pattern(const std::string& path);

// Removes the temporaries a killed writer left beside `path` (".NAME.tmp-*"); returns how many.
// Only safe while holding the path's WriterLock (or when no other process writes it).
std::size_t remove_stale_temporaries(const std::string& path);

// An exclusive advisory lock (flock) for the one process that writes `path`, on the lock file
// ".NAME.lock" beside it (created when missing, never removed: removing it would let two writers
// lock two different files). The kernel drops the lock when the process ends, even by SIGKILL.
class WriterLock {
 public:
  WriterLock() = default;
  // Takes the lock without waiting, or throws mimic::Error "PATH is being written by another
  // process (pid N, WHO)". `who` says what holds it (e.g. "ipca model-location").
  static WriterLock acquire(const std::string& path, std::string_view who);
  WriterLock(WriterLock&& o) noexcept;
  WriterLock& operator=(WriterLock&& o) noexcept;
  WriterLock(const WriterLock&) = delete;
  WriterLock& operator=(const WriterLock&) = delete;
  ~WriterLock();

  bool held() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }
  static std::string lock_path(const std::string& path);

 private:
  int fd_ = -1;
  std::string path_;
};

}  // namespace mimic
