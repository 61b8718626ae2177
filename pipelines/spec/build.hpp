// Spec -> GstPipeline: creates every element with its properties, links them, and reports every
// problem (unknown element or property with the closest valid name, wrong type, out of range,
// caps that cannot link, unlinked pads) to Diagnostics, at the place in the file.
#pragma once

#include <gst/gst.h>

#include <map>
#include <string>

#include "pipelines/spec/spec.hpp"

namespace mimic::pipelines {

// GStreamer initialised once; `plugin_dir` (the build's plugin folder) is scanned when the mimic
// plugin is not already known to the registry (GST_PLUGIN_PATH takes precedence).
void init_gstreamer(const std::string& plugin_dir = {});

struct BuildInfo {
  std::size_t elements = 0;
  std::size_t links = 0;
  std::size_t dynamic_links = 0;         // completed when the pad appears (decodebin, demuxers)
  std::map<std::string, Pos> positions;  // element name -> its item in the file
};

// Builds the pipeline in the NULL state. Returns nullptr when any problem was found (all of them
// are in `diag`); otherwise a pipeline the caller owns (gst_object_unref).
GstElement* build_pipeline(const Spec& spec, Diagnostics& diag, BuildInfo* info = nullptr);

// Converts `text` to the type of `pspec` (the conversion a YAML property goes through). On failure
// returns false with the reason in `why` (e.g. "expects an integer, not 'ten'").
bool convert_value(GParamSpec* pspec, const std::vector<std::string>& items, bool is_list,
                   GValue* out, std::string& why);

// Whether a string property holds a file path that is resolved relative to the pipeline file.
// mimic's elements mark their path properties (elements/path_mark.hpp), and only those count;
// for other elements (filesrc, filesink, ...) the name decides, as below.
bool is_path_property(GParamSpec* pspec);
// The guess for elements that do not mark their paths: location, model, profile, layout,
// filename, file, path, or a name ending in -location, -file, -path, -dir, -filename.
bool is_path_property(const std::string& name);

}  // namespace mimic::pipelines
