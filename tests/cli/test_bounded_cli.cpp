// The command against input that used to exhaust memory, hang or crash: devices, FIFOs, directories
// and symbolic link loops in place of files; a parameter-expansion bomb; a marker file far larger
// than `markers check` should hold; a very long pipeline.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <fstream>

#include "run_test_util.hpp"

using namespace mimic_run_test;

namespace {

struct Measured {
  Result r;
  long max_rss_kb = 0;
  double seconds = 0;
};

// Runs mimic with its peak resident memory (wait4's ru_maxrss) and wall time; killed after 60 s.
Measured measured(const std::vector<std::string>& args, const fs::path& cwd) {
  const fs::path out = cwd / ".stdout", err = cwd / ".stderr";
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int in = open("/dev/null", O_RDONLY);
    dup2(in, 0);
    dup2(o, 1);
    dup2(e, 2);
    if (chdir(cwd.c_str()) != 0) _exit(127);
    alarm(60);
    std::vector<std::string> copy = args;
    std::vector<char*> argv{const_cast<char*>(MIMIC_CLI)};
    for (std::string& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(MIMIC_CLI, argv.data());
    _exit(127);
  }
  int status = 0;
  rusage ru{};
  wait4(pid, &status, 0, &ru);
  Measured m;
  m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  m.max_rss_kb = ru.ru_maxrss;
  m.r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  m.r.out = slurp(out);
  m.r.err = slurp(err);
  return m;
}

// CRC-32 (IEEE 802.3, the one zlib and the state files use), bit by bit: crc32("123456789") is
// 0xCBF43926.
std::uint32_t crc32(const std::string& s) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : s) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

}  // namespace

// /dev/zero was read at ~235 MB/s until killed by every whole-file reader.
TEST(BoundedCli, DevicesAreRefusedByEveryCommandThatReadsFiles) {
  const fs::path d = temp_dir("bounded-dev");
  Result r = mimic({"markers", "check", "/dev/zero"}, d, 30);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("/dev/zero: is a character device, not a marker file"), std::string::npos)
      << r.err;
  r = mimic({"model", "show", "/dev/zero"}, d, 30);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("/dev/zero: is a character device, not a model file"), std::string::npos)
      << r.err;
  r = mimic({"model", "merge", "/dev/zero", "/dev/zero", "-o", "m.mimic"}, d, 30);
  EXPECT_EQ(r.code, 1);
  EXPECT_FALSE(fs::exists(d / "m.mimic"));
  r = mimic({"validate", "/dev/zero"}, d, 30);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("/dev/zero: is a character device, not a pipeline file"), std::string::npos)
      << r.err;
  fs::remove_all(d);
}

// A FIFO with no writer blocked any reader forever.
TEST(BoundedCli, AFifoIsRefusedAtOnce) {
  const fs::path d = temp_dir("bounded-fifo");
  ASSERT_EQ(mkfifo((d / "p.yaml").c_str(), 0644), 0);
  ASSERT_EQ(mkfifo((d / "m.csv").c_str(), 0644), 0);
  Result r = mimic({"validate", "p.yaml"}, d, 30);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err,
            "p.yaml: is a FIFO (named pipe), not a pipeline file (mimic reads regular files "
            "only)\nmimic: p.yaml: 1 problem, pipeline not valid\n");
  r = mimic({"markers", "check", "m.csv"}, d, 30);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("m.csv: is a FIFO (named pipe)"), std::string::npos) << r.err;
  fs::remove_all(d);
}

// A symbolic link loop made validate exit 1 ("mimic: error: filesystem error ..."), not the
// documented 2; a directory said "the file is empty".
TEST(BoundedCli, ValidateSaysWhatIsWrongWithThePathAndExits2) {
  const fs::path d = temp_dir("bounded-loop");
  fs::create_symlink("b.yaml", d / "a.yaml");
  fs::create_symlink("a.yaml", d / "b.yaml");
  Result r = mimic({"validate", "a.yaml"}, d, 30);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err,
            "a.yaml: cannot open: too many levels of symbolic links (a symbolic link loop?)\n"
            "mimic: a.yaml: 1 problem, pipeline not valid\n");
  fs::create_directories(d / "dir.yaml");
  r = mimic({"validate", "dir.yaml"}, d, 30);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("dir.yaml: is a directory, not a pipeline file"), std::string::npos)
      << r.err;
  r = mimic({"run", "a.yaml"}, d, 30);
  EXPECT_EQ(r.code, 2);
  fs::remove_all(d);
}

