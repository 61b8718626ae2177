// The state files (model and LDA state) in the checked container: files of mimic 0.1 still read,
// caps on every count, ranges checked before narrowing, no value that is not finite, labels
// checked; and the loaders' handling of what is not a regular file.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <climits>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>

#include "base/crc32.hpp"
#include "base/error.hpp"
#include "core/ipca.hpp"
#include "core/lda.hpp"
#include "core_test_support.hpp"
#include "ipca_test_util.hpp"

namespace fs = std::filesystem;
using mimic::CheckpointId;
using mimic::Config;
using mimic::IncrementalPca;
using mimic::LdaModel;

using core_test::error_of;
using core_test::fresh_dir;

namespace {

const fs::path kOld = fs::path(MIMIC_SOURCE_DIR) / "tests/core/data/mimic-0.1";

std::string bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Makes the container's length and CRC right again after a patch (a well-formed but hostile file).
void reseal(std::string& s) {
  const std::uint64_t total = s.size();
  std::memcpy(s.data() + 16, &total, 8);
  const std::uint32_t c = mimic::crc32(std::string_view(s).substr(0, s.size() - 4));
  std::memcpy(s.data() + s.size() - 4, &c, 4);
}

template <typename T>
void patch(std::string& s, std::size_t at, T v) {
  std::memcpy(s.data() + at, &v, sizeof v);
  reseal(s);
}

IncrementalPca small_model(Config c = {}) {
  ipca_test::Generator g(6, 4, 3, 5);
  c.k = 2;
  IncrementalPca m(c);
  for (int i = 0; i < 10; ++i) m.update(g.next(i % 2 ? "M1" : "raise right hand"));
  return m;
}

// Offsets into a model record: container header 40, record header 16, then the configuration.
constexpr std::size_t kCfg = 40 + 16;
constexpr std::size_t kK = kCfg + 2;                              // i64
constexpr std::size_t kStore = kCfg + 2 + 8 + 8 + 1 + 9 + 9 + 8;  // u64
constexpr std::size_t kExtraRank = kStore + 8 + 1 + 9 + 1;        // i64
constexpr std::size_t kBlock = kExtraRank + 8;                    // i64
constexpr std::size_t kLazyBuffer = kBlock + 8 + 8 + 1 + 8 + 8;   // u64

}  // namespace

TEST(StateFiles, ModelFilesOfMimic01StillLoad) {
  IncrementalPca m = IncrementalPca::load((kOld / "model.mimic").string());
  EXPECT_EQ(m.updates(), 12u);
  EXPECT_EQ(m.rows(), 6u);
  EXPECT_EQ(m.frames(), 4u);
  EXPECT_EQ(m.k(), 2);
  EXPECT_EQ(m.layout().names_string(), "head,hand,foot");
  const auto cls = m.classes();
  ASSERT_EQ(cls.size(), 2u);
  EXPECT_EQ(cls[0].label, "M1");
  EXPECT_EQ(cls[0].n, 6);
  EXPECT_EQ(cls[0].stored, 2u);
  EXPECT_NEAR(cls[0].trace, 23.8, 1e-3);  // what that version's `mimic model show` printed
  const Eigen::VectorXd ev = m.eigenvalues();
  EXPECT_NEAR(ev(0), 1591.36, 0.01);
  EXPECT_NEAR(ev(1), 945.817, 0.001);
  // Saved again, it is a container (version 2) holding the same model.
  const std::string again = m.serialise();
  EXPECT_EQ(again.substr(0, 8), "MIMICPCA");
  std::uint32_t v;
  std::memcpy(&v, again.data() + 8, 4);
  EXPECT_EQ(v, 2u);
  IncrementalPca back = IncrementalPca::deserialise(again, "again");
  EXPECT_EQ(back.serialise(), again);
  EXPECT_EQ(back.eigenvalues(), ev);
}

