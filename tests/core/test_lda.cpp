// LdaModel: on-line per-class statistics against their batch definitions (eqs. 8-11), merging,
// eigen behaviours of S_B, synthesis, and the persisted state.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <filesystem>
#include <map>

#include "base/error.hpp"
#include "core/lda.hpp"
#include "core_test_support.hpp"
#include "synth_test_data.hpp"

using namespace mimic;
using synth_test::random_sequences;

namespace {

// Relative difference ||A - B|| / max(||B||, tiny).
double rel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-300);
}

Eigen::VectorXd vec(const Eigen::MatrixXd& M) {
  return Eigen::Map<const Eigen::VectorXd>(M.data(), M.size());
}

// Batch scatter of a set of samples about a given mean, in the given space.
Eigen::MatrixXd batch_scatter(const std::vector<const Eigen::MatrixXd*>& xs,
                              const Eigen::MatrixXd& m, SampleSpace space) {
  const Eigen::Index s = space == SampleSpace::kSpatial ? m.rows() : m.size();
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(s, s);
  for (const auto* x : xs) {
    const Eigen::MatrixXd d = *x - m;
    if (space == SampleSpace::kSpatial)
      S += d * d.transpose();
    else
      S += vec(d) * vec(d).transpose();
  }
  return S;
}

struct Batch {
  std::map<std::string, std::vector<const Eigen::MatrixXd*>> by_class;
  std::vector<const Eigen::MatrixXd*> all;
  Eigen::MatrixXd m;
  std::map<std::string, Eigen::MatrixXd> mi;
  Eigen::MatrixXd S, Swc, SB;
};

Batch batch(const std::vector<Sequence>& seqs, SampleSpace space) {
  Batch b;
  for (const auto& s : seqs) {
    b.by_class[s.label].push_back(&s.X);
    b.all.push_back(&s.X);
  }
  b.m = Eigen::MatrixXd::Zero(seqs[0].X.rows(), seqs[0].X.cols());
  for (const auto* x : b.all) b.m += *x;
  b.m /= double(b.all.size());
  b.S = batch_scatter(b.all, b.m, space);
  b.Swc = Eigen::MatrixXd::Zero(b.S.rows(), b.S.cols());
  b.SB = b.Swc;
  for (const auto& [label, xs] : b.by_class) {
    Eigen::MatrixXd mi = Eigen::MatrixXd::Zero(b.m.rows(), b.m.cols());
    for (const auto* x : xs) mi += *x;
    mi /= double(xs.size());
    b.mi[label] = mi;
    b.Swc += batch_scatter(xs, mi, space);
    b.SB += batch_scatter({&mi}, b.m, space) * double(xs.size());
  }
  return b;
}

class LdaSpaces : public ::testing::TestWithParam<SampleSpace> {};

}  // namespace

TEST_P(LdaSpaces, DecompositionEqualsBatchDefinitions) {
  const SampleSpace space = GetParam();
  const auto seqs = random_sequences(5, 6, 4, 11);
  LdaModel model(LdaOptions{space, true});
  for (const auto& s : seqs) model.add(s);
  const Batch b = batch(seqs, space);

  ASSERT_EQ(model.classes(), 5u);
  EXPECT_EQ(model.n(), seqs.size());
  EXPECT_LT(rel(model.mean(), b.m), 1e-12);
  for (const auto& [label, mi] : b.mi) {
    const auto i = model.index_of(label);
    ASSERT_TRUE(i);
    EXPECT_EQ(model.class_statistics(*i).n, b.by_class.at(label).size());
    EXPECT_LT(rel(model.class_statistics(*i).mean, mi), 1e-12);
  }
  EXPECT_LT(rel(model.within_scatter(), b.Swc), 1e-9);
  EXPECT_LT(rel(model.between_scatter(), b.SB), 1e-9);
  EXPECT_LT(rel(model.total_scatter(), b.S), 1e-9);  // eq. (8): S = S_wc + S_B
  EXPECT_LT(rel(b.Swc + b.SB, b.S), 1e-9);           // the identity itself, on the batch side
  EXPECT_NEAR(model.within_trace(), b.Swc.trace(), 1e-9 * b.Swc.trace());
  EXPECT_NEAR(model.between_trace(), b.SB.trace(), 1e-9 * b.SB.trace());
  const Eigen::Index expect_size = space == SampleSpace::kSpatial ? 6 : 24;
  EXPECT_EQ(model.scatter_size(), expect_size);
}

