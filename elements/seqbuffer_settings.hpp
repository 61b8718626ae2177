// seqbuffer's properties (elements/seqbuffer.cpp): its Settings and their declared table, with
// the enums they use: everything gst-inspect-1.0 shows of it but the pads and the metadata.
#pragma once

#include <gst/gst.h>

#include "core/segment_stream.hpp"
#include "elements/element.hpp"
#include "elements/enums.hpp"

namespace mimic::gst {

// Properties (the object lock): the segmentation's and the preparation's are core's
// SegmentSettings, with core/preparation.hpp's defaults (the ones `mimic eval` and `mimic
// reproduce` use). The counters are written by the streaming thread, under the object lock too.
struct SeqBufferSettings : mimic::SegmentSettings {
  MetaSource meta = MetaSource::tracked;
  bool post_messages = false;
  guint64 sequences = 0;  // since the last start
  guint64 dropped = 0;
};

const Properties<SeqBufferSettings>& seqbuffer_properties();

}  // namespace mimic::gst