TEST(StateFiles, LdaStatesOfMimic01StillLoad) {
  const LdaModel l = LdaModel::load((kOld / "model.lda").string());
  ASSERT_EQ(l.classes(), 2u);
  EXPECT_EQ(l.rows(), 6);
  EXPECT_EQ(l.frames(), 4);
  EXPECT_EQ(l.class_statistics(0).label, "M1");
  EXPECT_EQ(l.class_statistics(0).n, 6u);
  EXPECT_EQ(l.class_statistics(0).scatter_trace, 23.800049718298787);  // the file's digits
  ASSERT_TRUE(l.layout());
  EXPECT_EQ(l.layout()->bones_string(), "head-hand,head-foot");
  // The old text form and the container hold the same state, bit for bit.
  const LdaModel back = LdaModel::deserialise(l.serialise({4, 9}), "again");
  EXPECT_EQ(back.to_text(), bytes_of(kOld / "model.lda"));
  EXPECT_EQ(LdaModel::checkpoint_of(l.serialise({4, 9})), (CheckpointId{4, 9}));
}

TEST(StateFiles, CheckpointIdsRideInTheHeader) {
  IncrementalPca m = small_model();
  const std::string s = m.serialise({7, 0xabc});
  EXPECT_EQ(IncrementalPca::checkpoint_of(s), (CheckpointId{7, 0xabc}));
  EXPECT_EQ(IncrementalPca::checkpoint_of(m.serialise()), (CheckpointId{0, 0}));
  EXPECT_FALSE(IncrementalPca::checkpoint_of(bytes_of(kOld / "model.mimic")));
}

// k = 2^32 + 8 used to load as k = 8: 64-bit fields were cut to int before the range check.
TEST(StateFiles, SixtyFourBitFieldsAreCheckedBeforeNarrowing) {
  std::string s = small_model().serialise();
  patch<std::int64_t>(s, kK, (std::int64_t(1) << 32) + 2);
  EXPECT_NE(error_of([&] {
              IncrementalPca::deserialise(s, "k.mimic");
            }).find("k.mimic: damaged model file: k is 4294967298, outside [1, 65536]"),
            std::string::npos)
      << error_of([&] { IncrementalPca::deserialise(s, "k.mimic"); });
}

// A CRC-valid 38,697-byte model with block = 2^19 took 1.46 GB in `model show`.
TEST(StateFiles, CountsThatWouldAllocateAreCapped) {
  const std::string good = small_model().serialise();
  std::string s = good;
  patch<std::int64_t>(s, kBlock, std::int64_t(1) << 19);
  EXPECT_NE(error_of([&] {
              IncrementalPca::deserialise(s, "b.mimic");
            }).find("block is 524288, outside [1, 1024]"),
            std::string::npos);
  s = good;
  patch<std::uint64_t>(s, kLazyBuffer, 1u << 20);
  EXPECT_NE(error_of([&] {
              IncrementalPca::deserialise(s, "l.mimic");
            }).find("lazy-buffer is 1048576, more than the limit 4096"),
            std::string::npos);
  s = good;
  patch<std::uint64_t>(s, kStore, std::uint64_t(1) << 40);
  EXPECT_NE(error_of([&] {
              IncrementalPca::deserialise(s, "s.mimic");
            }).find("store-per-class is 1099511627776, more than the limit 1048576"),
            std::string::npos);
  s = good;
  patch<std::int64_t>(s, kExtraRank, 1 << 20);
  EXPECT_NE(error_of([&] {
              IncrementalPca::deserialise(s, "e.mimic");
            }).find("extra-rank is 1048576, outside [0, 4096]"),
            std::string::npos);
  // The same caps hold in memory.
  Config c;
  c.block = 1 << 19;
  EXPECT_THROW(IncrementalPca{c}, mimic::Error);
  c = Config();
  c.lazy_buffer = 1 << 20;
  EXPECT_THROW(IncrementalPca{c}, mimic::Error);
}

TEST(StateFiles, AMatrixOrCountLargerThanTheFileIsRefusedBeforeAllocating) {
  const std::string good = small_model().serialise();
  // The shape fields (rows 6, cols 4 as i64) come first, the mean's header (6 x 4 as u64) next.
  const std::string six_by_four("\x06\0\0\0\0\0\0\0\x04\0\0\0\0\0\0\0", 16);
  const std::size_t shape = good.find(six_by_four, kCfg);
  ASSERT_NE(shape, std::string::npos);
  const std::size_t at = good.find(six_by_four, shape + 16);
  ASSERT_NE(at, std::string::npos);
  std::string s = good;
  patch<std::uint64_t>(s, at, 1u << 23);
  patch<std::uint64_t>(s, at + 8, 1u << 23);
  EXPECT_NE(error_of([&] {
              IncrementalPca::deserialise(s, "m.mimic");
            }).find("mean (8388608 x 8388608) runs past the end of the data"),
            std::string::npos)
      << error_of([&] { IncrementalPca::deserialise(s, "m.mimic"); });
}

