// The model file's records beyond the model itself: "PCA " v2 (online-update, total-form) and v3
// (k-at-most-dimension), "WARP"
// (the warped-neighbour classifier's settings) and "PREP" (the preparation the model learned
// from). Every mode the core can make is stored and restored exactly; files without these records
// still load (exact update, squared criterion 2, default warp settings, unknown preparation); a
// damaged record is refused with a message naming the file, the record and the field.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <optional>

#include "base/crc32.hpp"
#include "base/error.hpp"
#include "base/read_file.hpp"
#include "core/ipca.hpp"
#include "core/preparation.hpp"
#include "core_test_support.hpp"
#include "ipca_test_util.hpp"

namespace fs = std::filesystem;
using mimic::ClassifyBy;
using mimic::Config;
using mimic::IncrementalPca;
using mimic::Method;
using mimic::Normalisation;
using mimic::OnlineUpdate;
using mimic::PrepareConfig;
using mimic::SampleSpace;
using mimic::TotalForm;

using core_test::error_of;
using core_test::fresh_dir;

namespace {

const fs::path kData = fs::path(MIMIC_SOURCE_DIR) / "tests/core/data";

const mimic::Layout& body() {
  static const mimic::Layout l({"hip_c", "head", "l_hand", "r_hand"}, 2, {{0, 1}, {1, 2}, {1, 3}});
  return l;
}

PrepareConfig root_scale(std::size_t q) {
  PrepareConfig p;
  p.frames = q;
  p.max_gap = std::numeric_limits<double>::infinity();
  p.max_missing = 0.35;
  p.normalise.mode = Normalisation::root_scale;
  p.normalise.root = "hip_c";
  p.normalise.reference = mimic::RootReference::first;
  p.normalise.scale_a = "hip_c";
  p.normalise.scale_b = "head";
  return p;
}

void expect_same_preparation(const std::optional<PrepareConfig>& a,
                             const std::optional<PrepareConfig>& b, const std::string& what) {
  ASSERT_EQ(a.has_value(), b.has_value()) << what;
  if (!a) return;
  EXPECT_EQ(a->frames, b->frames) << what;
  EXPECT_EQ(a->max_gap, b->max_gap) << what;
  EXPECT_EQ(a->max_missing, b->max_missing) << what;
  EXPECT_EQ(a->normalise, b->normalise) << what;
}

void expect_same_config(const Config& a, const Config& b, const std::string& what) {
  EXPECT_EQ(a.online_update, b.online_update) << what;
  EXPECT_EQ(a.total_form, b.total_form) << what;
  EXPECT_EQ(a.classify_by, b.classify_by) << what;
  EXPECT_EQ(a.warp, b.warp) << what;
  EXPECT_EQ(a.unknown_distance.value, b.unknown_distance.value) << what;
  EXPECT_EQ(a.unknown_distance.relative, b.unknown_distance.relative) << what;
  EXPECT_EQ(a.total_threshold.value, b.total_threshold.value) << what;
  EXPECT_EQ(a.total_threshold.relative, b.total_threshold.relative) << what;
}

// A model of configuration c on body() with the root-scale preparation of 5 frames, trained on n
// sequences of g cycling through labels.
IncrementalPca trained(const Config& c, ipca_test::Generator& g,
                       std::initializer_list<const char*> labels, int n) {
  IncrementalPca m(c);
  m.set_layout(body());
  m.set_preparation(root_scale(5));
  for (int i = 0; i < n; ++i) m.update(g.next(*(labels.begin() + i % labels.size())));
  return m;
}

// A model of every record: warped-neighbour with non-default settings, a recorded preparation.
IncrementalPca full_model() {
  ipca_test::Generator g(8, 5, 4, 31);
  Config c;
  c.k = 3;
  c.store_per_class = 4;
  c.classify_by = ClassifyBy::warped_neighbour;
  c.warp = {0.3, 0.5, 1.2};
  c.unknown_distance = {2.5, true};
  return trained(c, g, {"raise", "wave"}, 12);
}

// Where a record's bytes start in a container (after its 16-byte header), and its length.
struct Where {
  std::size_t at = 0, length = 0, header = 0;
};
Where record(const std::string& file, const char* tag) {
  std::size_t pos = 40;
  while (pos + 16 <= file.size() - 4) {
    std::uint64_t len;
    std::memcpy(&len, file.data() + pos + 8, 8);
    if (file.compare(pos, 4, tag) == 0) return {pos + 16, std::size_t(len), pos};
    pos += 16 + len;
  }
  ADD_FAILURE() << "no record " << tag;
  return {};
}

// The version field of a record found by record().
std::uint16_t version_of(const std::string& file, const Where& w) {
  std::uint16_t version = 0;
  std::memcpy(&version, file.data() + w.header + 4, 2);
  return version;
}

// Length and CRC made right again after a patch: a well-formed but hostile file.
void reseal(std::string& s) {
  const std::uint64_t total = s.size();
  std::memcpy(s.data() + 16, &total, 8);
  const std::uint32_t c = mimic::crc32(std::string_view(s).substr(0, s.size() - 4));
  std::memcpy(s.data() + s.size() - 4, &c, 4);
}

template <typename T>
std::string patched(std::string s, std::size_t at, T v) {
  std::memcpy(s.data() + at, &v, sizeof v);
  reseal(s);
  return s;
}

// Refused, naming the file, the record and the field; and nothing is loaded.
void expect_refused(const std::string& bytes, const std::string& record_tag,
                    const std::string& field) {
  const std::string msg =
      error_of([&] { IncrementalPca::deserialise(bytes, "damaged/model.mimic"); });
  EXPECT_EQ(msg.rfind("damaged/model.mimic: ", 0), 0u) << msg;
  if (!record_tag.empty()) {
    EXPECT_NE(msg.find("record '" + record_tag + "'"), std::string::npos) << msg;
  }
  EXPECT_NE(msg.find(field), std::string::npos) << "expected '" << field << "' in: " << msg;
}

// The "PCA " record: the v1 configuration is 114 bytes; v2 appends online-update and total-form,
// v3 k-at-most-dimension.
constexpr std::size_t kOnlineUpdate = 114, kTotalForm = 115, kKAtMostDimension = 116;

}  // namespace

