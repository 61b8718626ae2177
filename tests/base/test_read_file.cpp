// The bounded reader: regular files only, a cap per kind checked before reading, streaming lines.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "base/error.hpp"
#include "base/read_file.hpp"
#include "base_test_util.hpp"

using mimic::test::error_of;
namespace fs = std::filesystem;

namespace {
constexpr mimic::FileKind kSmall{"a test file", 100};

void write(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }
}  // namespace

TEST(ReadFile, ReadsARegularFileWhole) {
  const fs::path d = mimic::test::fresh_dir("read");
  write(d / "a", "hello\nworld");
  EXPECT_EQ(mimic::read_file((d / "a").string(), kSmall), "hello\nworld");
  write(d / "empty", "");
  EXPECT_EQ(mimic::read_file((d / "empty").string(), kSmall), "");
  fs::remove_all(d);
}

TEST(ReadFile, ADirectoryIsReportedAsADirectory) {
  const fs::path d = mimic::test::fresh_dir("dir");
  EXPECT_EQ(error_of([&] { mimic::read_file(d.string(), kSmall); }),
            d.string() + ": is a directory, not a test file (mimic reads regular files only)");
  fs::remove_all(d);
}

// A FIFO without a writer used to block the reader forever.
TEST(ReadFile, AFifoIsRefusedAtOnceWithoutBlocking) {
  const fs::path d = mimic::test::fresh_dir("fifo");
  const std::string f = (d / "pipe").string();
  ASSERT_EQ(::mkfifo(f.c_str(), 0644), 0);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(error_of([&] { mimic::read_file(f, kSmall); }),
            f + ": is a FIFO (named pipe), not a test file (mimic reads regular files only)");
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  fs::remove_all(d);
}

// /dev/zero used to be read without end (to about 2 GB, then an abort).
TEST(ReadFile, ADeviceIsRefusedBeforeAnythingIsRead) {
  EXPECT_EQ(error_of([&] { mimic::read_file("/dev/zero", kSmall); }),
            "/dev/zero: is a character device, not a test file (mimic reads regular files only)");
  EXPECT_NE(error_of([&] { mimic::InputFile::open("/dev/null", kSmall); }).find("device"),
            std::string::npos);
}

TEST(ReadFile, ASocketIsRefused) {
  const fs::path d = mimic::test::fresh_dir("sock");
  const std::string path = (d / "s").string();
  int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  ASSERT_LT(path.size(), sizeof a.sun_path);
  std::copy(path.begin(), path.end(), a.sun_path);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  EXPECT_NE(
      error_of([&] { mimic::read_file(path, kSmall); }).find(": is a socket, not a test file"),
      std::string::npos);
  ::close(fd);
  fs::remove_all(d);
}

// A symbolic link loop used to escape as std::filesystem::filesystem_error.
TEST(ReadFile, ASymlinkLoopIsAReadableMimicError) {
  const fs::path d = mimic::test::fresh_dir("loop");
  fs::create_symlink(d / "b", d / "a");
  fs::create_symlink(d / "a", d / "b");
  const std::string a = (d / "a").string();
  try {
    mimic::read_file(a, kSmall);
    FAIL() << "no error";
  } catch (const mimic::Error& e) {
    EXPECT_EQ(std::string(e.what()),
              a + ": cannot open: too many levels of symbolic links (a symbolic link loop?)");
  }
  fs::remove_all(d);
}

TEST(ReadFile, MissingAndUnreadableFilesNameThePath) {
  const fs::path d = mimic::test::fresh_dir("missing");
  EXPECT_EQ(error_of([&] { mimic::read_file((d / "none").string(), kSmall); }),
            (d / "none").string() + ": cannot open: No such file or directory");
  EXPECT_EQ(error_of([&] { mimic::read_file("", kSmall); }),
            "no file given (an empty path) for a test file");
  fs::remove_all(d);
}

