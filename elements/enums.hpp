// The enums more than one element uses, registered once (elements/element.hpp, enum_type).
#pragma once

#include <gst/gst.h>

namespace mimic::gst {

// The marker metadata a video buffer is read for (seqbuffer, markerenc).
enum class MetaSource { tracked, truth };
GType meta_source_type();  // "GstMimicMetaSource": tracked | truth
// The meta's name (elements/streams.hpp): kMarkersMeta or kTruthMeta.
const char* meta_name(MetaSource source);
const char* to_string(MetaSource source);  // the nick

GType sample_space_type();  // "GstMimicSampleSpace" of core/sample_space.hpp: spatial |
                            // spatiotemporal

}  // namespace mimic::gst
