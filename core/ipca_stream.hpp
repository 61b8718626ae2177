// ipca's stream policy without GStreamer: which model a run starts from (loaded, or new from the
// properties) and what refuses to start; the model file's writer lock and checkpoints (a pair led
// by the model when lda-synth's state follows it: base/checkpoint.hpp); whether a stream's
// sequences fit the model (frames, markers, preparation); the paper's off-line start from
// labelled recordings once the stream says how its sequences are prepared; what each sequence
// does in each mode (train: learn a labelled one, classify an unlabelled one; classify;
// self-train: classify, learn through the gate); new training's freeze before anything but
// training; what was learned per class; when the model is saved (every save-interval learned
// sequences, and at the end). The element reads buffers, files and properties, calls these, and
// attaches, posts and announces what they return.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "base/checkpoint.hpp"
#include "core/ipca.hpp"
#include "core/marker_csv.hpp"
#include "core/markers.hpp"
#include "core/preparation.hpp"
#include "core/segment.hpp"

namespace mimic {

enum class IpcaMode { train, classify, self_train };
const char* to_string(IpcaMode mode);  // train, classify, self-train

// A message and its detail (an element error's two parts; detail may be empty).
struct IpcaProblem {
  enum class Kind {
    no_model,      // classify/self-train without a model (or initial-location)
    no_folder,     // the model's folder is missing, so it could not be saved
    locked,        // another writer holds the model file
    unreadable,    // the model does not load
    bad_settings,  // the properties make no model, or refuse the off-line start
    stream,        // the stream does not fit the model
  } kind;
  std::string message, detail;
};

// What a run starts from (the element's properties at start).
struct IpcaStart {
  IpcaMode mode = IpcaMode::train;
  std::string model_location;  // "" for none
  Config config;               // a new model's
  unsigned save_interval = 0;
  std::string initial_location;  // the off-line start's recordings ("" for none)
  std::string follower;          // the file saved as the same checkpoints ("" for none)
};

// classify and self-train start from a learned model (or from initial-location): without one the
// run is refused before it starts. The refusal, else nullopt: the property it concerns ("mode"
// when model-location is unset, else "model-location") and why, in words that follow a name of
// that property: the element says `ipca model-location "PATH": ` + reason (IpcaStream::open),
// `mimic run` names the property's place in the pipeline file (pipelines/spec/preflight.cpp), so
// both refuse in one text. `present`: the model file is there; `shown`: how the caller quotes the
// path inside the reason ("" to leave it out, having named it before).
struct IpcaRefusal {
  const char* property;
  std::string reason;
};
std::optional<IpcaRefusal> refuse_without_model(const IpcaStart& start, bool present,
                                                const std::string& shown = "");
// The same for the run's other refusals that `mimic run` can see before start, with `shown` as
// above. A model file that does not load (damaged, not a model, unreadable; `why`: the reader's
// words, IncrementalPca::load's), concerning model-location:
IpcaRefusal refuse_unreadable_model(const std::string& why, const std::string& shown = "");
// initial-location (the off-line start begins a model) against a model that has learned
// `learned` sequences, concerning initial-location; nullopt when it may start:
std::optional<IpcaRefusal> refuse_initial_location(const IpcaStart& start, std::uint64_t learned,
                                                   const std::string& shown = "");
// Sequences of `frames` frames into a model trained with `model_frames` (0: none yet): why not,
// in words that follow who makes them (the element: "Input ", mimic run: "'seqbuffer0' cuts "),
// ending with the fix; nullopt when they fit.
std::optional<std::string> frames_mismatch(std::size_t frames, std::size_t model_frames,
                                           const std::string& shown = "");

// `location` absolute and normalised (as given when that fails): how the model names itself to
// its follower.
std::string leader_path(const std::string& location);

class IpcaStream {
 public:
  // The run's model. `exists(path)` says whether the model file is there (the caller asks the
  // file system, so that its own error names the property). nullopt with `problem` set when the
  // run must not start: classify and self-train need a model (or initial-location); train and
  // self-train write one, so its folder must exist and no other writer may hold it (the lock is
  // kept until this is dropped); a model that does not load; bad settings; initial-location with
  // a model that has learned. With a follower, a checkpoint of the model the follower never
  // reached is taken back before loading (rewind_leader), said in `warning`.
  static std::optional<IpcaStream> open(const IpcaStart& start,
                                        const std::function<bool(const std::string&)>& exists,
                                        IpcaProblem* problem, std::string* warning);

  IncrementalPca& model() { return model_; }
  const IncrementalPca& model() const { return model_; }
  bool loaded() const { return loaded_; }
  const std::string& location() const { return location_; }
  IpcaMode mode() const { return mode_; }  // at start (the summary's)
  const std::string& initial_location() const { return initial_location_; }

  // The off-line start's labelled recordings (initial-location, read by the caller at start) and
  // their labels (initial-ranges-location; empty: the recordings' own), learned by
  // set_preparation.
  void set_initial(std::vector<MarkerFile> recordings, std::vector<LabelRange> ranges);

  // The stream's sequences: `layout`, `frames` each. What does not fit the model, else nullopt:
  // a model that learned nothing takes the stream's layout.
  std::optional<IpcaProblem> check_stream(const Layout& layout, int frames);
  // After check_stream: how they are prepared (nullopt: not said). A model without a preparation
  // records the stream's; one with another refuses it, naming the differences. Then the off-line
  // start, when there is one: the recordings cut at their labels and prepared as the stream's
  // sequences (not said: `frames` frames, not normalised), learned by one batch PCA. Throws
  // mimic::Error from the model.
  std::optional<IpcaProblem> set_preparation(const std::optional<PrepareConfig>& preparation);
  // Both.
  std::optional<IpcaProblem> set_stream(const Layout& layout, int frames,
                                        const std::optional<PrepareConfig>& preparation);

  // The off-line start set_preparation made (taken once; nullopt when none).
  struct OfflineStart {
    std::size_t sequences = 0, refused = 0;
    std::map<std::string, std::uint64_t> per_class;
  };
  std::optional<OfflineStart> take_offline_start();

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

  // Saves the model as its next checkpoint (naming the follower) when this run writes it and
  // something was learned since the load or the last save; nullopt when nothing was to be saved.
  // Throws mimic::Error.
  std::optional<CheckpointId> save();
  // With a follower: the checkpoint saved last that it has not been told of (taken once), to
  // announce after the sequences it holds. leader() is the model's path as the follower knows it.
  std::optional<CheckpointId> take_unannounced();
  const std::string& leader() const { return leader_; }

  const std::map<std::string, std::uint64_t>& learned_per_class() const { return per_class_; }

 private:
  IpcaStream(IncrementalPca model, const IpcaStart& start);

  IncrementalPca model_;
  bool loaded_ = false;
  IpcaMode mode_;
  std::string location_;
  unsigned save_interval_;
  std::uint64_t since_save_ = 0;
  bool changed_ = false;
  std::map<std::string, std::uint64_t> per_class_;
  std::optional<CheckpointFile> file_;  // when this run writes the model
  std::string leader_, follower_;
  std::optional<CheckpointId> unannounced_;
  std::optional<Layout> layout_;
  int frames_ = 0;
  std::string initial_location_;
  std::vector<MarkerFile> initial_;
  std::vector<LabelRange> initial_ranges_;
  std::optional<OfflineStart> offline_;
};

}  // namespace mimic