TEST(ModelRecords, EveryModeIsStoredAndRestoredExactly) {
  const fs::path dir = fresh_dir("records", "modes");
  int cases = 0;
  for (auto space : {SampleSpace::kSpatial, SampleSpace::kSpatiotemporal})
    for (auto method : {Method::new_training, Method::nonincremental_online,
                        Method::incremental_online, Method::incremental_offline})
      for (auto update : {OnlineUpdate::exact, OnlineUpdate::reconstructed})
        for (auto form : {TotalForm::squared, TotalForm::printed})
          for (auto by : {ClassifyBy::class_mean, ClassifyBy::nearest_neighbour,
                          ClassifyBy::warped_neighbour}) {
            const std::string what = to_string(space) + " " + to_string(method) + " " +
                                     to_string(update) + " " + to_string(form) + " " +
                                     to_string(by);
            try {
              ipca_test::Generator g(8, 5, 4, 40 + unsigned(cases));
              Config c;
              c.space = space;
              c.method = method;
              c.k = 2;
              c.solver = mimic::Solver::exact;
              c.criterion = mimic::Criterion::either;
              c.sample_threshold = {0.2, true};
              // Criterion 2 as printed has no relative form on-line: an absolute threshold.
              c.total_threshold = form == TotalForm::printed ? mimic::Threshold{40.0, false}
                                                             : mimic::Threshold{0.2, true};
              c.online_update = update;
              c.total_form = form;
              c.store_per_class = 4;
              c.classify_by = by;
              c.warp = {0.25, 0.75, 1.1};
              c.unknown_distance = {3.0, true};
              if (method == Method::new_training) c.initial = 8;
              IncrementalPca m(c);
              m.set_layout(body());
              m.set_preparation(root_scale(5));
              for (int i = 0; i < 14; ++i) m.update(g.next(i % 2 ? "wave" : "raise"));
              const std::string path = (dir / "m.mimic").string();
              m.save(path);
              IncrementalPca l = IncrementalPca::load(path);
              expect_same_config(l.config(), c, what);
              expect_same_preparation(l.preparation(), m.preparation(), what);
              EXPECT_EQ(l.serialise(), mimic::read_file(path, mimic::kModelFileKind)) << what;
              // Learning on from the loaded model is learning on from the saved one.
              for (int i = 0; i < 6; ++i) {
                auto s = g.next(i % 2 ? "wave" : "raise");
                m.update(s);
                l.update(s);
              }
              EXPECT_EQ(l.serialise(), m.serialise()) << what;
              for (int i = 0; i < 3; ++i) {
                auto s = g.next();
                const auto cm = m.classify(s), cl = l.classify(s);
                EXPECT_EQ(cm.label, cl.label) << what;
                EXPECT_EQ(cm.distance, cl.distance) << what;
                EXPECT_EQ(cm.unknown, cl.unknown) << what;
              }
            } catch (const std::exception& e) {
              ADD_FAILURE() << what << ": " << e.what();
            }
            ++cases;
          }
  EXPECT_EQ(cases, 2 * 4 * 2 * 2 * 3);
  fs::remove_all(dir);
}

