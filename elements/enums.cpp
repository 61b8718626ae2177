#include "elements/enums.hpp"

#include "core/sample_space.hpp"
#include "elements/element.hpp"
#include "elements/streams.hpp"

namespace mimic::gst {

GType meta_source_type() {
  static const GType t = enum_type<MetaSource>(
      "GstMimicMetaSource",
      {{MetaSource::tracked, "tracked", "Markers found by markertrack (MimicMarkersMeta)"},
       {MetaSource::truth, "truth", "Ground truth from humanoidsrc (MimicTruthMeta)"}});
  return t;
}

const char* meta_name(MetaSource source) {
  return source == MetaSource::truth ? kTruthMeta : kMarkersMeta;
}

const char* to_string(MetaSource source) {
  return source == MetaSource::truth ? "truth" : "tracked";
}

GType sample_space_type() {
  static const GType t = enum_type<SampleSpace>(
      "GstMimicSampleSpace",
      {{SampleSpace::kSpatial, "spatial",
        "X_i as a (dims*l) x q matrix: its frames are the samples (the paper's form)"},
       {SampleSpace::kSpatiotemporal, "spatiotemporal",
        "vec(X_i), dims*l*q values: a whole sequence is one sample"}});
  return t;
}

}  // namespace mimic::gst
