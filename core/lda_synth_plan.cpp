#include "core/lda_synth_plan.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/playback.hpp"

namespace mimic {

const char* to_string(LearnFrom from) {
  switch (from) {
    case LearnFrom::kClassification:
      return "classification";
    case LearnFrom::kBoth:
      return "both";
    case LearnFrom::kLabels:
      break;
  }
  return "labels";
}

namespace {
bool decided(const std::optional<Decision>& d) {
  return d && d->learned && !d->unknown && !d->label.empty();
}
}  // namespace

std::string learn_as(LearnFrom from, const std::string& label,
                     const std::optional<Decision>& decision) {
  switch (from) {
    case LearnFrom::kLabels:
      return label;
    case LearnFrom::kClassification:
      return decided(decision) ? decision->label : std::string();
    case LearnFrom::kBoth:
      if (decision) return decided(decision) ? decision->label : std::string();
      return label;
  }
  return std::string();
}

bool nothing_to_learn_from(LearnFrom from, const std::string& label,
                           const std::optional<Decision>& decision) {
  if (!learn_as(from, label, decision).empty()) return false;
  return from == LearnFrom::kClassification ? !decision : (!decision && label.empty());
}

std::string imitation_answer(const std::string& label, const std::optional<Decision>& decision) {
  if (!decision) return label;
  return decision->unknown ? std::string() : decision->label;
}

std::vector<BlendSpec> parse_blends(const std::string& text) {
  std::vector<BlendSpec> blends;
  std::size_t from = 0, part = 1;
  while (from <= text.size()) {
    std::size_t to = text.find(';', from);
    if (to == std::string::npos) to = text.size();
    const std::string one = text.substr(from, to - from);
    if (one.find_first_not_of(" \t") != std::string::npos) {
      try {
        blends.push_back(BlendSpec::parse(one));
      } catch (const Error& e) {
        throw Error(std::string(e.what()) + " (blend part " + std::to_string(part) + ", \"" + one +
                    "\")");
      }
    }
    from = to + 1;
    ++part;
  }
  return blends;
}

std::vector<SubsetScore> choose_behaviours(const ClassScalars& scalars, std::size_t count,
                                           std::size_t top) {
  if (count > scalars.classes())
    throw Error("select-count=" + std::to_string(count) + " but only " +
                std::to_string(scalars.classes()) + " behaviours were learned");
  RankOptions ro;
  ro.top = top;
  return rank_subsets(scalars, count, ro);
}

std::vector<Sequence> configured_behaviours(const LdaModel& model,
                                            const std::vector<BlendSpec>& blends,
                                            const std::optional<std::vector<std::size_t>>& chosen,
                                            SynthesisAnchor anchor) {
  std::vector<Sequence> behaviours;
  BlendOptions bo;
  bo.anchor = anchor;
  for (const BlendSpec& b : blends) behaviours.push_back(blend(model, b, bo).sequence);
  if (chosen || blends.empty()) {
    const LdaModel::EigenBehaviours eb = model.eigen_behaviours();
    if (chosen)
      for (std::size_t i : *chosen) behaviours.push_back(model.synthesise(i, eb, anchor));
    else
      for (std::size_t i = 0; i < model.classes(); ++i)
        behaviours.push_back(model.synthesise(i, eb, anchor));
  }
  return behaviours;
}

std::size_t behaviour_frames(const PlaybackOptions& o) {
  if (o.frames_per_behaviour > 0) return o.frames_per_behaviour;
  double d = o.behaviour_duration;
  if (d <= 0.0) d = o.mean_span;
  if (d > 0.0) return std::max<std::size_t>(1, std::size_t(std::llround(d * o.rate)));
  return std::max<std::size_t>(1, o.sequence_frames);
}

namespace {
// A behaviour at playback length: n frames 1/rate apart, from 0.
Sequence at_length(const Sequence& s, std::size_t n, double rate) {
  Sequence r = resample(s, n, n > 1 ? double(n - 1) / rate : 0.0);
  r.label = s.label;
  r.t_begin = 0.0;
  r.t_end = n > 1 ? double(n - 1) / rate : 0.0;
  return r;
}
}  // namespace

Programme plan_playback(const std::vector<Sequence>& behaviours, Eigen::Index rows,
                        const Eigen::VectorXd& rest, const PlaybackOptions& o) {
  const std::size_t n = behaviour_frames(o);
  std::vector<Sequence> items;
  for (const Sequence& b : behaviours) {
    if (b.X.rows() != rows)
      throw Error("a behaviour to play has " + std::to_string(b.X.rows()) + " rows, not " +
                  std::to_string(rows));
    items.push_back(at_length(b, n, o.rate));
  }
  Programme p;
  if (o.max_speed > 0.0) {
    ChainOptions c;
    c.rate = o.rate;
    c.max_speed = o.max_speed;
    c.dims = o.dims;
    c.hold_rest = o.rest_hold;
    const ChainResult r = chain(rest, items, c);
    p.X = r.sequence.X;
    p.labels.assign(std::size_t(p.X.cols()), std::string());
    for (const ChainSegment& seg : r.segments)
      if (seg.kind == ChainSegment::Kind::kBehaviour) {
        p.items.push_back({seg.label, seg.first, seg.frames});
        for (std::size_t j = 0; j < seg.frames; ++j) p.labels[seg.first + j] = seg.label;
      }
    return p;
  }
  Eigen::Index cols = 0;
  for (const Sequence& s : items) cols += s.X.cols();
  p.X.resize(rows, cols);
  Eigen::Index at = 0;
  for (const Sequence& s : items) {
    p.X.middleCols(at, s.X.cols()) = s.X;
    p.items.push_back({s.label, std::size_t(at), std::size_t(s.X.cols())});
    for (Eigen::Index j = 0; j < s.X.cols(); ++j) p.labels.push_back(s.label);
    at += s.X.cols();
  }
  return p;
}

}  // namespace mimic