TEST(ModelRecords, TheOfflineStartIsStoredAndRestoredExactly) {
  for (auto update : {OnlineUpdate::exact, OnlineUpdate::reconstructed}) {
    ipca_test::Generator g(8, 5, 4, 77);
    Config c;
    c.k = 2;
    c.online_update = update;
    c.method = Method::incremental_online;
    c.criterion = mimic::Criterion::sample;
    IncrementalPca m(c);
    std::vector<mimic::Sequence> initial;
    for (int i = 0; i < 6; ++i) initial.push_back(g.next(i % 2 ? "a" : "b"));
    m.start_offline(initial);
    IncrementalPca l = IncrementalPca::deserialise(m.serialise(), "start.mimic");
    EXPECT_EQ(l.config().online_update, update);
    EXPECT_FALSE(l.preparation());
    for (int i = 0; i < 5; ++i) {
      auto s = g.next("a");
      m.update(s);
      l.update(s);
    }
    EXPECT_EQ(l.serialise(), m.serialise()) << to_string(update);
  }
}

TEST(ModelRecords, FilesWithoutTheNewRecordsStillLoad) {
  // A container whose "PCA " record is version 1 and which has no "WARP" or "PREP" record
  // (written by the files branch at b92f4b4, before these records;
  // tests/core/data/pca-v1/README.md).
  IncrementalPca m = IncrementalPca::load((kData / "pca-v1/model.mimic").string());
  EXPECT_EQ(m.config().online_update, OnlineUpdate::exact);
  EXPECT_EQ(m.config().total_form, TotalForm::squared);
  EXPECT_EQ(m.config().classify_by, ClassifyBy::nearest_neighbour);
  EXPECT_EQ(m.config().warp, mimic::WarpConfig{});
  EXPECT_EQ(m.config().unknown_distance.value, 0.0);
  EXPECT_FALSE(m.preparation());
  EXPECT_EQ(m.updates(), 12u);
  EXPECT_EQ(m.k(), 2);
  EXPECT_EQ(m.layout().names_string(), "head,hand,foot");
  const auto cls = m.classes();
  ASSERT_EQ(cls.size(), 2u);
  EXPECT_EQ(cls[0].label, "M1");
  EXPECT_EQ(cls[0].stored, 2u);
  EXPECT_NEAR(cls[0].trace, 23.8, 1e-3);  // what `mimic model show` printed for it
  const Eigen::VectorXd ev = m.eigenvalues();
  EXPECT_NEAR(ev(0), 1591.36, 0.01);
  EXPECT_NEAR(ev(1), 945.817, 0.001);
  // Saved again it is a "PCA " v2 file that loads to the same model.
  IncrementalPca back = IncrementalPca::deserialise(m.serialise(), "again");
  EXPECT_EQ(back.eigenvalues(), m.eigenvalues());
  EXPECT_EQ(back.serialise(), m.serialise());

  // mimic 0.1's files (no container) too.
  IncrementalPca old = IncrementalPca::load((kData / "mimic-0.1/model.mimic").string());
  EXPECT_EQ(old.config().online_update, OnlineUpdate::exact);
  EXPECT_EQ(old.config().total_form, TotalForm::squared);
  EXPECT_EQ(old.config().classify_by, ClassifyBy::class_mean);
  EXPECT_FALSE(old.preparation());
}

