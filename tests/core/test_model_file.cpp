// Model files (save/load, damage) and exact merging.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "base/read_file.hpp"
#include "core_test_support.hpp"
#include "ipca_test_util.hpp"

using namespace ipca_test;
using mimic::Config;
using mimic::IncrementalPca;
using mimic::Method;
using mimic::SampleSpace;
using mimic::Solver;

using core_test::error_of;

namespace {

std::string tmp_dir() { return core_test::fresh_dir("ipca", "file").string(); }

Config labelled_config(SampleSpace space, Method method) {
  Config c;
  c.space = space;
  c.method = method;
  c.k = 3;
  c.solver = Solver::exact;
  c.store_per_class = 4;
  c.criterion = mimic::Criterion::sample;
  c.sample_threshold = {0.2, true};
  return c;
}

}  // namespace

TEST(IpcaMerge, MergeEqualsLearningOneStreamInBothSpaces) {
  for (auto space : {SampleSpace::kSpatial, SampleSpace::kSpatiotemporal}) {
    Generator g(6, 5, 5, 11);
    std::vector<mimic::Sequence> all;
    for (int i = 0; i < 90; ++i) all.push_back(g.next(i % 2 ? "x" : (i % 3 ? "y" : "")));
    Config c = labelled_config(space, Method::nonincremental_online);
    IncrementalPca a(c), b(c), one(c);
    for (int i = 0; i < 90; ++i) {
      (i < 37 ? a : b).update(all[std::size_t(i)]);
      one.update(all[std::size_t(i)]);
    }
    IncrementalPca m = IncrementalPca::merge(a, b);
    EXPECT_EQ(m.samples(), one.samples());
    EXPECT_EQ(m.updates(), 90u);
    EXPECT_LE((m.mean() - one.mean()).norm(), 1e-13 * one.mean().norm());
    EXPECT_LE((m.scatter() - one.scatter()).norm(), 1e-12 * one.scatter().norm());
    EXPECT_NEAR(m.scatter_trace(), one.scatter_trace(), 1e-12 * one.scatter_trace());
    const auto ev = m.eigenvalues(), ev1 = one.eigenvalues();
    for (int j = 0; j < ev.size(); ++j) EXPECT_NEAR(ev(j), ev1(j), 1e-9 * ev1(0));
    EXPECT_LE(subspace_distance(m.basis(), one.basis()), 1e-9);
    const auto cm = m.classes(), c1 = one.classes();
    ASSERT_EQ(cm.size(), c1.size());
    for (std::size_t i = 0; i < cm.size(); ++i) {
      const auto& o = *std::find_if(c1.begin(), c1.end(),
                                    [&](const auto& x) { return x.label == cm[i].label; });
      EXPECT_EQ(cm[i].n, o.n);
      EXPECT_LE((cm[i].mean - o.mean).norm(), 1e-13 * o.mean.norm());
      EXPECT_NEAR(cm[i].trace, o.trace, 1e-12 * o.trace);
      EXPECT_LE(cm[i].stored, 4u);
    }
    // The merged model keeps learning like any other.
    m.update(g.next("x"));
    one.update(g.next("x"));
    EXPECT_EQ(m.samples(), one.samples());
  }
}

TEST(IpcaMerge, OfflineMergeConcatenatesRawSamples) {
  Generator g(6, 4, 4, 12);
  Config c = labelled_config(SampleSpace::kSpatial, Method::nonincremental_offline);
  IncrementalPca a(c), b(c), one(c);
  for (int i = 0; i < 30; ++i) {
    auto s = g.next(i % 2 ? "p" : "q");
    (i % 3 ? a : b).update(s);
    one.update(s);
  }
  IncrementalPca m = IncrementalPca::merge(a, b);
  EXPECT_EQ(m.raw_samples(), 30u);
  EXPECT_LE((m.scatter() - one.scatter()).norm(), 1e-12 * one.scatter().norm());
  EXPECT_LE(subspace_distance(m.basis(), one.basis()), 1e-9);
}

TEST(IpcaMerge, RefusesIncompatibleModels) {
  Generator g(6, 4, 3, 13);
  IncrementalPca a(labelled_config(SampleSpace::kSpatial, Method::nonincremental_online));
  IncrementalPca b(labelled_config(SampleSpace::kSpatiotemporal, Method::nonincremental_online));
  IncrementalPca c(labelled_config(SampleSpace::kSpatial, Method::nonincremental_offline));
  for (int i = 0; i < 5; ++i) {
    auto s = g.next("z");
    a.update(s);
    b.update(s);
    c.update(s);
  }
  EXPECT_NE(error_of([&] { IncrementalPca::merge(a, b); }).find("sample spaces differ"),
            std::string::npos);
  EXPECT_NE(error_of([&] { IncrementalPca::merge(a, c); }).find("methods differ"),
            std::string::npos);
}