// NaN or inf in class means, eigenvalues or E used to load, and merge carried it on.
TEST(StateFiles, ValuesThatAreNotFiniteAreRefused) {
  const std::string good = small_model().serialise();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Every double in the file in turn: whichever matrix it belongs to, a NaN there is refused.
  std::size_t refused = 0, tried = 0;
  IncrementalPca probe = IncrementalPca::deserialise(good, "g");
  const Eigen::MatrixXd mean = probe.mean();
  // The mean's first value, located by its bits.
  std::string needle(8, '\0');
  std::memcpy(needle.data(), &mean(0, 0), 8);
  for (std::size_t at = good.find(needle); at != std::string::npos && tried < 4;
       at = good.find(needle, at + 1)) {
    std::string s = good;
    patch(s, at, nan);
    ++tried;
    const std::string e = error_of([&] { IncrementalPca::deserialise(s, "n.mimic"); });
    if (e.find("is not finite") != std::string::npos || e.find("not a finite") != std::string::npos)
      ++refused;
    else
      ADD_FAILURE() << "a NaN at byte " << at << " was not refused: " << e;
  }
  EXPECT_GE(tried, 1u);
  EXPECT_EQ(refused, tried);
  // A model whose statistics overflowed (here in a merge) is refused when saved, and nothing is
  // written: no file carries the infinity on.
  ipca_test::Generator g(6, 4, 3, 5, 1e200, 1e190);
  Config c;
  c.k = 2;
  IncrementalPca a(c), b(c);
  for (int i = 0; i < 4; ++i) a.update(g.next("x"));
  for (int i = 0; i < 4; ++i) b.update(g.next("x"));
  const fs::path d = fresh_dir("state", "overflow");
  const std::string out = (d / "merged.mimic").string();
  const std::string e = error_of([&] { IncrementalPca::merge(a, b).save(out); });
  EXPECT_TRUE(e.find("not finite") != std::string::npos ||
              e.find("did not converge") != std::string::npos)
      << e;
  EXPECT_FALSE(fs::exists(out));
  fs::remove_all(d);
}

// The same, at every byte of the file: a NaN or an infinity written anywhere (8 bytes, the
// container resealed) either makes the file refused or lands where it is no value (then it is some
// other field, checked by its own rules); a model that loads never holds a value that is not
// finite. The issue named class means, eigenvalues and E: each is among the matrices that refused
// one.
TEST(StateFiles, ANonFiniteValueAnywhereInTheModelIsRefused) {
  const std::string good = small_model().serialise();
  std::set<std::string> refused_in;
  std::size_t loaded = 0;
  for (const double bad :
       {std::numeric_limits<double>::quiet_NaN(), -std::numeric_limits<double>::infinity()})
    for (std::size_t at = kCfg; at + 8 + 4 <= good.size(); ++at) {
      std::string s = good;
      patch(s, at, bad);
      try {
        IncrementalPca m = IncrementalPca::deserialise(s, "n.mimic");
        ++loaded;
        ASSERT_TRUE(m.mean().allFinite()) << "byte " << at;
        for (const auto& c : m.classes()) ASSERT_TRUE(c.mean.allFinite()) << "byte " << at;
        ASSERT_TRUE(m.eigenvalues().allFinite()) << "byte " << at;
        ASSERT_TRUE(m.basis().allFinite()) << "byte " << at;
      } catch (const mimic::Error& e) {
        const std::string w = e.what();
        const std::size_t holds = w.find(" holds a value that is not finite");
        if (holds != std::string::npos) {
          const std::size_t from = w.rfind(": ", holds);
          refused_in.insert(w.substr(from + 2, holds - from - 2));
        }
      }
    }
  for (const char* matrix :
       {"mean", "eigenvalues", "eigenspace", "mean of class M1", "mean of class raise right hand"})
    EXPECT_EQ(refused_in.count(matrix), 1u) << matrix << " never refused a NaN or an infinity";
  std::printf("%zu matrices refused a value that is not finite; %zu patched files loaded\n",
              refused_in.size(), loaded);
}

