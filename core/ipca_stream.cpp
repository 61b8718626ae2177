#include "core/ipca_stream.hpp"

#include <filesystem>
#include <system_error>
#include <utility>

#include "core/error.hpp"

namespace mimic {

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

IpcaStream::IpcaStream(IncrementalPca model, bool loaded, IpcaMode mode, std::string location,
                       unsigned save_interval)
    : model_(std::move(model)),
      loaded_(loaded),
      mode_(mode),
      location_(std::move(location)),
      save_interval_(save_interval) {}

std::optional<IpcaStream> IpcaStream::open(IpcaMode mode, const std::string& location, bool exists,
                                           const Config& config, unsigned save_interval,
                                           IpcaProblem* problem) {
  using K = IpcaProblem::Kind;
  // Fail before the first sequence, not after the stream (`mimic run` checks the same before
  // start: pipelines/spec/preflight.cpp).
  if (!exists && mode != IpcaMode::train) {
    const std::string m = to_string(mode);
    *problem = {K::no_model,
                location.empty()
                    ? "ipca mode=" + m +
                          " needs a model: set model-location to a model learned with mode=train"
                    : "ipca model-location \"" + location +
                          "\": the model does not exist; mode=" + m +
                          " starts from a learned model (train one with mode=train, or fix the "
                          "path)",
                ""};
    return std::nullopt;
  }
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
  }
  if (exists) {
    try {
      return IpcaStream(IncrementalPca::load(location), true, mode, location, save_interval);
    } catch (const std::exception& e) {
      *problem = {K::unreadable, "Could not load the model \"" + location + "\".", e.what()};
      return std::nullopt;
    }
  }
  try {
    return IpcaStream(IncrementalPca(config), false, mode, location, save_interval);
  } catch (const std::exception& e) {
    *problem = {K::bad_settings, std::string("Invalid ipca settings: ") + e.what(), ""};
    return std::nullopt;
  }
}

std::optional<IpcaProblem> IpcaStream::set_stream(const Layout& layout, int frames,
                                                  const std::optional<PrepareConfig>& prep) {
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
    if (same_layout && std::size_t(frames) != model_.frames())
      return IpcaProblem{K::stream,
                         "Input sequences of frames=" + std::to_string(frames) + ", but " + src +
                             " was trained with frames=" + std::to_string(model_.frames()) +
                             ": set seqbuffer frames=" + std::to_string(model_.frames()) + ".",
                         input};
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
  // The preparation seqbuffer made the sequences with: recorded in a model that has none, and a
  // model that has one refuses a stream prepared otherwise, saying which property fixes it.
  if (prep && model_.preparation() && !same_preparation(*model_.preparation(), *prep)) {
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
  return std::nullopt;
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

bool IpcaStream::save() {
  if (location_.empty() || !changed_) return false;
  model_.save(location_);
  since_save_ = 0;
  changed_ = false;
  return true;
}

}  // namespace mimic
