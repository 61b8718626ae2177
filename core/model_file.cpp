// The model file: everything a restart of IncrementalPca needs, in the checked container of every
// state file (base/container.hpp): magic MIMICPCA, the records "PCA " (the model), "WARP" (the
// warped-neighbour classifier's settings) and "PREP" (how the sequences were prepared, when the
// model recorded it), a length and a CRC-32, written atomically. Older files still read: version 1
// (mimic 0.1: the "PCA " v1 body without records) and containers without "WARP"/"PREP" or with
// "PCA " v1 (= exact on-line update, squared criterion 2, class-mean-era classifier settings,
// unknown preparation). Format: docs/formats.md, "Model files".
#include <climits>
#include <cmath>
#include <cstring>

#include "base/atomic_file.hpp"
#include "base/container.hpp"
#include "base/error.hpp"
#include "base/numbers.hpp"
#include "base/read_file.hpp"
#include "base/text.hpp"
#include "core/ipca.hpp"
#include "core/matrix_codec.hpp"
#include "core/preparation.hpp"

namespace mimic {

namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr char kMagic[] = "MIMICPCA";
constexpr char kPcaTag[] = "PCA ";
// Version 2 appends online-update and total-form to the configuration, version 3 the flag
// k-at-most-dimension (Config::k_at_most_dimension); a model without it set is still written as
// version 2 (the flag is only set before the first sequence: init_shape clears it).
constexpr std::uint16_t kPcaRecordVersion = 3;
constexpr char kWarpTag[] = "WARP";
// Version 2 appends the displacement weight, version 3 the shortlist (rows, classes); a model
// without them is still written as the oldest version that holds it (v1: neither).
constexpr std::uint16_t kWarpRecordVersion = 3;
constexpr char kPrepTag[] = "PREP";
constexpr std::uint16_t kPrepRecordVersion = 1;
// A marker name in the preparation.
constexpr std::size_t kMaxMarkerName = 4096;
// Classes, raw samples and growth events a file may hold.
constexpr std::uint64_t kMaxClasses = 1u << 20;
constexpr std::uint64_t kMaxRawSamples = 1u << 24;
constexpr std::uint64_t kMaxGrowthEvents = 1u << 24;
constexpr std::uint64_t kMaxLayoutText = 1u << 20;
// The pending block (block * cols columns of rows values) is allocated, not read: bounded apart.
constexpr std::uint64_t kMaxPendingValues = 1u << 27;

// The model's fields on top of the container's field writer and reader, with the names the format
// gives them.
struct Writer {
  FieldWriter& w;
  void u8(std::uint8_t v) { w.u8(v); }
  void u64(std::uint64_t v) { w.u64(v); }
  void i64(std::int64_t v) { w.i64(v); }
  void f64(double v) { w.f64(v); }
  void str(const std::string& v) { w.str(v); }
  // A model with a value that is not finite (an overflow while learning or merging) is never
  // written: the reader would refuse the file.
  void mat(const MatrixXd& m) {
    if (!m.allFinite())
      throw Error("the model holds values that are not finite (an overflow?); it was not saved");
    write_matrix(w, m);
  }
  void vec(const VectorXd& v) { mat(MatrixXd(v)); }
};

}  // namespace