// Under `mimic run`, an element that could not load its file ended as "mimic: error:
// std::bad_alloc" with no file named (a CRC-valid 150-byte LDA state declaring 2^20 x 2^20), or
// read /dev/zero to about 2 GB first; both went through GStreamer's C code as exceptions.
TEST(BoundedCli, RunNamesTheFileAnElementCannotLoad) {
  const fs::path d = temp_dir("bounded-run");
  write(d / "m.csv",
        "# mimic markers v1\n# dims: 2\n# markers: a,b\n# fps: 10\n"
        "time,label,a.x,a.y,a.conf,b.x,b.y,b.conf\n0,M1,10,20,1,30,40,1\n0.1,M1,11,21,1,31,41,1\n");
  const std::string body =
      "mimic-lda 1\nspace spatial\nkeep_scatter 0\nrows 1048576\nframes 1048576\nlayout -\n"
      "classes 1\nclass M1\nn 1\ntrace 0\nmean 1048576 1048576\n0\nend\n";
  char crc[32];
  std::snprintf(crc, sizeof crc, "crc32 %08x\n", crc32(body));
  write(d / "huge.lda", body + crc);
  const auto pipeline = [](const std::string& seqbuffer, const std::string& synth) {
    return "pipeline:\n  - element: filesrc\n    properties: {location: m.csv}\n"
           "  - element: markerparse\n  - element: seqbuffer\n" +
           seqbuffer + "  - element: lda-synth\n" + synth + "  - element: fakesink\n";
  };
  write(d / "state.yaml", pipeline("", "    properties: {model-location: huge.lda}\n"));
  write(d / "zero.yaml", pipeline("    properties: {ranges-location: /dev/zero}\n", ""));
  for (const char* file : {"state.yaml", "zero.yaml"}) {
    const Measured m = measured({"run", file}, d);
    EXPECT_NE(m.r.code, 0) << file << ": " << m.r.err;
    EXPECT_LT(m.r.code, 128) << file << ": killed or aborted: " << m.r.err;
    EXPECT_EQ(m.r.err.find("bad_alloc"), std::string::npos) << file << ": " << m.r.err;
    EXPECT_LT(m.max_rss_kb, 400 * 1024) << file << ": peak RSS " << m.max_rss_kb << " KB";
    const std::string named = std::string(file) == "state.yaml"
                                  ? (d / "huge.lda").string() + ":4:"
                                  : "/dev/zero: is a character device, not a ranges file";
    EXPECT_NE(m.r.err.find(named), std::string::npos) << file << ": " << m.r.err;
  }
  fs::remove_all(d);
}

// Issue 17: duplicate keys were accepted silently, the first one winning; every YAML file the
// project reads refuses them (core/yaml_file.hpp; the profiles and layouts: test_core.YamlFile.*).
// The pipeline file too: a second `properties:` of one element, and a second `params:` entry.
TEST(BoundedCli, ValidateRefusesDuplicateKeysInAPipeline) {
  const fs::path d = temp_dir("bounded-dup");
  write(d / "p.yaml",
        "params:\n  n: 5\n  n: 500\npipeline:\n  - element: videotestsrc\n"
        "    properties: {num-buffers: 1}\n    properties: {num-buffers: 100000}\n"
        "  - element: fakesink\n");
  const Result r = mimic({"validate", "p.yaml"}, d, 30);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err,
            "p.yaml:3:3: duplicate key 'n' (first at line 2)\n"
            "p.yaml:7:5: duplicate key 'properties' (first at line 6)\n"
            "mimic: p.yaml: 2 problems, pipeline not valid\n");
  // mimic run checks the same way and starts nothing.
  EXPECT_EQ(mimic({"run", "p.yaml"}, d, 30).code, 2);
  fs::remove_all(d);
}

