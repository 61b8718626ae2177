// The model file: everything a restart of IncrementalPca needs, in a versioned binary format with a
// length and a CRC-32, written atomically. Format: docs/formats.md, "Model files".
#include <array>
#include <bit>
#include <cmath>
#include <cstring>

#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/ipca.hpp"

namespace mimic {

namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr char kMagic[8] = {'M', 'I', 'M', 'I', 'C', 'P', 'C', 'A'};
constexpr std::size_t kHeader = 24;  // magic, version, reserved, length
static_assert(std::endian::native == std::endian::little,
              "model files are little-endian; this build assumes a little-endian machine");

std::uint32_t crc32(std::string_view bytes) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : bytes) c = table[(c ^ b) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

class Writer {
 public:
  template <typename T>
  void pod(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    out.append(b, sizeof(T));
  }
  void u8(std::uint8_t v) { pod(v); }
  void u32(std::uint32_t v) { pod(v); }
  void u64(std::uint64_t v) { pod(v); }
  void i64(std::int64_t v) { pod(v); }
  void f64(double v) { pod(v); }
  void str(const std::string& s) {
    u64(s.size());
    out += s;
  }
  void mat(const MatrixXd& m) {
    u64(std::uint64_t(m.rows()));
    u64(std::uint64_t(m.cols()));
    if (m.size() > 0)
      out.append(reinterpret_cast<const char*>(m.data()), std::size_t(m.size()) * sizeof(double));
  }
  void vec(const VectorXd& v) { mat(MatrixXd(v)); }
  std::string out;
};

class Reader {
 public:
  Reader(std::string_view b, std::string name) : bytes(b), pos(kHeader), name_(std::move(name)) {}
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(name_ + ": damaged model file: " + what + " (at byte " + std::to_string(pos) + ")");
  }
  void need(std::size_t n) const {
    if (n > end - pos) fail("field runs past the end of the data");
  }
  template <typename T>
  T pod() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, bytes.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  std::uint8_t u8() { return pod<std::uint8_t>(); }
  std::uint32_t u32() { return pod<std::uint32_t>(); }
  std::uint64_t u64() { return pod<std::uint64_t>(); }
  std::int64_t i64() { return pod<std::int64_t>(); }
  double f64() { return pod<double>(); }
  bool flag() {
    const auto v = u8();
    if (v > 1) fail("flag is " + std::to_string(v) + ", not 0 or 1");
    return v == 1;
  }
  template <typename E>
  E enumeration(int count, const char* what) {
    const auto v = u8();
    if (v >= count) fail(std::string(what) + " has the unknown code " + std::to_string(v));
    return E(v);
  }
  std::string str() {
    const auto n = u64();
    need(n);
    std::string s(bytes.substr(pos, n));
    pos += n;
    return s;
  }
  MatrixXd mat() {
    const auto r = u64(), c = u64();
    if (r > (1u << 24) || c > (1u << 24)) fail("matrix size out of range");
    const std::uint64_t n = r * c;
    if (n > (end - pos) / sizeof(double)) fail("matrix runs past the end of the data");
    MatrixXd m(static_cast<Index>(r), static_cast<Index>(c));
    if (n > 0) std::memcpy(m.data(), bytes.data() + pos, n * sizeof(double));
    pos += n * sizeof(double);
    return m;
  }
  VectorXd vec() {
    MatrixXd m = mat();
    if (m.cols() != 1 && m.size() != 0)
      fail("vector stored with " + std::to_string(m.cols()) + " columns");
    return m.size() == 0 ? VectorXd() : VectorXd(m.col(0));
  }
  std::string_view bytes;
  std::size_t pos;
  std::size_t end = 0;
  std::string name_;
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
  }
  static Config read_config(Reader& r) {
    Config c;
    c.space = r.enumeration<SampleSpace>(2, "space");
    c.method = r.enumeration<Method>(5, "method");
    c.k = int(r.i64());
    c.k_max = int(r.i64());
    c.criterion = r.enumeration<Criterion>(4, "criterion");
    c.sample_threshold.value = r.f64();
    c.sample_threshold.relative = r.flag();
    c.total_threshold.value = r.f64();
    c.total_threshold.relative = r.flag();
    c.forgetting = r.f64();
    c.store_per_class = r.u64();
    c.classify_by = r.enumeration<ClassifyBy>(2, "classify-by");
    c.unknown.value = r.f64();
    c.unknown.relative = r.flag();
    c.solver = r.enumeration<Solver>(3, "solver");
    c.extra_rank = int(r.i64());
    c.block = int(r.i64());
    c.reorthonormalise_every = int(r.i64());
    c.lazy = r.flag();
    c.initial = r.u64();
    c.grow_after = r.u64();
    c.lazy_buffer = r.u64();
    c.keep_coefficients = r.flag();
    return c;
  }

  static std::string encode(IncrementalPca& m) {
    // Format version 1 has no field for these two settings yet (they come with the next
    // container version); refuse rather than write a file that would load as something else.
    if (m.cfg_.online_update != OnlineUpdate::exact || m.cfg_.total_form != TotalForm::squared)
      throw Error("model file: a model with online-update=" + to_string(m.cfg_.online_update) +
                  " or total-form=" + to_string(m.cfg_.total_form) +
                  " cannot be saved in format version 1 (only exact and squared)");
    m.refresh();
    m.flush_store();
    m.flush_pending();
    Writer w;
    w.out.append(kMagic, 8);
    w.u32(kModelFormatVersion);
    w.u32(0);
    w.u64(0);  // total length, patched below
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
    const std::uint64_t total = w.out.size() + 4;
    std::memcpy(w.out.data() + 16, &total, 8);
    w.u32(crc32(w.out));
    return w.out;
  }

  static IncrementalPca decode(std::string_view b, const std::string& name) {
    auto fail = [&](const std::string& what) -> void { throw Error(name + ": " + what); };
    if (b.size() < 8 || std::memcmp(b.data(), kMagic, 8) != 0)
      fail("not a mimic model file (it does not start with MIMICPCA)");
    if (b.size() < kHeader + 4)
      fail("truncated model file (" + std::to_string(b.size()) + " bytes, shorter than a header)");
    std::uint32_t version;
    std::uint64_t total;
    std::memcpy(&version, b.data() + 8, 4);
    std::memcpy(&total, b.data() + 16, 8);
    if (version == 0 || version > kModelFormatVersion)
      fail("model file format version " + std::to_string(version) +
           " is not supported (this mimic reads version " + std::to_string(kModelFormatVersion) +
           ")");
    if (total != b.size())
      fail(total > b.size() ? "truncated model file (" + std::to_string(b.size()) + " of " +
                                  std::to_string(total) + " bytes)"
                            : "model file has " + std::to_string(b.size() - total) +
                                  " unexpected bytes after its end");
    std::uint32_t stored;
    std::memcpy(&stored, b.data() + b.size() - 4, 4);
    const std::uint32_t actual = crc32(b.substr(0, b.size() - 4));
    if (stored != actual) {
      char buf[96];
      std::snprintf(buf, sizeof buf,
                    "integrity check failed (CRC-32 %08x, file says %08x): damaged", actual,
                    stored);
      fail(buf);
    }
    Reader r(b, name);
    r.end = b.size() - 4;
    Config cfg = read_config(r);
    IncrementalPca m;
    try {
      m = IncrementalPca(cfg);  // validates the configuration
    } catch (const Error& e) {
      fail(std::string("mismatched model file: ") + e.what());
    }
    const std::string names = r.str();
    const auto dims = r.i64();
    const std::string bones = r.str();
    if (!names.empty()) {
      try {
        m.layout_ = Layout::from_strings(names, int(dims), bones);
      } catch (const Error& e) {
        fail(std::string("layout: ") + e.what());
      }
    }
    m.truncated_ = r.flag();
    m.kmax_ = int(r.i64());
    m.k_ = int(r.i64());
    m.rows_ = r.i64();
    m.cols_ = r.i64();
    m.q_ = r.i64();
    m.w_ = r.f64();
    m.updates_ = r.u64();
    m.mean_ = r.mat();
    m.scatter_ = r.mat();
    m.trace_ = r.f64();
    m.U_ = r.mat();
    m.lam_ = r.vec();
    const auto pending_cols = r.i64();
    m.flushes_ = r.u64();
    m.dirty_ = r.flag();
    m.evecs_ = r.mat();
    m.evals_ = r.vec();
    m.E_ = r.mat();
    m.mu_ = r.mat();
    m.have_basis_ = r.flag();
    m.frozen_ = r.flag();
    m.chain_.A = r.mat();
    m.chain_.B = r.mat();
    m.chain_.C = r.mat();
    m.chain_.G = r.mat();
    m.chain_.w = r.f64();
    const auto nclasses = r.u64();
    if (nclasses > 1000000) r.fail("class count out of range");
    for (std::uint64_t i = 0; i < nclasses; ++i) {
      IncrementalPca::ClassStats c;
      c.label = r.str();
      c.n = r.f64();
      c.mean = r.mat();
      c.trace = r.f64();
      c.seen = r.u64();
      c.next = r.u64();
      const auto ns = r.u64();
      if (ns > cfg.store_per_class) r.fail("class store larger than store-per-class");
      for (std::uint64_t j = 0; j < ns; ++j) c.store.push_back(r.mat());
      m.classes_.push_back(std::move(c));
    }
    const auto nraw = r.u64();
    for (std::uint64_t i = 0; i < nraw; ++i) {
      IncrementalPca::RawSample s;
      s.X = r.mat();
      s.cls = int(r.i64());
      s.step = r.u64();
      m.raw_.push_back(std::move(s));
    }
    const auto ngrowth = r.u64();
    for (std::uint64_t i = 0; i < ngrowth; ++i) {
      GrowthEvent g;
      g.update = r.u64();
      g.k_before = int(r.i64());
      g.k_after = int(r.i64());
      g.by_sample = r.flag();
      g.by_total = r.flag();
      g.sample_error = r.f64();
      g.total_error = r.f64();
      m.growth_.push_back(g);
    }
    m.rng_ = r.u64();
    if (r.pos != r.end) r.fail("unexpected bytes after the last field");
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
      return m;  // an empty model
    }
    if (cfg.space == SampleSpace::kSpatial ? C != m.q_ : (C != 1 || R % m.q_ != 0))
      fail("mismatched model file: shape does not fit the sample space");
    if (m.k_ < 1 || m.k_ > m.kmax_ || m.kmax_ > R)
      fail("mismatched model file: k = " + std::to_string(m.k_) +
           ", k-max = " + std::to_string(m.kmax_) + ", d = " + std::to_string(R));
    if (!m.layout_.empty()) {
      const Index lr = cfg.space == SampleSpace::kSpatial ? R : R / m.q_;
      if (Index(m.layout_.rows()) != lr)
        fail("mismatched model file: layout does not fit the shape");
    }
    want(m.mean_, R, C, "mean");
    if (pending_cols != Index(cfg.block) * C) fail("mismatched model file: block size");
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
    if (!std::isfinite(m.w_) || m.w_ < 0 || !std::isfinite(m.trace_))
      fail("mismatched model file: non-finite statistics");
    if (!m.mean_.allFinite() || !m.scatter_.allFinite() || !m.U_.allFinite())
      fail("mismatched model file: non-finite statistics");
    m.T_ = MatrixXd::Identity(kc, kc);
    m.t_ = MatrixXd::Zero(kc, C);
    m.store_identity_ = true;
    return m;
  }
};

std::string IncrementalPca::serialise() { return ModelCodec::encode(*this); }

IncrementalPca IncrementalPca::deserialise(std::string_view bytes, const std::string& name) {
  return ModelCodec::decode(bytes, name);
}

void IncrementalPca::save(const std::string& path) { write_file_atomically(path, serialise()); }

IncrementalPca IncrementalPca::load(const std::string& path) {
  return deserialise(read_file(path), path);
}

}  // namespace mimic