TEST_P(LdaSpaces, MergeOfTwoHalvesEqualsOneModel) {
  const SampleSpace space = GetParam();
  const auto seqs = random_sequences(4, 4, 3, 5);
  LdaModel whole(LdaOptions{space, true}), a(LdaOptions{space, true}), b(LdaOptions{space, true});
  for (std::size_t k = 0; k < seqs.size(); ++k) {
    whole.add(seqs[k]);
    (k % 3 == 0 ? a : b).add(seqs[k]);
  }
  a.merge(b);
  ASSERT_EQ(a.classes(), whole.classes());
  for (std::size_t i = 0; i < whole.classes(); ++i) {
    const auto& w = whole.class_statistics(i);
    const auto j = a.index_of(w.label);
    ASSERT_TRUE(j);
    const auto& m = a.class_statistics(*j);
    EXPECT_EQ(m.n, w.n);
    EXPECT_LT(rel(m.mean, w.mean), 1e-12);
    EXPECT_LT(rel(m.scatter, w.scatter), 1e-9);
    EXPECT_NEAR(m.scatter_trace, w.scatter_trace, 1e-9 * w.scatter_trace);
  }
  EXPECT_LT(rel(a.total_scatter(), whole.total_scatter()), 1e-9);
}

TEST_P(LdaSpaces, EigenBehavioursAreTheLeadingEigenvectorsOfSB) {
  const SampleSpace space = GetParam();
  const auto seqs = random_sequences(5, 8, 3, 21);
  LdaModel model(LdaOptions{space, true});
  for (const auto& s : seqs) model.add(s);
  const Batch b = batch(seqs, space);
  const auto eb = model.eigen_behaviours();
  ASSERT_EQ(eb.vectors.cols(), 4);  // c - 1
  ASSERT_EQ(eb.vectors.rows(), b.SB.rows());
  EXPECT_LT((eb.vectors.transpose() * eb.vectors - Eigen::MatrixXd::Identity(4, 4)).norm(), 1e-10);
  // S_B E = E diag(lambda), and lambda are the batch S_B's leading eigenvalues.
  EXPECT_LT(rel(b.SB * eb.vectors, eb.vectors * eb.values.asDiagonal()), 1e-9);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(b.SB);
  const Eigen::VectorXd top = es.eigenvalues().reverse().head(4);
  EXPECT_LT(rel(eb.values, top), 1e-9);
  // Signs are fixed: the largest-magnitude component of every vector is positive.
  for (Eigen::Index j = 0; j < 4; ++j) {
    Eigen::Index at = 0;
    eb.vectors.col(j).cwiseAbs().maxCoeff(&at);
    EXPECT_GT(eb.vectors(at, j), 0);
  }
  // Asking for fewer works; asking for more than the rank is capped by it.
  EXPECT_EQ(model.eigen_behaviours(2).vectors.cols(), 2);
  EXPECT_LE(model.eigen_behaviours(100).vectors.cols(),
            space == SampleSpace::kSpatial ? 8 : 4);  // rank S_B <= min(rows, (c-1) q) or c-1
}