TEST(ModelRecords, ADamagedRecordIsRefusedNamingTheFileAndField) {
  IncrementalPca m = full_model();
  const std::string good = m.serialise();
  ASSERT_NO_THROW(IncrementalPca::deserialise(good, "good.mimic"));
  const Where pca = record(good, "PCA "), warp = record(good, "WARP"), prep = record(good, "PREP");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();

  // "PCA " v2's two fields.
  expect_refused(patched(good, pca.at + kOnlineUpdate, std::uint8_t(2)), "PCA ", "online-update");
  expect_refused(patched(good, pca.at + kTotalForm, std::uint8_t(7)), "PCA ", "total-form");
  // "WARP": window, velocity, mirror, unknown-distance, its form.
  expect_refused(patched(good, warp.at, nan), "WARP", "warp-window");
  expect_refused(patched(good, warp.at, -0.5), "WARP", "warp-window");
  expect_refused(patched(good, warp.at + 8, -1.0), "WARP", "warp-velocity");
  expect_refused(patched(good, warp.at + 16, inf), "WARP", "warp-mirror");
  expect_refused(patched(good, warp.at + 24, -2.0), "WARP", "unknown-distance");
  expect_refused(patched(good, warp.at + 32, std::uint8_t(3)), "WARP", "unknown-distance form");
  // "PREP": frames, max-gap, max-missing, normalise, root-reference, the markers it names.
  expect_refused(patched(good, prep.at, std::uint64_t(1)), "PREP", "frames");
  expect_refused(patched(good, prep.at, std::uint64_t(1) << 40), "PREP", "frames");
  // A well-formed preparation of another q than the model's sequences (5).
  expect_refused(patched(good, prep.at, std::uint64_t(6)), "",
                 "the recorded preparation makes sequences of 6 frames, the model's are 5");
  expect_refused(patched(good, prep.at + 8, nan), "PREP", "max-gap");
  expect_refused(patched(good, prep.at + 8, -1.0), "PREP", "max-gap");
  expect_refused(patched(good, prep.at + 16, 1.5), "PREP", "max-missing");
  expect_refused(patched(good, prep.at + 24, std::uint8_t(4)), "PREP", "normalise");
  const std::size_t reference = prep.at + 25 + 8 + std::string("hip_c").size();
  expect_refused(patched(good, reference, std::uint8_t(2)), "PREP", "root-reference");
  {
    std::string s = good;
    const std::size_t root = prep.at + 25 + 8;
    ASSERT_EQ(s.compare(root, 5, "hip_c"), 0);
    s[root + 4] = 'x';  // a root marker the layout does not have
    reseal(s);
    expect_refused(s, "PREP", "hip_x");
  }
  {
    std::string s = good;  // a marker name's length past the record
    const std::size_t root_length = prep.at + 25;
    expect_refused(patched(s, root_length, std::uint64_t(1) << 20), "PREP", "root-marker");
  }
  // Record versions this reader does not know.
  expect_refused(patched(good, warp.header + 4, std::uint16_t(4)), "", "record 'WARP' version 4");
  expect_refused(patched(good, prep.header + 4, std::uint16_t(9)), "", "record 'PREP' version 9");
  expect_refused(patched(good, pca.header + 4, std::uint16_t(4)), "", "record 'PCA ' version 4");
  // A warped-neighbour model without its settings.
  {
    std::string s = good.substr(0, warp.header) + good.substr(warp.at + warp.length);
    reseal(s);
    expect_refused(s, "", "'WARP' with its settings is missing");
  }
  // A record longer than its fields.
  {
    std::string s = good.substr(0, prep.at + prep.length) + std::string(8, '\0') +
                    good.substr(prep.at + prep.length);
    const std::uint64_t longer = prep.length + 8;
    std::memcpy(s.data() + prep.header + 8, &longer, 8);
    reseal(s);
    expect_refused(s, "PREP", "damaged model file");
  }
  // Without the preparation record the same model loads with an unknown preparation.
  {
    std::string s = good.substr(0, prep.header) + good.substr(prep.at + prep.length);
    reseal(s);
    IncrementalPca l = IncrementalPca::deserialise(s, "no-prep.mimic");
    EXPECT_FALSE(l.preparation());
    EXPECT_EQ(l.config().classify_by, ClassifyBy::warped_neighbour);
  }
}

