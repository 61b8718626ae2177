// The one way mimic reads a file from outside: regular files only, a size cap per kind of file
// checked before anything is read, and errors that name the path and say what is wrong.
//
// A FIFO (which would block forever without a writer), a directory, a device (/dev/zero would be
// read without end), a socket or a symbolic link loop is refused with one readable line. Files that
// can be large are streamed (InputFile, LineReader) instead of being read whole.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace mimic {

// What a file is, with its article (used in messages: "is a directory, not a model file") and the
// largest size
// accepted for it. Each parser declares its own kind beside its format (e.g. kModelFileKind in
// core/ipca.hpp).
struct FileKind {
  std::string_view what;
  std::uint64_t max_bytes;
};

// An open regular file. Move-only; closes on destruction.
class InputFile {
 public:
  // Throws mimic::Error "PATH: ..." when the path does not exist, cannot be opened, is not a
  // regular file (directory, FIFO, device, socket), is a symbolic link loop, or is larger than
  // kind.max_bytes. Never blocks on a FIFO.
  static InputFile open(const std::string& path, const FileKind& kind);

  InputFile(InputFile&& other) noexcept;
  InputFile& operator=(InputFile&& other) noexcept;
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;
  ~InputFile();

  const std::string& path() const { return path_; }
  const FileKind& kind() const { return kind_; }
  std::uint64_t size() const { return size_; }  // when opened
  // Reads up to n bytes; returns 0 at the end. Throws mimic::Error on a read error or when the
  // file grew past its kind's cap while being read.
  std::size_t read(char* buffer, std::size_t n);
  // The rest of the file.
  std::string read_all();

 private:
  InputFile(int fd, std::string path, FileKind kind, std::uint64_t size)
      : fd_(fd), path_(std::move(path)), kind_(kind), size_(size) {}
  int fd_ = -1;
  std::string path_;
  FileKind kind_{};
  std::uint64_t size_ = 0;
  std::uint64_t read_ = 0;
};

// A whole (small) file, checked as InputFile::open checks it.
std::string read_file(const std::string& path, const FileKind& kind);

// A file line by line in constant memory: at most max_line bytes per line (longer lines are
// refused with mimic::ParseError naming the line), a 64 KiB read buffer.
class LineReader {
 public:
  LineReader(const std::string& path, const FileKind& kind, std::size_t max_line);
  // The next line without its '\n' (a trailing '\r' is kept); false at the end of the file. The
  // view stays valid until the next call.
  bool next(std::string_view& line);
  // After next() returned false: whether the last line ended with '\n' (false for a truncated
  // file; true for an empty one).
  bool ended_with_newline() const { return ended_with_newline_; }
  std::size_t line_number() const { return line_no_; }
  const std::string& path() const { return file_.path(); }

 private:
  bool fill();
  [[noreturn]] void too_long() const;
  InputFile file_;
  std::size_t max_line_;
  std::string buf_;
  std::size_t begin_ = 0, end_ = 0;
  bool eof_ = false;
  bool ended_with_newline_ = true;
  std::size_t line_no_ = 0;
};

}  // namespace mimic