struct ModelCodec {
  static void write_config(Writer& w, const Config& c) {
    w.u8(std::uint8_t(c.space));
    w.u8(std::uint8_t(c.method));
    w.i64(c.k);
    w.i64(c.k_max);
    w.u8(std::uint8_t(c.criterion));
    w.f64(c.sample_threshold.value);
    w.u8(c.sample_threshold.relative);
    w.f64(c.total_threshold.value);
    w.u8(c.total_threshold.relative);
    w.f64(c.forgetting);
    w.u64(c.store_per_class);
    w.u8(std::uint8_t(c.classify_by));
    w.f64(c.unknown.value);
    w.u8(c.unknown.relative);
    w.u8(std::uint8_t(c.solver));
    w.i64(c.extra_rank);
    w.i64(c.block);
    w.i64(c.reorthonormalise_every);
    w.u8(c.lazy);
    w.u64(c.initial);
    w.u64(c.grow_after);
    w.u64(c.lazy_buffer);
    w.u8(c.keep_coefficients);
    // "PCA " v2:
    w.u8(std::uint8_t(c.online_update));
    w.u8(std::uint8_t(c.total_form));
    // "PCA " v3:
    if (pca_version(c) >= 3) w.u8(c.k_at_most_dimension);
  }
  // The oldest "PCA " version that holds the configuration: 3 when k is still the default to be
  // made min(k, d) at the first sequence, else 2 (byte for byte what mimic wrote before v3).
  static std::uint16_t pca_version(const Config& c) { return c.k_at_most_dimension ? 3 : 2; }
  // The configuration as "PCA " record version `version` holds it (v1: the exact on-line update
  // and the squared criterion 2, the only ones there were; v1 and v2: k as explicit, not lowered
  // to d at the first sequence).
  static Config read_config(FieldReader& r, std::uint16_t version) {
    Config c;
    c.space = r.enumeration<SampleSpace>(2, "space");
    c.method = r.enumeration<Method>(5, "method");
    c.k = r.integer<int>(1, kMaxK, "k");
    c.k_max = r.integer<int>(0, INT_MAX, "k-max");
    c.criterion = r.enumeration<Criterion>(4, "criterion");
    c.sample_threshold.value = r.finite("sample threshold");
    c.sample_threshold.relative = r.flag("sample threshold form");
    c.total_threshold.value = r.finite("total threshold");
    c.total_threshold.relative = r.flag("total threshold form");
    c.forgetting = r.finite("forgetting");
    c.store_per_class = r.count(kMaxStorePerClass, "store-per-class");
    c.classify_by = r.enumeration<ClassifyBy>(3, "classify-by");
    c.unknown.value = r.finite("unknown threshold");
    c.unknown.relative = r.flag("unknown threshold form");
    c.solver = r.enumeration<Solver>(3, "solver");
    c.extra_rank = r.integer<int>(0, kMaxExtraRank, "extra-rank");
    c.block = r.integer<int>(1, kMaxBlock, "block");
    c.reorthonormalise_every = r.integer<int>(1, INT_MAX, "reorthonormalise-every");
    c.lazy = r.flag("lazy");
    c.initial = r.u64();
    c.grow_after = r.u64();
    c.lazy_buffer = r.count(kMaxLazyBuffer, "lazy-buffer");
    c.keep_coefficients = r.flag("keep-coefficients");
    if (version >= 2) {
      c.online_update = r.enumeration<OnlineUpdate>(2, "online-update");
      c.total_form = r.enumeration<TotalForm>(2, "total-form");
    }
    if (version >= 3) c.k_at_most_dimension = r.flag("k-at-most-dimension");
    return c;
  }

  // "WARP" v1: the warped-neighbour classifier (core/classifier.hpp's WarpConfig) and its
  // distance-based unknowns; v2 appends the displacement weight; v3 the shortlist's rows and
  // classes (v1 and v2: no shortlist, the exact search).
  static std::uint16_t warp_version(const Config& c) {
    if (c.warp.shortlist_rows != 0) return 3;
    return c.warp.displacement != 0 ? 2 : 1;
  }
  static void write_warp(FieldWriter& w, const Config& c) {
    w.f64(c.warp.window);
    w.f64(c.warp.velocity);
    w.f64(c.warp.mirror);
    w.f64(c.unknown_distance.value);
    w.flag(c.unknown_distance.relative);
    if (warp_version(c) >= 2) w.f64(c.warp.displacement);
    if (warp_version(c) >= 3) {
      w.i64(c.warp.shortlist_rows);
      w.i64(c.warp.shortlist_classes);
    }
  }
  static void read_warp(FieldReader& r, Config& c, std::uint16_t version) {
    auto non_negative = [&](const char* what) {
      const double v = r.finite(what);
      if (v < 0) r.fail(std::string(what) + " is negative (" + general_text(v) + ")");
      return v;
    };
    c.warp.window = non_negative("warp-window");
    c.warp.velocity = non_negative("warp-velocity");
    c.warp.mirror = non_negative("warp-mirror");
    c.unknown_distance.value = non_negative("unknown-distance");
    c.unknown_distance.relative = r.flag("unknown-distance form");
    c.warp.displacement = version >= 2 ? non_negative("warp-displacement") : 0.0;
    c.warp.shortlist_rows = 0;
    c.warp.shortlist_classes = WarpConfig{}.shortlist_classes;
    if (version >= 3) {
      c.warp.shortlist_rows = r.integer<int>(1, kMaxK, "warp-shortlist-rows");
      c.warp.shortlist_classes = r.integer<int>(2, kMaxShortlistClasses, "warp-shortlist-classes");
    }
    r.expect_end();
  }

