#include "elements/enums.hpp"

#include "core/sample_space.hpp"
#include "elements/element.hpp"
#include "elements/streams.hpp"

namespace mimic::gst {

constexpr EnumValue<MetaSource> meta_source_values[] = {
    {MetaSource::tracked, "tracked", "Markers found by markertrack (MimicMarkersMeta)"},
    {MetaSource::truth, "truth", "Ground truth from humanoidsrc (MimicTruthMeta)"}};

GType meta_source_type() { return enum_type("GstMimicMetaSource", meta_source_values); }

const char* meta_name(MetaSource source) {
  return source == MetaSource::truth ? kTruthMeta : kMarkersMeta;
}

const char* to_string(MetaSource source) {
  return source == MetaSource::truth ? "truth" : "tracked";
}

constexpr EnumValue<SampleSpace> sample_space_values[] = {
    {SampleSpace::kSpatial, "spatial",
     "X_i as a (dims*l) x q matrix: its frames are the samples (the paper's form)"},
    {SampleSpace::kSpatiotemporal, "spatiotemporal",
     "vec(X_i), dims*l*q values: a whole sequence is one sample"}};

GType sample_space_type() { return enum_type("GstMimicSampleSpace", sample_space_values); }

}  // namespace mimic::gst
