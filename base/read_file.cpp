#include "base/read_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "base/error.hpp"

namespace mimic {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw Error(path + ": " + what);
}

std::string kind_name(const FileKind& k) { return std::string(k.what); }  // with its article

std::string bytes(std::uint64_t n) {
  if (n >= (1u << 20) && n % (1u << 20) == 0) return std::to_string(n >> 20) + " MiB";
  if (n >= (1u << 10) && n % (1u << 10) == 0) return std::to_string(n >> 10) + " KiB";
  return std::to_string(n) + " bytes";
}

}  // namespace

InputFile InputFile::open(const std::string& path, const FileKind& kind) {
  if (path.empty()) throw Error("no file given (an empty path) for " + kind_name(kind));
  // O_NONBLOCK: opening a FIFO without a writer would otherwise block forever; regular files
  // ignore the flag.
  int fd = ::open(path.c_str(), O_RDONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    if (err == ELOOP)
      fail(path, "cannot open: too many levels of symbolic links (a symbolic link loop?)");
    struct stat st {};
    if (err == ENXIO && ::stat(path.c_str(), &st) == 0 && S_ISSOCK(st.st_mode))
      fail(path, "is a socket, not " + kind_name(kind) + " (mimic reads regular files only)");
    fail(path, std::string("cannot open: ") + std::strerror(err));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    fail(path, std::string("cannot read: ") + std::strerror(err));
  }
  const char* not_regular = nullptr;
  if (S_ISDIR(st.st_mode))
    not_regular = "is a directory";
  else if (S_ISFIFO(st.st_mode))
    not_regular = "is a FIFO (named pipe)";
  else if (S_ISCHR(st.st_mode))
    not_regular = "is a character device";
  else if (S_ISBLK(st.st_mode))
    not_regular = "is a block device";
  else if (S_ISSOCK(st.st_mode))
    not_regular = "is a socket";
  else if (!S_ISREG(st.st_mode))
    not_regular = "is not a regular file";
  if (not_regular) {
    ::close(fd);
    fail(path, std::string(not_regular) + ", not " + kind_name(kind) +
                   " (mimic reads regular files only)");
  }
  const auto size = static_cast<std::uint64_t>(st.st_size);
  if (size > kind.max_bytes) {
    ::close(fd);
    fail(path, "is " + std::to_string(size) + " bytes, larger than the " + bytes(kind.max_bytes) +
                   " " + kind_name(kind) + " may have");
  }
  // Back to blocking reads.
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags >= 0) ::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
  return InputFile(fd, path, kind, size);
}

InputFile::InputFile(InputFile&& o) noexcept
    : fd_(o.fd_), path_(std::move(o.path_)), kind_(o.kind_), size_(o.size_), read_(o.read_) {
  o.fd_ = -1;
}

InputFile& InputFile::operator=(InputFile&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    path_ = std::move(o.path_);
    kind_ = o.kind_;
    size_ = o.size_;
    read_ = o.read_;
    o.fd_ = -1;
  }
  return *this;
}

InputFile::~InputFile() {
  if (fd_ >= 0) ::close(fd_);
}

std::size_t InputFile::read(char* buffer, std::size_t n) {
  if (fd_ < 0 || n == 0) return 0;
  for (;;) {
    const ssize_t got = ::read(fd_, buffer, n);
    if (got < 0) {
      if (errno == EINTR) continue;
      fail(path_, std::string("cannot read: ") + std::strerror(errno));
    }
    read_ += std::uint64_t(got);
    if (read_ > kind_.max_bytes)
      fail(path_, "grew past the " + bytes(kind_.max_bytes) + " " + kind_name(kind_) +
                      " may have while it was read");
    return std::size_t(got);
  }
}

std::string InputFile::read_all() {
  std::string out;
  // The size at open is a hint (the file may change); reading goes on to the end either way,
  // bounded by the cap.
  out.resize(std::size_t(size_ > read_ ? size_ - read_ : 0) + 1);
  std::size_t have = 0;
  for (;;) {
    if (have == out.size()) out.resize(out.size() < 4096 ? 4096 : out.size() * 2);
    const std::size_t got = read(out.data() + have, out.size() - have);
    if (got == 0) break;
    have += got;
  }
  out.resize(have);
  return out;
}

std::string read_file(const std::string& path, const FileKind& kind) {
  return InputFile::open(path, kind).read_all();
}

LineReader::LineReader(const std::string& path, const FileKind& kind, std::size_t max_line)
    : file_(InputFile::open(path, kind)), max_line_(max_line) {
  buf_.resize(std::max<std::size_t>(65536, max_line + 2));
}

bool LineReader::fill() {
  if (eof_) return false;
  if (begin_ > 0) {
    std::memmove(buf_.data(), buf_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
  }
  const std::size_t got = file_.read(buf_.data() + end_, buf_.size() - end_);
  if (got == 0) {
    eof_ = true;
    return false;
  }
  end_ += got;
  return true;
}

void LineReader::too_long() const {
  throw ParseError(file_.path(), line_no_, max_line_ + 1,
                   "line longer than " + std::to_string(max_line_) + " bytes (binary data?)");
}

bool LineReader::next(std::string_view& line) {
  std::size_t scanned = begin_;
  for (;;) {
    const void* nl = std::memchr(buf_.data() + scanned, '\n', end_ - scanned);
    if (nl) {
      const std::size_t at = std::size_t(static_cast<const char*>(nl) - buf_.data());
      line = std::string_view(buf_.data() + begin_, at - begin_);
      begin_ = at + 1;
      ++line_no_;
      if (line.size() > max_line_) too_long();
      return true;
    }
    scanned = end_;
    if (end_ - begin_ > max_line_ + 1) {
      ++line_no_;
      too_long();
    }
    const std::size_t before = begin_;
    if (!fill()) {
      if (end_ == begin_) return false;  // ended with '\n' (or empty)
      ended_with_newline_ = false;
      line = std::string_view(buf_.data() + begin_, end_ - begin_);
      begin_ = end_;
      ++line_no_;
      return true;
    }
    scanned -= before - begin_;  // fill() moved the data to the front
  }
}

}  // namespace mimic
