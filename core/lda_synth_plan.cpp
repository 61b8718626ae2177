#include "core/lda_synth_plan.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <utility>

#include "base/error.hpp"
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

namespace {
// Both criteria choose `count` of the learned behaviours.
void require_select_count(std::size_t count, std::size_t classes) {
  if (count > classes)
    throw Error("select-count=" + std::to_string(count) + " but only " + std::to_string(classes) +
                " behaviours were learned");
}
}  // namespace

std::vector<SubsetScore> choose_behaviours(const ClassScalars& scalars, std::size_t count,
                                           std::size_t top) {
  require_select_count(count, scalars.classes());
  RankOptions ro;
  ro.top = top;
  return rank_subsets(scalars, count, ro);
}

const char* to_string(ChoiceCriterion c) {
  return c == ChoiceCriterion::kDeterminant ? "determinant" : "relative-trace";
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

Frame Programme::frame(const Layout& layout, std::size_t j, double t) const {
  Sequence one;
  one.X = X.col(Eigen::Index(j));
  Frame f = one.frame(layout, 0, t);
  f.label = labels[j];
  return f;
}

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

std::uint64_t PlaybackClock::pts(std::uint64_t k) const {
  return base_ + std::uint64_t((unsigned __int128)k * 1000000000u * d_ / n_);
}

std::optional<PlaybackClock::Hole> PlaybackClock::start_at(std::uint64_t end) {
  const std::uint64_t at = next();
  if (end <= at) return std::nullopt;
  std::optional<Hole> hole;
  if (out_ > 0) hole = Hole{at, end - at};
  base_ = end;
  out_ = 0;
  return hole;
}

SynthOptions synth_options(const SynthSettings& s, double rate) {
  SynthOptions o;
  o.lda.space = s.space;
  o.lda.keep_scatter = s.keep_scatter;
  o.learn_from = s.learn_from;
  o.anchor = s.anchor;
  o.blend = s.blend;
  o.select_count = s.select == SynthSelect::kAuto ? s.select_count : 0;
  o.choice_top = kChoiceTop;
  o.criterion = s.criterion;
  // The determinant criterion needs each class's scatter matrix, not only its trace.
  o.lda.keep_scatter = s.keep_scatter || s.criterion == ChoiceCriterion::kDeterminant;
  o.playback.rate = rate;
  o.playback.frames_per_behaviour = s.frames_per_behaviour;
  o.playback.behaviour_duration = s.behaviour_duration;
  o.playback.max_speed = s.max_speed;
  o.playback.rest_hold = s.rest_hold;
  o.model_location = s.model_location;
  return o;
}

SynthSession::SynthSession(SynthOptions options)
    : o_(std::move(options)), blends_(parse_blends(o_.blend)), model_(o_.lda) {}

bool SynthSession::load() {
  const std::string& path = o_.model_location;
  if (path.empty()) return false;
  file_.emplace(path, "MIMICLDA", "lda-synth");
  if (!std::filesystem::exists(path)) return false;
  const std::string bytes = read_file(path, kLdaStateFileKind);
  LdaModel loaded = LdaModel::deserialise(bytes, path);
  if (loaded.options().space != o_.lda.space)
    throw Error(path + " holds a " + std::string(to_string(loaded.options().space)) +
                " model, but space=" + std::string(to_string(o_.lda.space)));
  model_ = std::move(loaded);
  loaded_ = true;
  if (partner_in(bytes, "MIMICLDA", path).empty())
    if (auto id = LdaModel::checkpoint_of(bytes)) file_->continue_from(*id);
  if (model_.layout()) layout_ = model_.layout();
  return true;
}

void SynthSession::save() {
  if (o_.model_location.empty() || model_.classes() == 0 || (paired_ && !changed_)) return;
  if (!file_) file_.emplace(o_.model_location, "MIMICLDA", "lda-synth");  // never loaded
  if (layout_ && !model_.layout()) model_.set_layout(*layout_);
  const CheckpointId id = file_->next();
  file_->save(model_.serialise(id), id);
  changed_ = false;
}

void SynthSession::save_checkpoint(const std::string& leader, CheckpointId id) {
  if (!file_) return;
  if (layout_ && !model_.layout()) model_.set_layout(*layout_);
  file_->save(with_pair_record(model_.serialise(id), "MIMICLDA", leader), id);
  paired_ = true;
  changed_ = false;
}

std::optional<SynthProblem> SynthSession::set_stream(const Layout& layout, int frames) {
  if (model_.classes() > 0 &&
      (Eigen::Index(layout.rows()) != model_.rows() || frames != model_.frames()))
    return SynthProblem{
        "Input sequences are " + std::to_string(layout.rows()) + " x " + std::to_string(frames) +
            " but the learned statistics are " + std::to_string(model_.rows()) + " x " +
            std::to_string(model_.frames()),
        "resample upstream (seqbuffer frames=" + std::to_string(model_.frames()) + ")"};
  if (model_.classes() > 0 && model_.layout() && !(*model_.layout() == layout)) {
    // Say what differs: the marker names, else the bones (the same markers, linked otherwise).
    const Layout& learned = *model_.layout();
    const bool names = layout.names_string() != learned.names_string();
    return SynthProblem{"Input " + std::string(names ? "markers " : "bones ") +
                            (names ? layout.names_string() : layout.bones_string()) +
                            " differ from the learned statistics' " +
                            (names ? learned.names_string()
                                   : learned.bones_string() + " (the markers are the same)"),
                        "model-location=\"" + o_.model_location + "\""};
  }
  if (!model_.layout() || model_.classes() == 0) model_.set_layout(layout);
  layout_ = layout;
  frames_ = frames;
  return std::nullopt;
}

SynthSession::Learned SynthSession::learn(Sequence seq, const std::optional<Decision>& decision) {
  Learned r;
  const std::string label = seq.label;
  r.as = learn_as(o_.learn_from, label, decision);
  if (!r.as.empty()) {
    seq.label = r.as;
    model_.add(seq);
    changed_ = true;
    if (seq.t_end > seq.t_begin) {
      span_sum_ += seq.t_end - seq.t_begin;
      ++span_count_;
    }
  } else if (!warned_unlearned_ && nothing_to_learn_from(o_.learn_from, label, decision)) {
    warned_unlearned_ = true;
    r.warning = std::string("learn-from=") + to_string(o_.learn_from) + ": sequences without " +
                (o_.learn_from == LearnFrom::kClassification
                     ? "a classification (MimicClassificationMeta) from a classifier"
                     : "a label or a classification") +
                " are not learned";
  }
  return r;
}

PlaybackOptions SynthSession::playback() const {
  PlaybackOptions p = o_.playback;
  p.mean_span = span_count_ > 0 ? span_sum_ / double(span_count_) : 0.0;
  p.sequence_frames = std::size_t(std::max<Eigen::Index>(0, model_.frames()));
  p.dims = layout_ ? layout_->dims() : 2;
  return p;
}

namespace {
Programme play(const LdaModel& model, const std::vector<Sequence>& behaviours,
               const PlaybackOptions& p) {
  const Eigen::VectorXd rest = p.max_speed > 0.0 ? model.rest_pose() : Eigen::VectorXd();
  return plan_playback(behaviours, model.rows(), rest, p);
}
}  // namespace

std::optional<Programme> SynthSession::answer(const std::string& label,
                                              const std::optional<Decision>& decision,
                                              std::string* not_learned) {
  const std::string wanted = imitation_answer(label, decision);
  const std::optional<std::size_t> i = wanted.empty() ? std::nullopt : model_.index_of(wanted);
  if (!i) {
    if (!wanted.empty() && !warned_unanswered_) {
      warned_unanswered_ = true;
      *not_learned = wanted;
    }
    return std::nullopt;
  }
  return play(model_, {model_.synthesise(*i, o_.anchor)}, playback());
}

Programme SynthSession::configured(std::optional<SynthChoice>* choice) {
  std::optional<std::vector<std::size_t>> chosen;
  choice->reset();
  if (o_.select_count > 0) {
    const ClassScalars sc = ClassScalars::from_model(model_);
    std::vector<SubsetScore> ranking;
    if (o_.criterion == ChoiceCriterion::kDeterminant) {
      require_select_count(o_.select_count, sc.classes());
      if (!model_.options().keep_scatter)
        throw Error("criterion=determinant needs each class's scatter matrix, but the model" +
                    (o_.model_location.empty() ? std::string() : " \"" + o_.model_location + "\"") +
                    " keeps their traces only (it was learned with keep-scatter=false)");
      ranking = rank_subsets_by_determinant(model_, o_.select_count);
      if (ranking.size() > o_.choice_top) ranking.resize(o_.choice_top);
    } else {
      ranking = choose_behaviours(sc, o_.select_count, o_.choice_top);
    }
    const SubsetScore& best = ranking.front();
    SynthChoice c;
    c.criterion = o_.criterion;
    c.determinant = best.determinant;
    c.count = o_.select_count;
    c.classes = sc.classes();
    c.chosen = subset_name(sc, best.mask);
    c.members = best.members();
    for (std::size_t i : c.members) c.labels.push_back(sc.labels[i]);
    c.relative_trace = best.relative_trace;
    c.between_trace = best.between_trace;
    c.total_trace = best.total_trace;
    for (const SubsetScore& r : ranking) {
      c.top.push_back(subset_name(sc, r.mask));
      c.top_relative_trace.push_back(r.relative_trace);
    }
    chosen = c.members;
    *choice = std::move(c);
  }
  return play(model_, configured_behaviours(model_, blends_, chosen, o_.anchor), playback());
}

std::optional<SynthProblem> SynthSession::no_training() const {
  if (model_.classes() > 0) return std::nullopt;
  return SynthProblem{
      std::string("No training data: no sequence was learned (learn-from=") +
          to_string(o_.learn_from) + ": " +
          (o_.learn_from == LearnFrom::kClassification ? "none that the classifier learned"
                                                       : "no labelled sequence was seen") +
          ")",
      "model-location=\"" + o_.model_location + "\"" +
          (o_.model_location.empty() || loaded_
               ? ""
               : " did not exist at start: nothing was learned before this run")};
}

}  // namespace mimic