TEST(ReadFile, TheCapIsCheckedBeforeReading) {
  const fs::path d = mimic::test::fresh_dir("cap");
  write(d / "big", std::string(101, 'x'));
  write(d / "fits", std::string(100, 'x'));
  EXPECT_EQ(mimic::read_file((d / "fits").string(), kSmall).size(), 100u);
  EXPECT_EQ(
      error_of([&] { mimic::read_file((d / "big").string(), kSmall); }),
      (d / "big").string() + ": is 101 bytes, larger than the 100 bytes a test file may have");
  constexpr mimic::FileKind kMiB{"a model file", 1u << 20};
  const std::string sparse = (d / "sparse").string();
  {
    int fd = ::open(sparse.c_str(), O_WRONLY | O_CREAT, 0644);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::ftruncate(fd, (1 << 20) + 1), 0);  // sparse: nothing is written or read
    ::close(fd);
  }
  EXPECT_EQ(error_of([&] { mimic::read_file(sparse, kMiB); }),
            sparse + ": is 1048577 bytes, larger than the 1 MiB a model file may have");
  fs::remove_all(d);
}

TEST(ReadFile, SymlinksToRegularFilesAreFollowed) {
  const fs::path d = mimic::test::fresh_dir("link");
  write(d / "real", "data");
  fs::create_symlink(d / "real", d / "link");
  EXPECT_EQ(mimic::read_file((d / "link").string(), kSmall), "data");
  fs::remove_all(d);
}

TEST(LineReader, StreamsLinesAndSaysWhetherTheLastOneEnded) {
  const fs::path d = mimic::test::fresh_dir("lines");
  constexpr mimic::FileKind kAny{"a text file", 1u << 30};
  // Lines that straddle the 64 KiB read buffer.
  std::string text;
  std::vector<std::string> want;
  for (int i = 0; i < 3000; ++i) {
    want.push_back(std::string(std::size_t(i % 97), char('a' + i % 26)) + "\r");
    text += want.back() + "\n";
  }
  write(d / "t", text + "last");
  mimic::LineReader in((d / "t").string(), kAny, 200);
  std::string_view line;
  std::size_t n = 0;
  while (in.next(line)) {
    if (n < want.size()) {
      ASSERT_EQ(line, want[n]) << n;
      EXPECT_TRUE(in.ended_with_newline());
    } else {
      EXPECT_EQ(line, "last");
      EXPECT_FALSE(in.ended_with_newline());
    }
    ++n;
  }
  EXPECT_EQ(n, want.size() + 1);
  EXPECT_EQ(in.line_number(), want.size() + 1);
  EXPECT_FALSE(in.ended_with_newline());

  write(d / "e", "");
  mimic::LineReader empty((d / "e").string(), kAny, 200);
  EXPECT_FALSE(empty.next(line));
  EXPECT_TRUE(empty.ended_with_newline());
  fs::remove_all(d);
}

TEST(LineReader, ALineLongerThanTheLimitIsRefusedWithItsLineNumber) {
  const fs::path d = mimic::test::fresh_dir("long");
  constexpr mimic::FileKind kAny{"a text file", 1u << 30};
  write(d / "t", "short\n" + std::string(300000, 'x') + "\n");
  mimic::LineReader in((d / "t").string(), kAny, 1000);
  std::string_view line;
  ASSERT_TRUE(in.next(line));
  EXPECT_EQ(error_of([&] { in.next(line); }),
            (d / "t").string() + ":2:1001: line longer than 1000 bytes (binary data?)");
  // Without any newline at all (binary data): refused within the limit, not read to the end.
  write(d / "b", std::string(300000, 'y'));
  mimic::LineReader bin((d / "b").string(), kAny, 1000);
  EXPECT_EQ(error_of([&] { bin.next(line); }),
            (d / "b").string() + ":1:1001: line longer than 1000 bytes (binary data?)");
  fs::remove_all(d);
}

TEST(LineReader, DevicesAndFifosAreRefusedToo) {
  constexpr mimic::FileKind kAny{"a marker file", 1u << 30};
  EXPECT_NE(error_of([&] {
              mimic::LineReader("/dev/zero", kAny, 100);
            }).find("/dev/zero: is a character device, not a marker file"),
            std::string::npos);
}