TEST(IpcaFile, SaveLoadRoundTripIsBitExactForEveryMethod) {
  const std::string dir = tmp_dir();
  for (auto space : {SampleSpace::kSpatial, SampleSpace::kSpatiotemporal}) {
    for (auto method :
         {Method::new_training, Method::nonincremental_online, Method::incremental_online,
          Method::nonincremental_offline, Method::incremental_offline}) {
      Generator g(6, 4, 4, 14);
      Config c = labelled_config(space, method);
      if (method == Method::new_training) c.initial = 10;
      IncrementalPca m(c);
      m.set_layout(mimic::Layout({"a", "b", "c"}, 2, {{0, 1}, {1, 2}}));
      for (int i = 0; i < 25; ++i) m.update(g.next(i % 2 ? "u" : "v"));
      const std::string path = dir + "/m.mimic";
      m.save(path);
      IncrementalPca l = IncrementalPca::load(path);
      EXPECT_EQ(l.serialise(), mimic::read_file(path, mimic::kModelFileKind)) << to_string(method);
      EXPECT_EQ(l.layout().names_string(), "a,b,c");
      EXPECT_EQ(l.k(), m.k());
      // Continuing from the loaded model is the same as continuing from the saved one.
      for (int i = 0; i < 7; ++i) {
        auto s = g.next(i % 2 ? "u" : "v");
        m.update(s);
        l.update(s);
      }
      EXPECT_EQ(l.serialise(), m.serialise()) << to_string(space) << " " << to_string(method);
      auto s = g.next();
      const auto cm = m.classify(s), cl = l.classify(s);
      EXPECT_EQ(cm.label, cl.label);
      EXPECT_EQ(cm.distance, cl.distance);
    }
  }
  std::filesystem::remove_all(dir);
}

TEST(IpcaFile, RoundTripAndMergeWithoutCoefficients) {
  Generator g(6, 4, 4, 17);
  Config c;
  c.k = 3;
  c.keep_coefficients = false;
  IncrementalPca a(c), b(c), one(c);
  for (int i = 0; i < 30; ++i) {
    auto s = g.next(i % 2 ? "u" : "v");
    (i % 2 ? a : b).update(s);
    one.update(s);
  }
  const std::string bytes = a.serialise();
  IncrementalPca l = IncrementalPca::deserialise(bytes);
  EXPECT_EQ(l.serialise(), bytes);
  IncrementalPca m = IncrementalPca::merge(a, b);
  EXPECT_LE((m.scatter() - one.scatter()).norm(), 1e-12 * one.scatter().norm());
  EXPECT_LE(subspace_distance(m.basis(), one.basis()), 1e-9);
  EXPECT_EQ(m.classify(g.next()).label.empty(), false);
}

TEST(IpcaFile, TruncatedSolverRoundTrip) {
  Generator g(8, 8, 4, 15);
  Config c;
  c.space = SampleSpace::kSpatiotemporal;
  c.solver = Solver::truncated;
  c.k = 3;
  c.block = 4;
  IncrementalPca m(c);
  for (int i = 0; i < 23; ++i) m.update(g.next("t"));
  const std::string bytes = m.serialise();
  IncrementalPca l = IncrementalPca::deserialise(bytes);
  EXPECT_EQ(l.serialise(), bytes);
  for (int i = 0; i < 9; ++i) {
    auto s = g.next("t");
    m.update(s);
    l.update(s);
  }
  EXPECT_EQ(l.serialise(), m.serialise());
}

TEST(IpcaFile, DamagedTruncatedAndMismatchedFilesAreRefused) {
  Generator g(6, 4, 3, 16);
  IncrementalPca m(labelled_config(SampleSpace::kSpatial, Method::nonincremental_online));
  for (int i = 0; i < 12; ++i) m.update(g.next("w"));
  const std::string good = m.serialise();
  EXPECT_NO_THROW(IncrementalPca::deserialise(good, "good.mimic"));

  std::string flipped = good;
  flipped[good.size() / 2] ^= 0x10;
  EXPECT_NE(error_of([&] {
              IncrementalPca::deserialise(flipped, "f.mimic");
            }).find("f.mimic: integrity check failed"),
            std::string::npos);

  const std::string cut = good.substr(0, good.size() - 100);
  EXPECT_NE(error_of([&] {
              IncrementalPca::deserialise(cut, "t.mimic");
            }).find("t.mimic: truncated model file"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              IncrementalPca::deserialise(good.substr(0, 10), "h.mimic");
            }).find("truncated"),
            std::string::npos);

  std::string magic = good;
  magic[0] = 'X';
  EXPECT_NE(error_of([&] {
              IncrementalPca::deserialise(magic, "x.mimic");
            }).find("not a mimic model file"),
            std::string::npos);

  std::string newer = good;
  newer[8] = 9;
  EXPECT_NE(error_of([&] { IncrementalPca::deserialise(newer, "v.mimic"); }).find("version 9"),
            std::string::npos);

  // A well-formed file (valid CRC) whose contents do not fit together: k-max below k.
  std::string mismatched = good;
  const std::int64_t kmax = 1;
  // The configuration starts the model record: container header 40 bytes, record header 16;
  // k-max follows space (u8), method (u8) and k (i64).
  std::memcpy(mismatched.data() + 40 + 16 + 2 + 8, &kmax, 8);
  // The refusal names the CRC it computed: patch it in to get a file that passes the check.
  const std::string msg = error_of([&] { IncrementalPca::deserialise(mismatched, "m.mimic"); });
  const auto at = msg.find("CRC-32 ");
  ASSERT_NE(at, std::string::npos) << msg;
  const std::uint32_t crc = std::uint32_t(std::stoul(msg.substr(at + 7, 8), nullptr, 16));
  std::memcpy(mismatched.data() + mismatched.size() - 4, &crc, 4);
  const std::string msg2 = error_of([&] { IncrementalPca::deserialise(mismatched, "m.mimic"); });
  EXPECT_NE(msg2.find("m.mimic: mismatched model file"), std::string::npos) << msg2;
  EXPECT_NE(msg2.find("k-max"), std::string::npos) << msg2;

  const std::string dir = tmp_dir();
  EXPECT_NE(error_of([&] { IncrementalPca::load(dir + "/missing.mimic"); }).find("missing.mimic"),
            std::string::npos);
  std::filesystem::remove_all(dir);
}