TEST_P(LdaSpaces, SynthesisFollowsEquation11) {
  const SampleSpace space = GetParam();
  const auto seqs = random_sequences(4, 6, 5, 3);
  LdaModel model(LdaOptions{space, true});
  for (const auto& s : seqs) model.add(s);
  const Batch b = batch(seqs, space);
  const auto eb = model.eigen_behaviours();
  const Eigen::MatrixXd P = eb.vectors * eb.vectors.transpose();
  for (std::size_t i = 0; i < model.classes(); ++i) {
    const auto& label = model.class_statistics(i).label;
    const Eigen::MatrixXd off = b.mi.at(label) - b.m;
    Eigen::MatrixXd proj;
    if (space == SampleSpace::kSpatial) {
      proj = P * off;
    } else {
      proj = P * vec(off);
      proj.resize(off.rows(), off.cols());
    }
    const Sequence lit = model.synthesise(i, eb, SynthesisAnchor::kClassMean);
    const Sequence rec = model.synthesise(i, eb, SynthesisAnchor::kGrandMean);
    EXPECT_EQ(lit.label, label);
    EXPECT_LT(rel(lit.X, b.mi.at(label) + proj), 1e-12);  // E_B a_i + m_i
    EXPECT_LT(rel(rec.X, b.m + proj), 1e-12);             // E_B a_i + m
    if (space == SampleSpace::kSpatiotemporal) {
      // With k = c-1, E_B spans every class offset: the printed eq. (11) gives 2 m_i - m and the
      // reconstruction gives m_i back.
      EXPECT_LT(rel(lit.X, 2 * b.mi.at(label) - b.m), 1e-10);
      EXPECT_LT(rel(rec.X, b.mi.at(label)), 1e-10);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Spaces, LdaSpaces,
                         ::testing::Values(SampleSpace::kSpatial, SampleSpace::kSpatiotemporal),
                         [](const auto& p) { return std::string(to_string(p.param)); });

TEST(Lda, TraceOnlyModelKeepsExactTracesButNoMatrices) {
  const auto seqs = random_sequences(3, 5, 4, 8);
  LdaModel full(LdaOptions{SampleSpace::kSpatiotemporal, true});
  LdaModel light(LdaOptions{SampleSpace::kSpatiotemporal, false});
  for (const auto& s : seqs) {
    full.add(s);
    light.add(s);
  }
  EXPECT_NEAR(light.within_trace(), full.within_scatter().trace(), 1e-9 * light.within_trace());
  EXPECT_EQ(light.class_statistics(0).scatter.size(), 0);
  EXPECT_THROW(light.within_scatter(), Error);
  EXPECT_LT(rel(light.between_scatter(), full.between_scatter()), 1e-12);
  EXPECT_THROW(full.merge(light), Error);
}

TEST(Lda, RefusesBadSequencesWithClearMessages) {
  LdaModel model;
  Sequence s;
  s.X = Eigen::MatrixXd::Ones(4, 3);
  EXPECT_THROW(model.add(s), Error);  // no label
  s.label = "M1";
  model.add(s);
  Sequence wrong = s;
  wrong.X = Eigen::MatrixXd::Ones(4, 5);
  try {
    model.add(wrong);
    FAIL() << "a 4 x 5 sequence was accepted by a 4 x 3 model";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("4 x 5"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("resample"), std::string::npos) << e.what();
  }
  Sequence nan = s;
  nan.X(1, 1) = kNaN;
  EXPECT_THROW(model.add(nan), Error);
  Sequence empty;
  empty.label = "M1";
  EXPECT_THROW(model.add(empty), Error);
  EXPECT_EQ(model.n(), 1u);  // nothing half-added
  EXPECT_THROW(model.class_statistics(3), Error);
  EXPECT_THROW(model.add(s, "bad\nlabel"), Error);
}

TEST(Lda, RestPoseIsTheMeanOfTheFirstFrames) {
  const auto seqs = random_sequences(3, 4, 6, 2);
  LdaModel model;
  for (const auto& s : seqs) model.add(s);
  Eigen::VectorXd r1 = Eigen::VectorXd::Zero(4), r2 = r1;
  for (const auto& s : seqs) {
    r1 += s.X.col(0);
    r2 += s.X.leftCols(2).rowwise().mean();
  }
  r1 /= double(seqs.size());
  r2 /= double(seqs.size());
  EXPECT_LT(rel(model.rest_pose(), r1), 1e-12);
  EXPECT_LT(rel(model.rest_pose(2), r2), 1e-12);
  EXPECT_THROW(LdaModel().rest_pose(), Error);
}

TEST(LdaState, TextRoundTripIsExact) {
  for (SampleSpace space : {SampleSpace::kSpatial, SampleSpace::kSpatiotemporal}) {
    for (bool keep : {true, false}) {
      const auto seqs = random_sequences(3, 4, 3, 9);
      LdaModel model(LdaOptions{space, keep});
      model.set_layout(Layout({"a", "b"}, 2, {{0, 1}}));
      for (const auto& s : seqs) model.add(s);
      const std::string text = model.to_text();
      const LdaModel back = LdaModel::from_text(text);
      EXPECT_EQ(back.to_text(), text);
      EXPECT_EQ(back.options().space, space);
      ASSERT_TRUE(back.layout());
      EXPECT_EQ(*back.layout(), *model.layout());
      ASSERT_EQ(back.classes(), model.classes());
      for (std::size_t i = 0; i < model.classes(); ++i) {
        EXPECT_EQ(back.class_statistics(i).label, model.class_statistics(i).label);
        EXPECT_EQ(back.class_statistics(i).n, model.class_statistics(i).n);
        EXPECT_EQ(back.class_statistics(i).mean, model.class_statistics(i).mean);  // bit-exact
        EXPECT_EQ(back.class_statistics(i).scatter, model.class_statistics(i).scatter);
        EXPECT_EQ(back.class_statistics(i).scatter_trace, model.class_statistics(i).scatter_trace);
      }
    }
  }
}

TEST(LdaState, EmptyModelRoundTrips) {
  const LdaModel empty(LdaOptions{SampleSpace::kSpatiotemporal, false});
  const LdaModel back = LdaModel::from_text(empty.to_text());
  EXPECT_EQ(back.classes(), 0u);
  EXPECT_EQ(back.options().space, SampleSpace::kSpatiotemporal);
  EXPECT_EQ(back.to_text(), empty.to_text());
}

TEST(LdaState, SaveAndLoadThroughAFile) {
  const std::filesystem::path dir = core_test::fresh_dir("lda", "state");
  const std::string path = (dir / "synth_lda_state.txt").string();
  const auto seqs = random_sequences(2, 4, 2, 1);
  LdaModel model;
  for (const auto& s : seqs) model.add(s);
  model.save(path);
  EXPECT_EQ(LdaModel::load(path).to_text(), model.to_text());
  std::filesystem::remove(path);
  EXPECT_THROW(LdaModel::load(path), Error);
}

namespace {
// Re-seals a (tampered) body with a correct checksum, to reach the parser's own checks.
std::string reseal(const std::string& body) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%08x", crc32(body));
  return body + "crc32 " + buf + "\n";
}
std::string body_of(const std::string& text) { return text.substr(0, text.rfind("crc32 ")); }
std::string parse_error(const std::string& text) {
  try {
    LdaModel::from_text(text, "model.lda");
  } catch (const ParseError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not a ParseError: ") + e.what();
  }
  return "accepted";
}
}  // namespace

TEST(LdaState, DamagedStateIsRefusedWithItsPlace) {
  const auto seqs = random_sequences(2, 4, 2, 4);
  LdaModel model;
  for (const auto& s : seqs) model.add(s);
  const std::string text = model.to_text();

  // A flipped digit anywhere is caught by the checksum.
  std::string flipped = text;
  const std::size_t at = flipped.find("mean 4 2\n") + 9;
  flipped[at] = flipped[at] == '1' ? '2' : '1';
  EXPECT_NE(parse_error(flipped).find("checksum mismatch"), std::string::npos)
      << parse_error(flipped);
  // Truncation: no checksum line at the end.
  const std::string cut = text.substr(0, text.size() / 2);
  EXPECT_NE(parse_error(cut).find("model.lda:"), std::string::npos) << parse_error(cut);
  EXPECT_EQ(parse_error(cut).find("accepted"), std::string::npos);
  EXPECT_NE(parse_error("").find("crc32"), std::string::npos);

  // Resealed but inconsistent contents are named by line and column.
  std::string body = body_of(text);
  std::string v2 = body;
  v2.replace(0, 11, "mimic-lda 2");
  EXPECT_NE(parse_error(reseal(v2)).find("model.lda:1:11: format version 2"), std::string::npos)
      << parse_error(reseal(v2));
  std::string bad_number = body;
  const std::size_t mean_line = bad_number.find("mean 4 2\n") + 9;
  bad_number.replace(mean_line, 1, "x");
  const std::string msg = parse_error(reseal(bad_number));
  EXPECT_NE(msg.find("is not a finite number"), std::string::npos) << msg;
  EXPECT_NE(msg.find("model.lda:12:1:"), std::string::npos) << msg;  // first mean row, column 1
  std::string short_row = body;
  const std::size_t row_end = short_row.find('\n', mean_line);
  const std::size_t last_space = short_row.rfind(' ', row_end);
  short_row.erase(last_space, row_end - last_space);
  EXPECT_NE(parse_error(reseal(short_row)).find("has 1 values, expected 2"), std::string::npos)
      << parse_error(reseal(short_row));
  std::string bad_space = body;
  bad_space.replace(bad_space.find("space spatial"), 13, "space temporal");
  EXPECT_NE(parse_error(reseal(bad_space)).find("model.lda:2:7:"), std::string::npos)
      << parse_error(reseal(bad_space));
  std::string zero_n = body;
  zero_n.replace(zero_n.find("\nn 2\n"), 5, "\nn 0\n");
  EXPECT_NE(parse_error(reseal(zero_n)).find("not an integer in [1,"), std::string::npos)
      << parse_error(reseal(zero_n));
}

TEST(LdaState, FromStatisticsValidates) {
  ClassStatistics c;
  c.label = "M1";
  c.n = 2;
  c.mean = Eigen::MatrixXd::Zero(2, 2);
  c.scatter = Eigen::MatrixXd::Zero(2, 2);
  EXPECT_NO_THROW(LdaModel::from_statistics({}, 2, 2, {c}));
  ClassStatistics bad = c;
  bad.scatter = Eigen::MatrixXd::Zero(3, 3);
  EXPECT_THROW(LdaModel::from_statistics({}, 2, 2, {bad}), Error);
  bad = c;
  bad.n = 0;
  EXPECT_THROW(LdaModel::from_statistics({}, 2, 2, {bad}), Error);
  EXPECT_THROW(LdaModel::from_statistics({}, 2, 2, {c, c}), Error);  // label twice
}