TEST(ModelRecords, TheDisplacementWeightIsWARPVersion2AndOnlyWhenUsed) {
  // Without the displacement (0, the default) the record stays version 1, byte for byte what
  // mimic wrote before it existed, so an older mimic still reads the file.
  IncrementalPca plain = full_model();
  const std::string v1 = plain.serialise();
  const Where w1 = record(v1, "WARP");
  EXPECT_EQ(version_of(v1, w1), 1);
  EXPECT_EQ(w1.length, 4u * 8 + 1);
  EXPECT_EQ(IncrementalPca::deserialise(v1, "v1.mimic").config().warp.displacement, 0.0);

  // With it: version 2, the weight after the v1 fields, restored exactly.
  Config c = plain.config();
  c.warp.displacement = 0.75;
  ipca_test::Generator g(8, 5, 4, 31);
  IncrementalPca m = trained(c, g, {"raise", "wave"}, 12);
  const std::string v2 = m.serialise();
  const Where w2 = record(v2, "WARP");
  EXPECT_EQ(version_of(v2, w2), 2);
  ASSERT_EQ(w2.length, w1.length + 8);
  IncrementalPca back = IncrementalPca::deserialise(v2, "v2.mimic");
  EXPECT_EQ(back.config().warp, c.warp);
  EXPECT_EQ(back.serialise(), v2);
  // It changes what classify compares (here the distances), and comes back with the model.
  const mimic::Sequence probe = g.next("wave");
  EXPECT_EQ(back.classify(probe).distance, m.classify(probe).distance);
  EXPECT_NE(m.classify(probe).distance, plain.classify(probe).distance);
  // A damaged weight is refused by name; a v2 record without it is damaged.
  expect_refused(patched(v2, w2.at + 33, -1.0), "WARP", "warp-displacement");
  expect_refused(patched(v2, w2.at + 33, std::numeric_limits<double>::quiet_NaN()), "WARP",
                 "warp-displacement");
  expect_refused(patched(v1, w1.header + 4, std::uint16_t(2)), "WARP", "damaged model file");
  // The model refuses a negative weight in its configuration.
  c.warp.displacement = -0.5;
  EXPECT_THROW(IncrementalPca{c}, mimic::Error);
}

