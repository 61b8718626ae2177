// Writes the structure-aware seeds of the fuzz targets into tests/fuzz/corpus/ (run by hand after a
// format change: `build/bin/fuzz_make_seeds tests/fuzz/corpus`): valid model files and LDA states
// of several kinds (each sample space, solver and method; classes, stores, raw samples, growth
// history; the legacy formats too), marker CSVs, ranges and layouts. Deterministic output.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "core/ipca.hpp"
#include "core/lda.hpp"
#include "core/marker_csv.hpp"
#include "core/resample.hpp"

namespace fs = std::filesystem;
using namespace mimic;

namespace {

void put(const fs::path& dir, const std::string& name, const std::string& bytes) {
  fs::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary) << bytes;
}

Sequence seq(std::mt19937_64& rng, Eigen::Index rows, Eigen::Index q, const std::string& label,
             double shift) {
  std::normal_distribution<double> n(0, 1);
  Sequence s;
  s.X.resize(rows, q);
  for (Eigen::Index i = 0; i < s.X.size(); ++i) s.X.data()[i] = 50 + shift + 5 * n(rng);
  s.label = label;
  return s;
}

// The "PCA " record (the first) of a container as version 1 had it: without online-update and
// total-form, the two bytes after the 114-byte configuration (codes 0: exact, squared).
std::string pca_v1_payload(const std::string& v2) {
  const std::size_t body = 40 + 16;
  std::uint64_t length;
  std::memcpy(&length, v2.data() + 40 + 8, 8);
  return v2.substr(body, 114) + v2.substr(body + 116, length - 116);
}