  // "PREP" v1: the preparation the model learned from (core/resample.hpp's PrepareConfig).
  static void write_preparation(FieldWriter& w, const PrepareConfig& p) {
    w.u64(p.frames);
    w.f64(p.max_gap);
    w.f64(p.max_missing);
    w.u8(std::uint8_t(p.normalise.mode));
    w.str(p.normalise.root);
    w.u8(std::uint8_t(p.normalise.reference));
    w.str(p.normalise.scale_a);
    w.str(p.normalise.scale_b);
  }
  static PrepareConfig read_preparation(FieldReader& r, const Layout& layout) {
    PrepareConfig p;
    p.frames = r.count(kMaxMatrixSide, "frames");
    if (p.frames < 2) r.fail("frames is " + std::to_string(p.frames) + " (at least 2)");
    p.max_gap = r.f64();  // +inf: no limit
    if (!(p.max_gap >= 0)) r.fail("max-gap is " + general_text(p.max_gap) + " (must be >= 0)");
    p.max_missing = r.finite("max-missing");
    if (p.max_missing < 0 || p.max_missing > 1)
      r.fail("max-missing is " + general_text(p.max_missing) + " (must be in [0, 1])");
    p.normalise.mode = r.enumeration<Normalisation>(4, "normalise");
    p.normalise.root = r.str(kMaxMarkerName, "root-marker");
    p.normalise.reference = r.enumeration<RootReference>(2, "root-reference");
    p.normalise.scale_a = r.str(kMaxMarkerName, "scale-markers");
    p.normalise.scale_b = r.str(kMaxMarkerName, "scale-markers");
    r.expect_end();
    if (!layout.empty()) {
      try {
        validate(layout, p);  // the markers it names are the model's
      } catch (const Error& e) {
        r.fail(std::string("preparation does not fit the model's layout: ") + e.what());
      }
    }
    return p;
  }

  static std::string encode(IncrementalPca& m, CheckpointId checkpoint) {
    m.refresh();
    m.flush_store();
    m.flush_pending();
    ContainerWriter file(kMagic, checkpoint);
    Writer w{file.record(kPcaTag, pca_version(m.cfg_))};
    write_config(w, m.cfg_);
    w.str(m.layout_.empty() ? std::string() : m.layout_.names_string());
    w.i64(m.layout_.empty() ? 0 : m.layout_.dims());
    w.str(m.layout_.empty() ? std::string() : m.layout_.bones_string());
    w.u8(m.truncated_);
    w.i64(m.kmax_);
    w.i64(m.k_);
    w.i64(m.rows_);
    w.i64(m.cols_);
    w.i64(m.q_);
    w.f64(m.w_);
    w.u64(m.updates_);
    w.mat(m.mean_);
    w.mat(m.scatter_);
    w.f64(m.trace_);
    w.mat(m.U_);
    w.vec(m.lam_);
    w.i64(m.pending_.cols());
    w.u64(m.flushes_);
    w.u8(m.dirty_);
    w.mat(m.evecs_);
    w.vec(m.evals_);
    w.mat(m.E_);
    w.mat(m.mu_);
    w.u8(m.have_basis_);
    w.u8(m.frozen_);
    w.mat(m.chain_.A);
    w.mat(m.chain_.B);
    w.mat(m.chain_.C);
    w.mat(m.chain_.G);
    w.f64(m.chain_.w);
    w.u64(m.classes_.size());
    for (const auto& c : m.classes_) {
      w.str(c.label);
      w.f64(c.n);
      w.mat(c.mean);
      w.f64(c.trace);
      w.u64(c.seen);
      w.u64(c.next);
      w.u64(c.store.size());
      for (const auto& a : c.store) w.mat(a);
    }
    w.u64(m.raw_.size());
    for (const auto& r : m.raw_) {
      w.mat(r.X);
      w.i64(r.cls);
      w.u64(r.step);
    }
    w.u64(m.growth_.size());
    for (const auto& g : m.growth_) {
      w.u64(g.update);
      w.i64(g.k_before);
      w.i64(g.k_after);
      w.u8(g.by_sample);
      w.u8(g.by_total);
      w.f64(g.sample_error);
      w.f64(g.total_error);
    }
    w.u64(m.rng_);
    write_warp(file.record(kWarpTag, warp_version(m.cfg_)), m.cfg_);
    if (m.preparation_)
      write_preparation(file.record(kPrepTag, kPrepRecordVersion), *m.preparation_);
    return file.finish();
  }