TEST(ModelRecords, TheShortlistIsWARPVersion3AndOnlyWhenUsed) {
  // Without a shortlist (shortlist_rows 0) the record is v1 or v2 as before, byte for byte, and
  // reads back as the exact search; with one it is v3: v2's fields (the displacement always), then
  // the rows and the classes (i64 each).
  IncrementalPca plain = full_model();
  const std::string v1 = plain.serialise();
  const Where w1 = record(v1, "WARP");
  EXPECT_EQ(version_of(v1, w1), 1);
  EXPECT_EQ(IncrementalPca::deserialise(v1, "v1.mimic").config().warp.shortlist_rows, 0);

  Config c = plain.config();
  c.k = 3;
  c.warp.shortlist_rows = 2;
  c.warp.shortlist_classes = 3;
  ipca_test::Generator g(8, 5, 4, 37);
  IncrementalPca m = trained(c, g, {"wave", "raise", "swing", "kick"}, 16);
  const std::string v3 = m.serialise();
  const Where w3 = record(v3, "WARP");
  EXPECT_EQ(version_of(v3, w3), 3);
  ASSERT_EQ(w3.length, w1.length + 8 + 16);
  std::int64_t rows = 0, classes = 0;
  std::memcpy(&rows, v3.data() + w3.at + 41, 8);
  std::memcpy(&classes, v3.data() + w3.at + 49, 8);
  EXPECT_EQ(rows, 2);
  EXPECT_EQ(classes, 3);
  IncrementalPca back = IncrementalPca::deserialise(v3, "v3.mimic");
  EXPECT_EQ(back.config().warp, c.warp);
  EXPECT_EQ(back.serialise(), v3);
  const mimic::Sequence probe = g.next("wave");
  const mimic::Classification a = back.classify(probe), b = m.classify(probe);
  EXPECT_EQ(a.label, b.label);
  EXPECT_EQ(a.distance, b.distance);
  EXPECT_EQ(a.margin, b.margin);
  // Damaged fields are refused by name; a v3 record without them is damaged.
  expect_refused(patched(v3, w3.at + 41, std::int64_t(0)), "WARP", "warp-shortlist-rows");
  expect_refused(patched(v3, w3.at + 41, std::int64_t(-3)), "WARP", "warp-shortlist-rows");
  expect_refused(patched(v3, w3.at + 49, std::int64_t(1)), "WARP", "warp-shortlist-classes");
  expect_refused(patched(v3, w3.at + 49, std::int64_t(mimic::kMaxShortlistClasses + 1)), "WARP",
                 "warp-shortlist-classes");
  expect_refused(patched(v3, w3.at + 33, -1.0), "WARP", "warp-displacement");
  expect_refused(patched(v1, w1.header + 4, std::uint16_t(3)), "WARP", "damaged model file");
  // An older file (v2: the displacement, no shortlist) reads as the exact search.
  Config d = plain.config();
  d.warp.displacement = 0.5;
  IncrementalPca m2 = trained(d, g, {"wave", "raise"}, 8);
  const IncrementalPca old2 = IncrementalPca::deserialise(m2.serialise(), "v2.mimic");
  EXPECT_EQ(old2.config().warp.shortlist_rows, 0);
  EXPECT_EQ(old2.config().warp.displacement, 0.5);
  // The model refuses a shortlist of fewer than 2 classes or negative rows.
  c.warp.shortlist_classes = 1;
  EXPECT_THROW(IncrementalPca{c}, mimic::Error);
  c.warp.shortlist_classes = 2;
  c.warp.shortlist_rows = -1;
  EXPECT_THROW(IncrementalPca{c}, mimic::Error);
}

