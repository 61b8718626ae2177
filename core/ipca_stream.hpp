// ipca's stream policy without GStreamer: which model a run starts from (loaded, or new from the
// properties) and what refuses to start; whether a stream's sequences fit the model (frames,
// markers, preparation); what each sequence does in each mode (train: learn a labelled one,
// classify an unlabelled one; classify; self-train: classify, learn through the gate); new
// training's freeze before anything but training; what was learned per class; when the model is
// saved (every save-interval learned sequences, and at the end). The element reads buffers and
// properties, calls these, and attaches and posts what they return.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "core/ipca.hpp"
#include "core/markers.hpp"
#include "core/preparation.hpp"

namespace mimic {

enum class IpcaMode { train, classify, self_train };
const char* to_string(IpcaMode mode);  // train, classify, self-train

// A message and its detail (an element error's two parts).
struct IpcaProblem {
  enum class Kind { no_model, no_folder, unreadable, bad_settings, stream } kind;
  std::string message, detail;
};

class IpcaStream {
 public:
  // The run's model: model_location loaded when `exists` (the caller asks the file system, so
  // its own error names the property), else a new one of `config`. nullopt with `problem` set
  // when the run must not start: classify and self-train need a model; train and self-train
  // write one at the end, so its folder must exist; a model that does not load; bad settings.
  static std::optional<IpcaStream> open(IpcaMode mode, const std::string& model_location,
                                        bool exists, const Config& config, unsigned save_interval,
                                        IpcaProblem* problem);

  IncrementalPca& model() { return model_; }
  const IncrementalPca& model() const { return model_; }
  bool loaded() const { return loaded_; }
  const std::string& location() const { return location_; }
  IpcaMode mode() const { return mode_; }  // at start (the summary's)

  // The stream's sequences: `layout`, `frames` each, prepared as `preparation` says (nullopt:
  // not said). What does not fit the model, else nullopt: a model that learned nothing takes the
  // stream's layout, and one without a preparation records the stream's.
  std::optional<IpcaProblem> set_stream(const Layout& layout, int frames,
                                        const std::optional<PrepareConfig>& preparation);

  // What one sequence did.
  struct Outcome {
    std::optional<Classification> classification;
    bool learned = false;
    std::string learned_as;  // the class it was learned as
    bool save_now = false;   // save-interval reached: save() before the next
  };
  // One sequence in `mode` (the property may change while running) with the self-training
  // `gate`. The true label is learned from only in train; new training's eigenspace is frozen
  // before the first sequence of another mode. Throws mimic::Error from the model.
  Outcome take(Sequence seq, IpcaMode mode, const Gate& gate);

  // Saves the model to model_location when there is one and something was learned since the
  // load or the last save; false when nothing was to be saved. Throws mimic::Error.
  bool save();

  const std::map<std::string, std::uint64_t>& learned_per_class() const { return per_class_; }

 private:
  IpcaStream(IncrementalPca model, bool loaded, IpcaMode mode, std::string location,
             unsigned save_interval);

  IncrementalPca model_;
  bool loaded_;
  IpcaMode mode_;
  std::string location_;
  unsigned save_interval_;
  std::uint64_t since_save_ = 0;
  bool changed_ = false;
  std::map<std::string, std::uint64_t> per_class_;
};

}  // namespace mimic