  static IncrementalPca decode(std::string_view b, const std::string& name) {
    auto fail = [&](const std::string& what) -> void { throw Error(name + ": " + what); };
    const Container file =
        Container::parse(b, kMagic, "model file", name, {kPcaTag, kWarpTag, kPrepTag}, kPcaTag);
    auto record = [&](const char* tag, std::uint16_t newest) -> const Container::Record* {
      const Container::Record* rec = file.find(tag);
      if (rec && (rec->version < 1 || rec->version > newest))
        file.fail(std::string("record '") + tag + "' version " + std::to_string(rec->version) +
                  " is not supported (this mimic reads versions 1 to " + std::to_string(newest) +
                  "; a newer mimic wrote it?)");
      return rec;
    };
    const Container::Record* rec = record(kPcaTag, kPcaRecordVersion);
    if (!rec) file.fail("damaged model file: it holds no model (record 'PCA ' missing)");
    FieldReader r = file.reader(*rec);
    Config cfg = read_config(r, rec->version);
    if (const Container::Record* warp = record(kWarpTag, kWarpRecordVersion)) {
      FieldReader wr = file.reader(*warp);
      read_warp(wr, cfg, warp->version);
    } else if (cfg.classify_by == ClassifyBy::warped_neighbour) {
      file.fail(
          "damaged model file: classify-by is warped-neighbour but the record 'WARP' with "
          "its settings is missing");
    }
    IncrementalPca m;
    try {
      m = IncrementalPca(cfg);  // validates the configuration
    } catch (const Error& e) {
      fail(std::string("mismatched model file: ") + e.what());
    }
    const std::string names = r.str(kMaxLayoutText, "marker names");
    const int dims = r.integer<int>(0, 3, "dims");
    const std::string bones = r.str(kMaxLayoutText, "bones");
    if (!names.empty()) {
      try {
        m.layout_ = Layout::from_strings(names, dims, bones);
      } catch (const Error& e) {
        fail(std::string("layout: ") + e.what());
      }
    }
    m.truncated_ = r.flag("truncated");
    m.kmax_ = r.integer<int>(0, INT_MAX, "effective k-max");
    m.k_ = r.integer<int>(0, INT_MAX, "k");
    m.rows_ = r.integer<Index>(0, std::int64_t(kMaxMatrixSide), "rows");
    m.cols_ = r.integer<Index>(0, std::int64_t(kMaxMatrixSide), "columns");
    m.q_ = r.integer<Index>(0, std::int64_t(kMaxMatrixSide), "frames");
    m.w_ = r.finite("sample weight");
    m.updates_ = r.u64();
    m.mean_ = read_matrix(r, "mean");
    m.scatter_ = read_matrix(r, "scatter");
    m.trace_ = r.finite("scatter trace");
    m.U_ = read_matrix(r, "truncated factors");
    m.lam_ = read_vector(r, "truncated values");
    const auto pending_cols = r.integer<Index>(0, std::int64_t(kMaxMatrixSide), "pending block");
    m.flushes_ = r.u64();
    m.dirty_ = r.flag("dirty");
    m.evecs_ = read_matrix(r, "eigenvectors");
    m.evals_ = read_vector(r, "eigenvalues");
    m.E_ = read_matrix(r, "eigenspace");
    m.mu_ = read_matrix(r, "representation mean");
    m.have_basis_ = r.flag("have-basis");
    m.frozen_ = r.flag("frozen");
    m.chain_.A = read_matrix(r, "coefficient moments");
    m.chain_.B = read_matrix(r, "coefficient sums");
    m.chain_.C = read_matrix(r, "cross moments");
    m.chain_.G = read_matrix(r, "centred sums");
    m.chain_.w = r.finite("coefficient weight");
    // Each class takes at least 8 + 8 + 16 + 8 + 8 + 8 + 8 bytes; each raw sample 16 + 8 + 8; each
    // growth event 8 + 8 + 8 + 1 + 1 + 8 + 8.
    const auto nclasses = r.items(kMaxClasses, 64, "class count");
    for (std::size_t i = 0; i < nclasses; ++i) {
      IncrementalPca::ClassStats c;
      c.label = r.str(kMaxLabelBytes, "class label");
      if (std::string why = label_problem(c.label); !why.empty())
        r.fail("class " + std::to_string(i + 1) + ": " + why);
      c.n = r.finite("class weight");
      c.mean = read_matrix(r, "mean of class " + c.label);
      c.trace = r.finite("class scatter trace");
      c.seen = r.u64();
      c.next = r.u64();
      const auto ns = r.items(cfg.store_per_class, 16, "class store");
      for (std::size_t j = 0; j < ns; ++j)
        c.store.push_back(read_matrix(r, "stored sample of class " + c.label));
      m.classes_.push_back(std::move(c));
    }
    const auto nraw = r.items(kMaxRawSamples, 32, "raw sample count");
    for (std::size_t i = 0; i < nraw; ++i) {
      IncrementalPca::RawSample s;
      s.X = read_matrix(r, "raw sample");
      s.cls = r.integer<int>(-1, std::int64_t(kMaxClasses), "raw sample class");
      s.step = r.u64();
      m.raw_.push_back(std::move(s));
    }
    const auto ngrowth = r.items(kMaxGrowthEvents, 42, "growth event count");
    for (std::size_t i = 0; i < ngrowth; ++i) {
      GrowthEvent g;
      g.update = r.u64();
      g.k_before = r.integer<int>(0, INT_MAX, "k before growth");
      g.k_after = r.integer<int>(0, INT_MAX, "k after growth");
      g.by_sample = r.flag("by-sample");
      g.by_total = r.flag("by-total");
      g.sample_error = r.f64();
      g.total_error = r.f64();
      m.growth_.push_back(g);
    }
    m.rng_ = r.u64();
    r.expect_end();
    if (const Container::Record* prep = record(kPrepTag, kPrepRecordVersion)) {
      FieldReader pr = file.reader(*prep);
      m.preparation_ = read_preparation(pr, m.layout_);
    }
    // Consistency: every size follows from rows, cols and k.
    auto want = [&](const MatrixXd& x, Index rr, Index cc, const char* what) {
      if (x.rows() != rr || x.cols() != cc)
        fail(std::string("mismatched model file: ") + what + " is " + std::to_string(x.rows()) +
             " x " + std::to_string(x.cols()) + ", expected " + std::to_string(rr) + " x " +
             std::to_string(cc));
    };
    const Index R = m.rows_, C = m.cols_;
    if (R <= 0 || C <= 0 || m.q_ <= 0) {
      if (R != 0 || C != 0 || m.updates_ != 0) fail("mismatched model file: bad shape");
      // An empty model holds no statistics: a matrix of no values but a side of up to 2^24 would
      // cost that many steps in every pass over it (a 565-byte file took seconds to load and save).
      for (const auto& [x, what] : {std::pair<const MatrixXd*, const char*>{&m.mean_, "mean"},
                                    {&m.scatter_, "scatter"},
                                    {&m.U_, "truncated factors"},
                                    {&m.evecs_, "eigenvectors"},
                                    {&m.E_, "eigenspace"},
                                    {&m.mu_, "representation mean"},
                                    {&m.chain_.A, "coefficient moments"},
                                    {&m.chain_.B, "coefficient sums"},
                                    {&m.chain_.C, "cross moments"},
                                    {&m.chain_.G, "centred sums"}})
        want(*x, 0, 0, what);
      if (m.lam_.size() != 0 || m.evals_.size() != 0 || !m.classes_.empty() || !m.raw_.empty())
        fail("mismatched model file: an empty model holds values, classes or samples");
      return m;  // an empty model
    }
    if (cfg.space == SampleSpace::kSpatial ? C != m.q_ : (C != 1 || R % m.q_ != 0))
      fail("mismatched model file: shape does not fit the sample space");
    if (m.k_ < 1 || m.k_ > m.kmax_ || m.kmax_ > R)
      fail("mismatched model file: k = " + std::to_string(m.k_) +
           ", k-max = " + std::to_string(m.kmax_) + ", d = " + std::to_string(R));
    if (m.preparation_ && Index(m.preparation_->frames) != m.q_)
      fail("mismatched model file: the recorded preparation makes sequences of " +
           std::to_string(m.preparation_->frames) + " frames, the model's are " +
           std::to_string(m.q_));
    if (!m.layout_.empty()) {
      const Index lr = cfg.space == SampleSpace::kSpatial ? R : R / m.q_;
      if (Index(m.layout_.rows()) != lr)
        fail("mismatched model file: layout does not fit the shape");
    }
    want(m.mean_, R, C, "mean");
    // (The paper's on-line update folds one sample at a time: its pending block is one sample.)
    if (pending_cols != Index(m.reconstructed() ? 1 : cfg.block) * C)
      fail("mismatched model file: block size");
    if (std::uint64_t(R) * std::uint64_t(pending_cols) > kMaxPendingValues)
      fail("mismatched model file: block " + std::to_string(cfg.block) + " x " + std::to_string(R) +
           " x " + std::to_string(C) + " values are more than the limit " +
           std::to_string(kMaxPendingValues));
    m.pending_ = MatrixXd::Zero(R, pending_cols);
    if (m.truncated_) {
      want(m.scatter_, 0, 0, "scatter");
      if (m.U_.rows() != R || m.U_.cols() != m.lam_.size() ||
          m.U_.cols() > std::min<Index>(R, m.kmax_ + cfg.extra_rank))
        fail("mismatched model file: truncated factors");
    } else {
      want(m.scatter_, R, R, "scatter");
      want(m.U_, 0, 0, "truncated factors");
    }
    if (m.evecs_.rows() != R || m.evecs_.cols() != m.evals_.size())
      fail("mismatched model file: eigen-decomposition");
    if (!m.dirty_ && m.evecs_.cols() < m.k_) fail("mismatched model file: too few eigenvectors");
    const Index kc = m.E_.cols();
    want(m.E_, R, kc, "eigenspace");
    if (m.have_basis_ && kc != m.k_ && !m.frozen_) fail("mismatched model file: eigenspace width");
    want(m.mu_, R, C, "representation mean");
    if (!m.offline() && cfg.keep_coefficients) {
      want(m.chain_.A, kc, kc, "coefficient moments");
      want(m.chain_.B, kc, C, "coefficient sums");
      want(m.chain_.C, R, kc, "cross moments");
      want(m.chain_.G, R, C, "centred sums");
    }
    for (const auto& c : m.classes_) {
      want(c.mean, R, C, ("mean of class " + c.label).c_str());
      for (const auto& a : c.store) want(a, kc, C, ("stored sample of class " + c.label).c_str());
    }
    for (const auto& s : m.raw_) {
      want(s.X, R, C, "raw sample");
      if (s.cls >= int(m.classes_.size()) || s.cls < -1 || s.step >= m.updates_)
        fail("mismatched model file: raw sample index");
    }
    if (m.w_ < 0) fail("mismatched model file: negative sample weight");
    m.T_ = MatrixXd::Identity(kc, kc);
    m.t_ = MatrixXd::Zero(kc, C);
    m.store_identity_ = true;
    return m;
  }
};

std::string IncrementalPca::serialise(CheckpointId checkpoint) {
  return ModelCodec::encode(*this, checkpoint);
}

IncrementalPca IncrementalPca::deserialise(std::string_view bytes, const std::string& name) {
  return ModelCodec::decode(bytes, name);
}

void IncrementalPca::save(const std::string& path, CheckpointId checkpoint) {
  write_file_atomically(path, serialise(checkpoint));
}

IncrementalPca IncrementalPca::load(const std::string& path) {
  return deserialise(read_file(path, kModelFileKind), path);
}

std::optional<CheckpointId> IncrementalPca::checkpoint_of(std::string_view bytes) {
  return Container::peek(bytes, kMagic);
}

}  // namespace mimic