TEST(StateFiles, ClassLabelsMustBeShortUtf8WithoutControlCharacters) {
  ipca_test::Generator g(6, 4, 3, 5);
  Config c;
  c.k = 2;
  IncrementalPca m(c);
  m.update(g.next("wave"));
  std::string s = m.serialise();
  const std::size_t at = s.find("wave");
  ASSERT_NE(at, std::string::npos);
  s[at + 1] = '\x1b';
  reseal(s);
  EXPECT_NE(error_of([&] {
              IncrementalPca::deserialise(s, "c.mimic");
            }).find("class 1: a label may not hold control characters (U+001B at byte 2)"),
            std::string::npos)
      << error_of([&] { IncrementalPca::deserialise(s, "c.mimic"); });
  s[at + 1] = '\xff';
  reseal(s);
  EXPECT_NE(error_of([&] { IncrementalPca::deserialise(s, "c.mimic"); }).find("UTF-8"),
            std::string::npos);
  // An LDA learns only labels it can write.
  LdaModel l;
  mimic::Sequence q = g.next("wa\x1b[2Jve");
  EXPECT_NE(error_of([&] { l.add(q); }).find("control characters"), std::string::npos);
  q.label = std::string(300, 'x');
  EXPECT_NE(error_of([&] { l.add(q); }).find("at most 256 bytes"), std::string::npos);
}

// A 150-byte LDA state with a valid CRC and `rows 1048576` / `frames 1048576` threw
// std::bad_alloc in lda-synth.
TEST(StateFiles, LdaShapesAreCappedBeforeAnythingIsAllocated) {
  std::string body =
      "mimic-lda 1\nspace spatial\nkeep_scatter 0\nrows 1048576\nframes 1048576\nlayout -\n"
      "classes 1\nclass M1\nn 1\ntrace 0\nmean 1048576 1048576\n0\nend\n";
  char crc[32];
  std::snprintf(crc, sizeof crc, "crc32 %08x\n", mimic::crc32(body));
  const std::string text_err = error_of([&] { LdaModel::from_text(body + crc, "s.lda"); });
  EXPECT_NE(text_err.find("s.lda:4:"), std::string::npos) << text_err;
  EXPECT_NE(text_err.find("[0, 3000]"), std::string::npos) << text_err;
  // Within the caps, a matrix larger than the rest of the file is still refused before it is
  // allocated.
  body =
      "mimic-lda 1\nspace spatial\nkeep_scatter 0\nrows 3000\nframes 1000\nlayout -\n"
      "classes 1\nclass M1\nn 1\ntrace 0\nmean 3000 1000\n0\nend\n";
  std::snprintf(crc, sizeof crc, "crc32 %08x\n", mimic::crc32(body));
  const std::string big = error_of([&] { LdaModel::from_text(body + crc, "s.lda"); });
  EXPECT_NE(big.find("larger than the rest of the file"), std::string::npos) << big;
  // The container form: the same caps.
  LdaModel m;
  ipca_test::Generator g(6, 4, 3, 5);
  m.add(g.next("M1"));
  std::string s = m.serialise();
  const std::size_t rows_at = 40 + 16 + 2;
  patch<std::int64_t>(s, rows_at, 1 << 20);
  EXPECT_NE(error_of([&] {
              LdaModel::deserialise(s, "c.lda");
            }).find("c.lda: damaged LDA state file: rows is 1048576, outside [0, 3000]"),
            std::string::npos)
      << error_of([&] { LdaModel::deserialise(s, "c.lda"); });
  // An empty state may not declare a shape its first sequence could not allocate either.
  body =
      "mimic-lda 1\nspace spatial\nkeep_scatter 0\nrows 3000\nframes 2000\nlayout -\n"
      "classes 0\nend\n";
  std::snprintf(crc, sizeof crc, "crc32 %08x\n", mimic::crc32(body));
  EXPECT_NE(error_of([&] {
              LdaModel::from_text(body + crc, "e.lda");
            }).find("rows x frames = 6000000 values per class, more than 4194304"),
            std::string::npos)
      << error_of([&] { LdaModel::from_text(body + crc, "e.lda"); });
  body =
      "mimic-lda 1\nspace spatiotemporal\nkeep_scatter 1\nrows 300\nframes 100\nlayout -\n"
      "classes 0\nend\n";
  std::snprintf(crc, sizeof crc, "crc32 %08x\n", mimic::crc32(body));
  EXPECT_NE(error_of([&] {
              LdaModel::from_text(body + crc, "e.lda");
            }).find("a full scatter matrix of 30000 x 30000 is more than 67108864 values"),
            std::string::npos)
      << error_of([&] { LdaModel::from_text(body + crc, "e.lda"); });
}

