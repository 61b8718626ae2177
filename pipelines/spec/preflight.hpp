// Checks of a built pipeline against the files it will read and write, made before anything
// starts (docs/pipelines.md, "What is checked before start"), so that a run that cannot end well
// fails at once instead of after the whole stream:
//
//   - an output folder that does not exist (filesink, multifilesink, splitmuxsink location, ipca
//     model-location, lda-synth state-location, servosink log-location): created when only its
//     last level is missing (`out/` of a fresh clone), refused otherwise;
//   - ipca in mode classify or self-train without a model to start from;
//   - a model that cannot be read, or whose sequences differ from what the seqbuffer upstream of
//     ipca cuts ("the model was trained with frames=32: set seqbuffer frames=32");
//   - ipca's initial-location (the off-line start) against a model that has already learned;
//   (the ipca refusals in the element's own words: core/ipca_stream.hpp)
//   - and it says what a training run will add to ("adding to model.mimic: 42 sequences of 6
//     classes") or create.
#pragma once

#include <gst/gst.h>

#include <string>
#include <vector>

#include "pipelines/spec/spec.hpp"

namespace mimic::pipelines {

struct Preflight {
  // What the user should know (models added to or created), one line each, without the
  // "mimic: NAME: " prefix.
  std::vector<std::string> notes;
  // Missing output folders whose parent exists: safe to create (mimic run does, with
  // create_folders()); each with the property that writes there, for the message.
  struct Folder {
    std::string path, reason;
  };
  std::vector<Folder> folders;
};

// Problems go to `diag` at the place of the property in the file (or of the element). Nothing is
// created or changed.
Preflight preflight(const Spec& spec, GstElement* pipeline, Diagnostics& diag);

// Creates the folders (mimic run, once nothing else is wrong); returns the lines to print
// ("created the folder 'out' for property 'location' of 'filesink0'"). Throws mimic::Error when
// one cannot be created.
std::vector<std::string> create_folders(const Preflight& p, const std::string& cwd);

// `path` as shown in messages: relative to `cwd` when it is below it, else as it is.
std::string display_path(const std::string& path, const std::string& cwd);

}  // namespace mimic::pipelines
