// What arrives from other elements (elements/streams.cpp): caps, buffer payloads and the custom
// metas. Input: caps string '\0' meta structure string '\0' payload bytes.
#include <gst/gst.h>

#include "elements/streams.hpp"
#include "fuzz.hpp"

namespace {
// How deep GStreamer's value parser may recurse on the caps and meta texts: lists `{}`, arrays
// `<>` and ranges `[]` nested deeper are not parsed. The parser loses the values of a field it
// cannot finish (lsan_suppressions.txt), and nested deeper its stack no longer reaches
// gst_caps_from_string / gst_structure_from_string within LeakSanitizer's 128 frames
// (tests/fuzz/run.sh), so the suppression would miss it. mimic's readers (elements/streams.cpp)
// never look inside a list, array or range: a nested value is only a field of the wrong type.
constexpr int kMaxNesting = 16;
bool nests_deeper_than(std::string_view text, int limit) {
  int depth = 0;
  for (char c : text) {
    if (c == '{' || c == '<' || c == '[') {
      if (++depth > limit) return true;
    } else if ((c == '}' || c == '>' || c == ']') && depth > 0) {
      --depth;
    }
  }
  return false;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mimic;
  static const bool ready = [] {
    gst_init(nullptr, nullptr);
    gst::register_metas();
    return true;
  }();
  (void)ready;
  std::string_view in = fuzz::bytes(data, size);
  const std::string caps_text(fuzz::take_field(in));
  const std::string meta_text(fuzz::take_field(in));
  const std::string_view payload = in;
  if (nests_deeper_than(caps_text, kMaxNesting) || nests_deeper_than(meta_text, kMaxNesting))
    return 0;

  // An empty payload is an empty buffer (gst_buffer_new_memdup wants at least one byte): no
  // memory, so it maps to a null pointer of size 0.
  auto payload_buffer = [&] {
    return payload.empty() ? gst_buffer_new()
                           : gst_buffer_new_memdup(payload.data(), payload.size());
  };
  GstCaps* caps = gst_caps_from_string(caps_text.c_str());
  std::optional<Layout> layout;
  std::string why;
  if (caps) {
    layout = gst::layout_from_caps(caps, &why);
    int frames = 0;
    if (gst_caps_get_size(caps) > 0)
      gst_structure_get_int(gst_caps_get_structure(caps, 0), "frames", &frames);
    if (layout && frames > 0 && layout->rows() * std::size_t(frames) <= (1u << 20)) {
      GstBuffer* b = payload_buffer();
      Sequence seq;
      fuzz::accepts([&] { gst::buffer_to_sequence(b, *layout, frames, seq); });
      gst_buffer_unref(b);
    }
    gst_caps_unref(caps);
  }
  GstBuffer* buf = payload_buffer();
  GST_BUFFER_PTS(buf) = 40 * GST_MSECOND;
  if (layout) {
    Frame f;
    fuzz::accepts([&] { gst::buffer_to_frame(buf, *layout, f); });
  }
  if (GstStructure* s = gst_structure_from_string(meta_text.c_str(), nullptr)) {
    for (const char* name :
         {gst::kMarkersMeta, gst::kLabelMeta, gst::kClassificationMeta, gst::kTruthMeta}) {
      GstCustomMeta* meta = gst_buffer_add_custom_meta(buf, name);
      GstStructure* ms = gst_custom_meta_get_structure(meta);
      gst_structure_foreach(
          s,
          [](GQuark field, const GValue* v, gpointer target) -> gboolean {
            gst_structure_id_set_value(static_cast<GstStructure*>(target), field, v);
            return TRUE;
          },
          ms);
      if (!gst_structure_has_field(ms, "data")) {
        GBytes* bytes = g_bytes_new(payload.data(), payload.size());
        gst_structure_set(ms, "data", G_TYPE_BYTES, bytes, nullptr);
        g_bytes_unref(bytes);
      }
    }
    gst_structure_free(s);
    Layout l;
    Frame f;
    int w = 0, h = 0;
    fuzz::accepts([&] { gst::get_markers_meta(buf, gst::kMarkersMeta, l, f, &w, &h); });
    fuzz::accepts([&] { gst::get_label_meta(buf); });
    fuzz::accepts([&] { gst::get_classification_meta(buf); });
  }
  gst_buffer_unref(buf);
  return 0;
}