TEST(StateFiles, LdaContainerRoundTripIsExact) {
  for (auto space : {mimic::SampleSpace::kSpatial, mimic::SampleSpace::kSpatiotemporal})
    for (bool keep : {true, false}) {
      LdaModel m(mimic::LdaOptions{space, keep});
      ipca_test::Generator g(6, 4, 3, 5);
      m.set_layout(mimic::Layout({"a", "b", "c"}, 2, {{0, 1}}));
      for (int i = 0; i < 9; ++i) m.add(g.next(i % 3 ? "raise right hand" : "M2+M5"));
      const std::string s = m.serialise();
      const LdaModel back = LdaModel::deserialise(s, "r.lda");
      EXPECT_EQ(back.to_text(), m.to_text());
      EXPECT_EQ(back.serialise(), s);
    }
}

// Symlink loops threw std::filesystem::filesystem_error; /dev/zero was read to about 2 GB; a FIFO
// blocked forever; a directory said "the file is empty".
TEST(StateFiles, LoadersRefuseWhatIsNotARegularFile) {
  const fs::path d = fresh_dir("state", "irregular");
  fs::create_symlink(d / "b", d / "a");
  fs::create_symlink(d / "a", d / "b");
  const std::string loop = (d / "a").string();
  const std::string fifo = (d / "fifo").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  EXPECT_EQ(error_of([&] { IncrementalPca::load(loop); }),
            loop + ": cannot open: too many levels of symbolic links (a symbolic link loop?)");
  EXPECT_EQ(error_of([&] { LdaModel::load(loop); }),
            loop + ": cannot open: too many levels of symbolic links (a symbolic link loop?)");
  EXPECT_EQ(error_of([&] { LdaModel::load("/dev/zero"); }),
            "/dev/zero: is a character device, not an LDA state file (mimic reads regular files "
            "only)");
  EXPECT_EQ(error_of([&] { IncrementalPca::load(fifo); }),
            fifo + ": is a FIFO (named pipe), not a model file (mimic reads regular files only)");
  EXPECT_EQ(
      error_of([&] { LdaModel::load(d.string()); }),
      d.string() + ": is a directory, not an LDA state file (mimic reads regular files only)");
  fs::remove_all(d);
}

// make fuzz (model, session 8): a 565-byte "empty" model (rows = columns = 0) whose matrices had
// no values but up to 65,536 columns loaded, and every pass over them (the finiteness check on
// reading, again on saving) stepped through each empty column: seconds under the fuzzer. An empty
// model now holds only 0 x 0 matrices; a fresh model still saves and loads.
TEST(StateFiles, AnEmptyModelHoldsNoMatricesWithSides) {
  const std::string found = bytes_of(fs::path(MIMIC_SOURCE_DIR) /
                                     "tests/fuzz/corpus/model/"
                                     "an-empty-model-holding-0-x-65536-matrices-took-seconds-to-"
                                     "load-and-save");
  ASSERT_EQ(found.size(), 565u);
  EXPECT_EQ(error_of([&] { IncrementalPca::deserialise(found, "e.mimic"); }),
            "e.mimic: mismatched model file: coefficient moments is 0 x 65536, expected 0 x 0");
  const IncrementalPca empty = IncrementalPca::deserialise(IncrementalPca().serialise(), "fresh");
  EXPECT_EQ(empty.rows(), 0u);
}