TEST(ModelRecords, TheDefaultKSavedBeforeTheFirstSequenceStillBecomesMinOfKAndD) {
  // k left to the defaults (Config::k_at_most_dimension: min(k, d) at the first sequence), saved
  // before any sequence: "PCA " v3 with the flag, so that the reloaded model still lowers k on a
  // small layout (here d 8 < k 16) instead of refusing it as an explicit k.
  Config c;
  c.k = 16;
  c.k_at_most_dimension = true;
  IncrementalPca fresh(c);
  fresh.set_layout(body());
  const std::string v3 = fresh.serialise();
  const Where p3 = record(v3, "PCA ");
  EXPECT_EQ(version_of(v3, p3), 3);
  EXPECT_EQ(std::uint8_t(v3[p3.at + kKAtMostDimension]), 1);
  IncrementalPca back = IncrementalPca::deserialise(v3, "fresh.mimic");
  EXPECT_TRUE(back.config().k_at_most_dimension);
  EXPECT_EQ(back.serialise(), v3);
  ipca_test::Generator g(8, 5, 4, 41);
  for (int i = 0; i < 4; ++i) back.update(g.next(i % 2 ? "wave" : "raise"));
  EXPECT_EQ(back.k(), 8);
  EXPECT_EQ(back.config().k, 8);
  // Once k is settled the flag is gone and the record is v2, byte for byte as before v3.
  const std::string after = back.serialise();
  EXPECT_EQ(version_of(after, record(after, "PCA ")), 2);
  EXPECT_FALSE(IncrementalPca::deserialise(after, "after.mimic").config().k_at_most_dimension);

  // An explicit k 16 (the flag off) saved before its first sequence is v2 and still refused on
  // the small layout.
  c.k_at_most_dimension = false;
  IncrementalPca explicit_k(c);
  explicit_k.set_layout(body());
  const std::string v2 = explicit_k.serialise();
  EXPECT_EQ(version_of(v2, record(v2, "PCA ")), 2);
  IncrementalPca back2 = IncrementalPca::deserialise(v2, "explicit.mimic");
  EXPECT_FALSE(back2.config().k_at_most_dimension);
  const std::string msg = error_of([&] { back2.update(g.next("wave")); });
  EXPECT_NE(msg.find("k = 16 exceeds the dimension d = 8"), std::string::npos) << msg;

  // A damaged flag is refused by name; a newer version than the reader's is refused.
  expect_refused(patched(v3, p3.at + kKAtMostDimension, std::uint8_t(2)), "PCA ",
                 "k-at-most-dimension");
  expect_refused(patched(v3, p3.header + 4, std::uint16_t(4)), "", "record 'PCA ' version 4");
}

TEST(ModelRecords, APreparationOfAnotherQIsRefused) {
  IncrementalPca m = full_model();  // learned sequences of 5 frames
  const std::string msg = error_of([&] { m.set_preparation(root_scale(6)); });
  EXPECT_NE(msg.find("sequences of 6 frames but the model has learned sequences of 5"),
            std::string::npos)
      << msg;
  EXPECT_EQ(m.preparation()->frames, 5u);  // unchanged
  // Before anything is learned any q is taken (the first sequence must then have it).
  IncrementalPca empty(m.config());
  empty.set_preparation(root_scale(6));
  EXPECT_EQ(empty.preparation()->frames, 6u);
}

TEST(ModelRecords, MergeKeepsThePreparationAndRefusesADifferentOne) {
  auto learn = [](std::optional<PrepareConfig> p, std::uint32_t seed) {
    ipca_test::Generator g(8, 5, 4, seed);
    Config c;
    c.k = 3;
    IncrementalPca m(c);
    m.set_layout(body());
    if (p) m.set_preparation(*p);
    for (int i = 0; i < 8; ++i) m.update(g.next(i % 2 ? "wave" : "raise"));
    return m;
  };
  const PrepareConfig prep = root_scale(5);
  const IncrementalPca with = learn(prep, 41), without = learn(std::nullopt, 42);
  // Either side's recorded preparation is the merged model's (it used to be the first's only).
  for (const IncrementalPca& merged :
       {IncrementalPca::merge(with, without), IncrementalPca::merge(without, with)}) {
    ASSERT_TRUE(merged.preparation().has_value());
    EXPECT_TRUE(mimic::same_preparation(*merged.preparation(), prep));
  }
  EXPECT_FALSE(IncrementalPca::merge(without, learn(std::nullopt, 43)).preparation().has_value());
  // Two models prepared differently are not one model.
  PrepareConfig centroid = prep;
  centroid.normalise = {};
  centroid.normalise.mode = Normalisation::centroid_scale;
  const std::string msg = error_of([&] { IncrementalPca::merge(with, learn(centroid, 44)); });
  EXPECT_NE(msg.find("model merge: the models were trained on sequences prepared differently"),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("normalise"), std::string::npos) << msg;
}
