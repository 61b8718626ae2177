// ipca's declared properties (docs/elements.md, "ipca"): the Settings they are the fields of, their
// GEnum types, the table gst-inspect-1.0 shows (elements/element.hpp, Properties), and the model
// configuration they make. elements/ipca.cpp is the element that reads them.
#pragma once

#include <gst/gst.h>

#include <string>

#include "core/defaults.hpp"
#include "core/ipca.hpp"
#include "core/ipca_stream.hpp"
#include "elements/element.hpp"

namespace mimic::gst::ipca {

enum class ThresholdForm { relative, absolute };

// The defaults of recognition (core/defaults.hpp), the ones `mimic eval` and `mimic reproduce` use:
// the properties' defaults, and the model's configuration beyond its properties.
inline const Config& defaults() {
  static const Config c = default_model_config();
  return c;
}
inline const Gate& gate_defaults() {
  static const Gate g = mimic::default_gate();
  return g;
}

// Properties (the object lock); the counters at the end are written by the streaming thread.
struct Settings {
  SampleSpace space = defaults().space;
  Method method = defaults().method;
  guint k = guint(defaults().k);
  bool k_set = false;  // k set explicitly: refused above the frame dimension, not made min(k, d)
  guint k_max = guint(defaults().k_max);
  Criterion criterion = defaults().criterion;
  double sample_threshold = defaults().sample_threshold.value;
  double total_threshold = defaults().total_threshold.value;
  ThresholdForm form =
      defaults().sample_threshold.relative ? ThresholdForm::relative : ThresholdForm::absolute;
  IpcaMode mode = IpcaMode::train;
  std::string model_location;
  std::string initial_location;  // the off-line start's labelled recordings
  std::string initial_ranges;    // their labels, when the frames carry none
  guint save_interval = 0;
  ClassifyBy classify_by = defaults().classify_by;
  guint store_per_class = guint(defaults().store_per_class);
  double warp_window = defaults().warp.window;
  double warp_velocity = defaults().warp.velocity;
  double warp_displacement = defaults().warp.displacement;
  guint warp_shortlist_rows = guint(defaults().warp.shortlist_rows);
  guint warp_shortlist_classes = guint(defaults().warp.shortlist_classes);
  double mirror = defaults().warp.mirror;
  double unknown = defaults().unknown.value;
  double unknown_distance = defaults().unknown_distance.value;
  double gate_min_margin = gate_defaults().min_margin;
  double gate_min_relative_margin = gate_defaults().min_relative_margin;
  double gate_max_distance = gate_defaults().max_distance;
  double forgetting = defaults().forgetting;
  OnlineUpdate online_update = defaults().online_update;
  TotalForm total_form = defaults().total_form;
  bool post_messages = true;
  guint64 sequences = 0, classified = 0, learned = 0;  // since the last start
  gint current_k = 0;
  // lda-synth's state file, when one downstream follows the model's checkpoints (its query
  // before this element starts); taken by the next start.
  std::string follower;
};

// The table: installed by class_init, read by gst-inspect-1.0 and pipelines/spec.
const Properties<Settings>& properties();

// The model's configuration: core/defaults' with the properties in it.
Config make_config(const Settings& s);

}  // namespace mimic::gst::ipca