// A 569-byte pipeline file made `mimic validate` use 2.3 GB in 10.9 s, x8 per added level.
TEST(BoundedCli, ParameterExpansionIsCapped) {
  const fs::path d = temp_dir("bounded-bomb");
  std::string y =
      "params:\n  p0: xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx\n";
  for (int i = 1; i <= 12; ++i) {
    y += "  p" + std::to_string(i) + ": \"";
    for (int j = 0; j < 8; ++j) y += "${p" + std::to_string(i - 1) + "}";
    y += "\"\n";
  }
  y += "pipeline:\n  - element: fakesrc\n    name: \"${p12}\"\n  - element: fakesink\n";
  ASSERT_LT(y.size(), 800u);
  write(d / "bomb.yaml", y);
  const Measured m = measured({"validate", "bomb.yaml"}, d);
  EXPECT_EQ(m.r.code, 2) << m.r.err;
  EXPECT_NE(m.r.err.find("bytes after ${name} substitution"), std::string::npos) << m.r.err;
  EXPECT_LT(m.max_rss_kb, 400 * 1024) << "peak RSS " << m.max_rss_kb << " KB";
  fs::remove_all(d);
}

// `markers check` held a whole file in memory: 266 MB for a 65 MB CSV.
TEST(BoundedCli, MarkersCheckStreamsInConstantMemory) {
#if defined(__SANITIZE_ADDRESS__)
  // AddressSanitizer keeps freed memory in quarantine and adds shadow memory: the peak RSS then
  // measures the sanitizer, not mimic. The Release build (make test) checks it.
  GTEST_SKIP() << "peak RSS is not mimic's under AddressSanitizer; checked in the Release build";
#endif
  const fs::path d = temp_dir("bounded-big");
  {
    std::ofstream f(d / "big.csv");
    f << "# mimic markers v1\n# dims: 2\n# markers: a,b,c,d,e,f,g,h\ntime,label";
    for (char c = 'a'; c <= 'h'; ++c) f << ',' << c << ".x," << c << ".y," << c << ".conf";
    f << '\n';
    char row[512];
    for (int i = 0; i < 400000; ++i) {
      int n = std::snprintf(row, sizeof row, "%.4f,M%d", i / 30.0, 1 + (i / 300) % 6);
      for (int k = 0; k < 8; ++k)
        n += std::snprintf(row + n, sizeof row - std::size_t(n), ",%.3f,%.3f,0.875",
                           100.0 + k + i % 7, 200.5 - k);
      row[n++] = '\n';
      f.write(row, n);
    }
  }
  const auto size_mb = double(fs::file_size(d / "big.csv")) / (1 << 20);
  ASSERT_GT(size_mb, 60);
  const Measured m = measured({"markers", "check", "big.csv"}, d);
  EXPECT_EQ(m.r.code, 0) << m.r.err;
  EXPECT_NE(m.r.out.find("big.csv: valid, 8 markers (2D, 0 bones), 400000 frames"),
            std::string::npos)
      << m.r.out;
  // Against the command's own footprint (its libraries: about 55 MB here), checking a small file.
  {
    std::ifstream in(d / "big.csv");
    std::ofstream small(d / "small.csv");
    std::string line;
    for (int i = 0; i < 14 && std::getline(in, line); ++i) small << line << '\n';
  }
  const Measured base = measured({"markers", "check", "small.csv"}, d);
  EXPECT_EQ(base.r.code, 0) << base.r.err;
  EXPECT_LT((m.max_rss_kb - base.max_rss_kb) / 1024.0, 16.0)
      << "peak RSS " << m.max_rss_kb << " KB for a " << size_mb << " MB file, " << base.max_rss_kb
      << " KB for a small one";
  fs::remove_all(d);
}

// Validation was quadratic in the pipeline's length: 1,000 elements took 22 s, 2,000 over 60 s.
// (The figures are measured by make bench, tests/bench/bench_validate.sh; this only guards against
// the quadratic behaviour coming back, with a wide margin.)
TEST(BoundedCli, ALongPipelineValidatesInReasonableTime) {
  const fs::path d = temp_dir("bounded-long");
  std::string y = "pipeline:\n  - element: fakesrc\n";
  for (int i = 0; i < 1998; ++i) y += "  - element: identity\n";
  y += "  - element: fakesink\n";
  write(d / "long.yaml", y);
  const Measured m = measured({"validate", "long.yaml"}, d);
  EXPECT_EQ(m.r.code, 0) << m.r.err;
  EXPECT_EQ(m.r.out, "long.yaml: valid: pipeline 'long', 2000 elements, 1999 links\n");
  EXPECT_LT(m.seconds, 20.0);
  fs::remove_all(d);
}
