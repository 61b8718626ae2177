// lda-synth's properties (elements/lda_synth.cpp): its Settings and their declared table, with
// the enums they use: everything gst-inspect-1.0 shows of it but the pads, the signal and the
// metadata.
#pragma once

#include <gst/gst.h>

#include "core/lda_synth_plan.hpp"
#include "elements/element.hpp"

namespace mimic::gst {

// Properties (the object lock): the stage's are core's SynthSettings; copied at start. The
// counters at the end are written by the streaming thread.
struct LdaSynthSettings : mimic::SynthSettings {
  Fraction framerate{30, 1};
  bool post_messages = false;
  guint64 learned = 0, ignored = 0, answered = 0, frames_pushed = 0;  // since the last start
};

const Properties<LdaSynthSettings>& lda_synth_properties();

}  // namespace mimic::gst
