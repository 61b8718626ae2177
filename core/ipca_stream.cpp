#include "core/ipca_stream.hpp"

#include <filesystem>
#include <system_error>
#include <utility>

#include "base/error.hpp"
#include "core/initial_set.hpp"

namespace mimic {

namespace {
constexpr char kModelMagic[] = "MIMICPCA";
constexpr char kFollowerMagic[] = "MIMICLDA";

std::string the_model(const std::string& shown) {
  return shown.empty() ? "the model" : "the model " + shown;
}
}  // namespace

const char* to_string(IpcaMode mode) {
  switch (mode) {
    case IpcaMode::classify:
      return "classify";
    case IpcaMode::self_train:
      return "self-train";
    case IpcaMode::train:
      break;
  }
  return "train";
}

std::optional<IpcaRefusal> refuse_without_model(const IpcaStart& start, bool present,
                                                const std::string& shown) {
  if (present || start.mode == IpcaMode::train || !start.initial_location.empty())
    return std::nullopt;
  const std::string m = to_string(start.mode);
  if (start.model_location.empty())
    return IpcaRefusal{"mode", "mode=" + m +
                                   " needs a model: set model-location to a model learned with "
                                   "mode=train (or initial-location to labelled recordings)"};
  return IpcaRefusal{"model-location",
                     the_model(shown) + " does not exist; mode=" + m +
                         " starts from a learned model (train one with mode=train, or fix the "
                         "path)"};
}

IpcaRefusal refuse_unreadable_model(const std::string& why, const std::string& shown) {
  return {"model-location", the_model(shown) + " cannot be loaded: " + why};
}

std::optional<IpcaRefusal> refuse_initial_location(const IpcaStart& start, std::uint64_t learned,
                                                   const std::string& shown) {
  if (start.initial_location.empty() || learned == 0) return std::nullopt;
  return IpcaRefusal{"initial-location",
                     the_model(shown) + " has already learned " + std::to_string(learned) +
                         (learned == 1 ? " sequence" : " sequences") +
                         "; the off-line start begins a new model (unset initial-location, or "
                         "name a new model-location)"};
}

std::optional<std::string> frames_mismatch(std::size_t frames, std::size_t model_frames,
                                           const std::string& shown) {
  if (model_frames == 0 || frames == model_frames) return std::nullopt;
  const std::string want = std::to_string(model_frames);
  return "sequences of frames=" + std::to_string(frames) + ", but " + the_model(shown) +
         " was trained with frames=" + want + ": set seqbuffer frames=" + want;
}

std::string leader_path(const std::string& location) {
  std::error_code ec;
  const auto abs = std::filesystem::absolute(location, ec).lexically_normal();
  return ec ? location : abs.string();
}

IpcaStream::IpcaStream(IncrementalPca model, const IpcaStart& start)
    : model_(std::move(model)),
      mode_(start.mode),
      location_(start.model_location),
      save_interval_(start.save_interval),
      initial_location_(start.initial_location) {}

std::optional<IpcaStream> IpcaStream::open(const IpcaStart& start,
                                           const std::function<bool(const std::string&)>& exists,
                                           IpcaProblem* problem, std::string* warning) {
  using K = IpcaProblem::Kind;
  const IpcaMode mode = start.mode;
  const std::string& location = start.model_location;
  bool present = !location.empty() && exists(location);
  // Fail before the first sequence, not after the stream (`mimic run` checks the same before
  // start: pipelines/spec/preflight.cpp).
  if (const auto refused = refuse_without_model(start, present)) {
    const std::string named =
        location.empty() ? "ipca " : "ipca model-location \"" + location + "\": ";
    *problem = {K::no_model, named + refused->reason, ""};
    return std::nullopt;
  }
  std::optional<CheckpointFile> file;
  std::string leader, follower;
  if (!location.empty() && mode != IpcaMode::classify) {
    // The model is written at the end: its folder must be there now.
    std::filesystem::path folder = std::filesystem::path(location).parent_path();
    if (folder.empty()) folder = ".";
    std::error_code ec;
    if (!std::filesystem::is_directory(folder, ec)) {
      *problem = {K::no_folder,
                  "ipca model-location \"" + location + "\": the folder \"" + folder.string() +
                      "\" does not exist, so the model could not be saved at the end (create it, "
                      "or fix the path)",
                  ""};
      return std::nullopt;
    }
    // Held from start to stop: a second writer is refused at once.
    try {
      file.emplace(location, kModelMagic, "ipca");
    } catch (const Error& e) {
      *problem = {K::locked, "ipca model-location \"" + location + "\": " + e.what(), ""};
      return std::nullopt;
    }
    leader = leader_path(location);
    follower = start.follower;
    if (present && !follower.empty()) {
      // A checkpoint the follower never reached (the run before stopped between the two saves)
      // is taken back before loading.
      const std::string said =
          rewind_leader(file->lock(), kModelMagic, follower, kFollowerMagic, kModelFileKind,
                        [&](std::string_view bytes) {
                          try {
                            return partner_in(bytes, kModelMagic, location) == follower;
                          } catch (const Error&) {
                            return false;
                          }
                        });
      if (!said.empty()) {
        if (warning) *warning = said;
        present = exists(location);
      }
    }
  }
  std::optional<IpcaStream> s;
  if (present) {
    try {
      const std::string bytes = read_file(location, kModelFileKind);
      s.emplace(IpcaStream(IncrementalPca::deserialise(bytes, location), start));
      if (file)
        if (auto id = IncrementalPca::checkpoint_of(bytes)) file->continue_from(*id);
      s->loaded_ = true;
    } catch (const std::exception& e) {
      *problem = {
          K::unreadable,
          "ipca model-location \"" + location + "\": " + refuse_unreadable_model(e.what()).reason,
          ""};
      return std::nullopt;
    }
  } else {
    try {
      s.emplace(IpcaStream(IncrementalPca(start.config), start));
    } catch (const std::exception& e) {
      *problem = {K::bad_settings, std::string("Invalid ipca settings: ") + e.what(), ""};
      return std::nullopt;
    }
  }
  // The off-line start is the beginning of a model: a model that has learned is refused, before
  // any frame.
  if (const auto refused =
          refuse_initial_location(start, s->model_.updates(), "\"" + location + "\"")) {
    *problem = {K::bad_settings,
                "ipca initial-location \"" + start.initial_location + "\": " + refused->reason, ""};
    return std::nullopt;
  }
  s->file_ = std::move(file);
  s->leader_ = std::move(leader);
  s->follower_ = std::move(follower);
  return s;
}

void IpcaStream::set_initial(std::vector<MarkerFile> recordings, std::vector<LabelRange> ranges) {
  initial_ = std::move(recordings);
  initial_ranges_ = std::move(ranges);
}

std::optional<IpcaProblem> IpcaStream::check_stream(const Layout& layout, int frames) {
  using K = IpcaProblem::Kind;
  const std::string src = loaded_ ? "the model \"" + location_ + "\"" : "the model";
  const std::string input = "input: markers=" + layout.names_string() +
                            " dims=" + std::to_string(layout.dims()) +
                            " frames=" + std::to_string(frames);
  if (model_.frames() > 0) {
    const Layout& ml = model_.layout();
    const bool known = ml.size() > 0;
    const bool same_layout =
        !known || (ml.names_string() == layout.names_string() && ml.dims() == layout.dims());
    // The one a property fixes says which ("mimic run" says it before start, with the place of
    // the property in the file).
    if (same_layout)
      if (const auto why = frames_mismatch(std::size_t(frames), model_.frames(),
                                           loaded_ ? "\"" + location_ + "\"" : ""))
        return IpcaProblem{K::stream, "Input " + *why + ".", input};
    if (!same_layout) {
      const std::string names = known ? ml.names_string() : "?";
      const std::string dims = std::to_string(known ? ml.dims() : 0);
      return IpcaProblem{K::stream,
                         "Input sequences do not match " + src +
                             ": other markers (the model's: " + names + ", " + dims + " D).",
                         input + "; model: markers=" + names + " dims=" + dims +
                             " frames=" + std::to_string(model_.frames())};
    }
  } else {  // nothing learned yet: this stream's layout is the model's
    try {
      model_.set_layout(layout);
    } catch (const std::exception& e) {
      return IpcaProblem{K::stream, "Input sequences do not match the model.", e.what()};
    }
  }
  layout_ = layout;
  frames_ = frames;
  return std::nullopt;
}

std::optional<IpcaProblem> IpcaStream::set_preparation(const std::optional<PrepareConfig>& prep) {
  using K = IpcaProblem::Kind;
  // The preparation seqbuffer made the sequences with: recorded in a model that has none (the
  // mirrored matches of warped-neighbour need its root), and a model that has one refuses a
  // stream prepared otherwise, saying which seqbuffer property fixes it.
  if (prep && model_.preparation() && !same_preparation(*model_.preparation(), *prep)) {
    const std::string src = loaded_ ? "the model \"" + location_ + "\"" : "the model";
    std::string differs;
    for (const std::string& d : preparation_differences(*model_.preparation(), *prep))
      differs += (differs.empty() ? "" : "; ") + d;
    return IpcaProblem{
        K::stream,
        "Input sequences are prepared otherwise than " + src + " was trained with: " + differs +
            ".",
        "stream: " + describe(*prep) + "; model: " + describe(*model_.preparation())};
  }
  if (prep && !model_.preparation()) model_.set_preparation(*prep);
  if (initial_.empty() || !layout_) return std::nullopt;
  // The paper's off-line start (section 4.1): the initial recordings, cut at their labels and
  // prepared as this stream's sequences are, learned by one batch PCA before the first sequence.
  PrepareConfig p;
  if (prep) {
    p = *prep;
  } else {
    p = default_preparation(*layout_);
    p.normalise = {};
  }
  p.frames = std::size_t(frames_);
  InitialSet set;
  try {
    set = initial_set(initial_, *layout_, p, initial_ranges_);
    model_.start_offline(set.sequences);
  } catch (const std::exception& e) {
    return IpcaProblem{K::bad_settings,
                       "ipca initial-location \"" + initial_location_ + "\": " + e.what(), ""};
  }
  OfflineStart o;
  o.sequences = set.sequences.size();
  o.refused = set.dropped;
  for (const Sequence& q : set.sequences) ++o.per_class[q.label];
  offline_ = std::move(o);
  initial_.clear();
  initial_.shrink_to_fit();
  changed_ = mode_ != IpcaMode::classify;  // classify only reads: nothing is written
  return std::nullopt;
}

std::optional<IpcaProblem> IpcaStream::set_stream(const Layout& layout, int frames,
                                                  const std::optional<PrepareConfig>& prep) {
  if (auto p = check_stream(layout, frames)) return p;
  return set_preparation(prep);
}

std::optional<IpcaStream::OfflineStart> IpcaStream::take_offline_start() {
  return std::exchange(offline_, std::nullopt);
}

IpcaStream::Outcome IpcaStream::take(Sequence seq, IpcaMode mode, const Gate& gate) {
  Outcome o;
  IncrementalPca& m = model_;
  if (mode != IpcaMode::train && m.config().method == Method::new_training && !m.frozen() &&
      m.updates() > 0)
    m.freeze();
  const std::string label = seq.label;
  if (mode == IpcaMode::train) {
    if (!label.empty()) {
      m.update(seq);
      o.learned = true;
      o.learned_as = label;
    } else if (!m.classes().empty()) {
      o.classification = m.classify(seq);
    }
  } else {
    seq.label.clear();  // the true label is never learned from, nor shown to the classifier
    if (mode == IpcaMode::classify || m.updates() == 0) {
      o.classification = m.classify(seq);
    } else {
      SelfTrainResult r = m.self_train(seq, gate);
      o.classification = std::move(r.classification);
      o.learned = r.accepted;
      if (o.learned) o.learned_as = o.classification->label;
    }
  }
  if (o.learned) {
    changed_ = true;
    ++per_class_[o.learned_as];
    o.save_now = save_interval_ > 0 && ++since_save_ >= save_interval_;
  }
  return o;
}

std::optional<CheckpointId> IpcaStream::save() {
  if (!file_ || !changed_) return std::nullopt;
  const CheckpointId id = file_->next();
  std::string bytes = model_.serialise(id);
  if (!follower_.empty()) bytes = with_pair_record(bytes, kModelMagic, follower_);
  file_->save(bytes, id);
  since_save_ = 0;
  changed_ = false;
  if (!follower_.empty()) unannounced_ = id;
  return id;
}

std::optional<CheckpointId> IpcaStream::take_unannounced() {
  return std::exchange(unannounced_, std::nullopt);
}

}  // namespace mimic