// mimic 0.1's model file: the "PCA " v1 payload under a 24-byte header.
std::string as_version1(const std::string& v2) {
  const std::string payload = pca_v1_payload(v2);
  std::string s = v2.substr(0, 8);
  const std::uint32_t one = 1, zero = 0;
  s.append(reinterpret_cast<const char*>(&one), 4);
  s.append(reinterpret_cast<const char*>(&zero), 4);
  const std::uint64_t total = 24 + payload.size() + 4;
  s.append(reinterpret_cast<const char*>(&total), 8);
  s += payload;
  const std::uint32_t crc = crc32(s);
  s.append(reinterpret_cast<const char*>(&crc), 4);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path root = argc > 1 ? argv[1] : "tests/fuzz/corpus";
  std::mt19937_64 rng(17);
  const Layout layout({"head", "hand", "foot"}, 2, {{0, 1}, {0, 2}});

  // Models.
  struct Kind {
    const char* name;
    Config c;
    Eigen::Index rows, q;
  };
  std::vector<Kind> kinds;
  {
    Config c;
    c.k = 2;
    kinds.push_back({"spatial-online", c, 6, 4});
    c.method = Method::incremental_online;
    c.criterion = Criterion::either;
    kinds.push_back({"spatial-incremental", c, 6, 4});
    c = Config();
    c.space = SampleSpace::kSpatiotemporal;
    c.k = 3;
    c.store_per_class = 3;
    c.classify_by = ClassifyBy::nearest_neighbour;
    kinds.push_back({"spatiotemporal-nn", c, 6, 4});
    c = Config();
    c.k = 2;
    c.solver = Solver::truncated;
    c.extra_rank = 2;
    kinds.push_back({"truncated", c, 6, 4});
    c = Config();
    c.k = 2;
    c.method = Method::incremental_offline;
    kinds.push_back({"offline-raw", c, 6, 3});
    c = Config();
    c.k = 2;
    c.method = Method::new_training;
    c.initial = 3;
    kinds.push_back({"new-training", c, 6, 3});
    // The records beyond "PCA " v1: the paper's update and criterion 2 as printed, the
    // warped-neighbour settings, a preparation ("PREP", in the kinds marked below).
    c = Config();
    c.k = 2;
    c.method = Method::incremental_online;
    c.criterion = Criterion::either;
    c.online_update = OnlineUpdate::reconstructed;
    c.total_form = TotalForm::printed;
    c.total_threshold = {40.0, false};
    kinds.push_back({"reconstructed-printed", c, 6, 4});
    c = Config();
    c.k = 2;
    c.store_per_class = 3;
    c.classify_by = ClassifyBy::warped_neighbour;
    c.warp = {0.25, 0.5, 1.1};
    c.unknown_distance = {2.5, true};
    kinds.push_back({"warped-prep", c, 6, 4});
  }
  for (const Kind& k : kinds) {
    IncrementalPca m(k.c);
    m.set_layout(layout);
    const bool records = k.c.online_update != OnlineUpdate::exact ||
                         k.c.total_form != TotalForm::squared ||
                         k.c.classify_by == ClassifyBy::warped_neighbour;
    if (k.c.classify_by == ClassifyBy::warped_neighbour) {
      PrepareConfig p;
      p.frames = std::size_t(k.q);
      p.normalise.mode = Normalisation::root_scale;
      p.normalise.root = "head";
      p.normalise.reference = RootReference::first;
      p.normalise.scale_a = "head";
      p.normalise.scale_b = "foot";
      m.set_preparation(p);
    }
    for (int i = 0; i < 8; ++i)
      m.update(seq(rng, k.rows, k.q, i % 2 ? "wave" : "M2+M5", i % 2 ? 0 : 10));
    const std::string v2 = m.serialise(CheckpointId{3, 0x5eed});
    put(root / "model", std::string(k.name) + ".mimic", v2);
    // (Version 1 had no field for the new settings.)
    if (!records) put(root / "model", std::string(k.name) + "-v1.mimic", as_version1(v2));
  }
  put(root / "model", "empty.mimic", IncrementalPca().serialise());

  // LDA states.
  for (int keep = 0; keep < 2; ++keep)
    for (SampleSpace space : {SampleSpace::kSpatial, SampleSpace::kSpatiotemporal}) {
      LdaModel m(LdaOptions{space, keep == 1});
      m.set_layout(layout);
      for (int i = 0; i < 6; ++i) m.add(seq(rng, 6, 3, i % 3 ? "raise right hand" : "M1", i));
      const std::string name = std::string(space == SampleSpace::kSpatial ? "spatial" : "st") +
                               (keep ? "-scatter" : "-trace");
      put(root / "lda_state", name + ".lda", m.serialise(CheckpointId{2, 0x5eed}));
      put(root / "lda_state", name + "-text.lda", m.to_text());
    }
  put(root / "lda_state", "empty.lda", LdaModel().serialise());

  // Marker CSVs.
  {
    MarkerFile f;
    f.header.layout = layout;
    f.header.fps = 15;
    f.header.meta = {{"subject", "3"}, {"glitch", "none"}};
    for (int i = 0; i < 6; ++i) {
      Frame fr(layout.size());
      fr.time = i / 15.0;
      fr.label = i < 3 ? "wave" : "M2+M5";
      for (std::size_t m = 0; m < layout.size(); ++m) {
        fr.markers[m].visible = !(i == 2 && m == 1);
        fr.markers[m].p = {100.0 + i + m, 80.5 - m, 0};
        fr.markers[m].confidence = fr.markers[m].visible ? 0.5 + 0.1 * double(m) : 0;
      }
      f.frames.push_back(fr);
    }
    const std::string csv = marker_csv(f);
    put(root / "marker_csv", "2d.csv", csv);
    std::string crlf;
    for (char c : csv) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
    put(root / "marker_csv", "2d-crlf.csv", crlf);
    MarkerFile g = f;
    g.header.layout = Layout({"a", "b"}, 3, {{0, 1}});
    for (Frame& fr : g.frames) {
      fr.markers.resize(2);
      fr.markers[0].p[2] = -3.25;
    }
    put(root / "marker_csv", "3d.csv", marker_csv(g));
  }

  // Ranges.
  put(root / "ranges", "basic.csv",
      "# take 3\nstart,end,label\n0.0,1.25,rest\n1.25,5.25,raise right hand\n5.25,6.0,rest\n"
      "6.0,10.0,M2\n");
  put(root / "ranges", "crlf.csv", "0,5,rest\r\n5,9,M1\r\n9,12,rest\r\n12,16,M2+M5\r\n");

  // Layouts.
  put(root / "layout", "bones.yaml",
      "dims: 2\nmarkers: [head, neck, hand]\nbones: [[head, neck], [neck, hand]]\n");
  put(root / "layout", "3d.yaml", "dims: 3\nmarkers:\n  - a\n  - b\nbones: []\n");

  // Payloads: caps '\0' meta structure '\0' payload (two markers, 2D: 6 doubles).
  {
    std::string payload(6 * sizeof(double), '\0');
    const double v[6] = {1.5, 2.5, 1.0, 3.0, 4.0, 0.5};
    std::memcpy(payload.data(), v, sizeof v);
    const std::string caps =
        "application/x-mimic-markers, markers=(string)\"a,b\", bones=(string)\"a-b\", "
        "dims=(int)2, framerate=(fraction)15/1";
    const std::string meta =
        "meta, markers=(string)\"a,b\", bones=(string)\"a-b\", dims=(int)2, width=(int)320, "
        "height=(int)240, label=(string)M1, distance=(double)1.5, margin=(double)0.25, "
        "unknown=(boolean)false, learned=(boolean)true";
    put(root / "payloads", "markers.bin", caps + '\0' + meta + '\0' + payload);
    const std::string seq_caps =
        "application/x-mimic-sequence, markers=(string)\"a\", bones=(string)\"\", dims=(int)2, "
        "frames=(int)3";
    put(root / "payloads", "sequence.bin",
        seq_caps + '\0' + "meta, label=(string)wave" + '\0' + payload);
  }
  return 0;
}
