#include "elements/streams.hpp"

#include <gst/video/video.h>

#include <cmath>
#include <cstring>
#include <utility>
#include <vector>

#include "base/error.hpp"
#include "core/preparation.hpp"

namespace mimic::gst {

namespace {

// Coordinates follow the continuous convention (pixel i covers [i, i+1)), so scaling is x * W'/W.
gboolean transform_markers_meta(GstBuffer* dest, GstCustomMeta* meta, GQuark type, gpointer data) {
  // Only a copy or a scale is understood; any other transform (a flip, a crop) would leave the
  // coordinates wrong, so the meta is not carried over.
  if (!GST_META_TRANSFORM_IS_COPY(type) && type != gst_video_meta_transform_scale_get_quark())
    return FALSE;
  GstStructure* s = gst_custom_meta_get_structure(meta);
  GstCustomMeta* out = gst_buffer_add_custom_meta(dest, gst_structure_get_name(s));
  if (!out) return FALSE;
  GstStructure* o = gst_custom_meta_get_structure(out);
  gst_structure_remove_all_fields(o);
  // Copy every field.
  gst_structure_foreach(
      s,
      [](GQuark field, const GValue* value, gpointer user) -> gboolean {
        gst_structure_id_set_value(static_cast<GstStructure*>(user), field, value);
        return TRUE;
      },
      o);
  if (type == gst_video_meta_transform_scale_get_quark() && data) {
    auto* t = static_cast<GstVideoMetaTransform*>(data);
    int w = 0, h = 0, dims = 2;
    gst_structure_get_int(o, "width", &w);
    gst_structure_get_int(o, "height", &h);
    gst_structure_get_int(o, "dims", &dims);
    const int ow = GST_VIDEO_INFO_WIDTH(t->out_info), oh = GST_VIDEO_INFO_HEIGHT(t->out_info);
    const GValue* v = gst_structure_get_value(o, "data");
    if (w > 0 && h > 0 && v && G_VALUE_HOLDS(v, G_TYPE_BYTES)) {
      GBytes* bytes = static_cast<GBytes*>(g_value_get_boxed(v));
      gsize n = 0;
      const auto* in = static_cast<const double*>(g_bytes_get_data(bytes, &n));
      std::vector<double> vals(in, in + n / sizeof(double));
      const std::size_t stride = std::size_t(dims) + 1;
      for (std::size_t k = 0; k + stride <= vals.size(); k += stride) {
        vals[k] *= double(ow) / w;
        vals[k + 1] *= double(oh) / h;
      }
      GBytes* nb = g_bytes_new(vals.data(), vals.size() * sizeof(double));
      gst_structure_set(o, "data", G_TYPE_BYTES, nb, "width", G_TYPE_INT, ow, "height", G_TYPE_INT,
                        oh, nullptr);
      g_bytes_unref(nb);
    }
  }
  return TRUE;
}

// The meta's transform function, called by GStreamer (C): nothing may escape it; a meta that
// cannot be transformed is not carried over.
gboolean markers_meta_transform(GstBuffer* dest, GstCustomMeta* meta, GstBuffer* /*src*/,
                                GQuark type, gpointer data, gpointer /*user_data*/) {
  try {
    return transform_markers_meta(dest, meta, type, data);
  } catch (...) {
    return FALSE;
  }
}

std::vector<double> pack(const Layout& layout, const Frame& frame) {
  const std::size_t dims = std::size_t(layout.dims());
  std::vector<double> v;
  v.reserve(layout.size() * (dims + 1));
  for (std::size_t k = 0; k < layout.size(); ++k) {
    const Marker m = k < frame.markers.size() ? frame.markers[k] : Marker{};
    for (std::size_t d = 0; d < dims; ++d) v.push_back(m.visible ? m.p[d] : kNaN);
    v.push_back(m.visible ? m.confidence : 0.0);
  }
  return v;
}

bool unpack(const double* v, std::size_t n, const Layout& layout, Frame& frame) {
  const std::size_t dims = std::size_t(layout.dims());
  if (n != layout.size() * (dims + 1)) return false;
  frame.markers.assign(layout.size(), Marker{});
  for (std::size_t k = 0; k < layout.size(); ++k) {
    Marker& m = frame.markers[k];
    const double* p = v + k * (dims + 1);
    bool ok = true;
    for (std::size_t d = 0; d < dims; ++d) {
      m.p[d] = p[d];
      ok = ok && std::isfinite(p[d]);
    }
    m.visible = ok;
    m.confidence = ok ? p[dims] : 0.0;
    if (!ok) m.p = {kNaN, kNaN, kNaN};
  }
  return true;
}

}  // namespace

void register_metas() {
  static gsize once = 0;
  if (g_once_init_enter(&once)) {
    // Another copy of this code (the plugin module, when a test binary links mimic_gst too) may
    // have registered them already; registering twice is a GLib critical.
    const gchar* tags[] = {nullptr};
    // Marker coordinates depend on the frame size: tagged "video" and "size", videoscale (and
    // videoconvert) call the transform with the scale quark; an element that changes the
    // geometry in a way it cannot describe (videoflip, videocrop) drops them instead of passing
    // wrong coordinates on. The label is geometry-free and untagged: everything copies it.
    const gchar* size_tags[] = {GST_META_TAG_VIDEO_STR, GST_META_TAG_VIDEO_SIZE_STR, nullptr};
    if (!gst_meta_get_info(kMarkersMeta))
      gst_meta_register_custom(kMarkersMeta, size_tags, markers_meta_transform, nullptr, nullptr);
    if (!gst_meta_get_info(kTruthMeta))
      gst_meta_register_custom(kTruthMeta, size_tags, markers_meta_transform, nullptr, nullptr);
    if (!gst_meta_get_info(kLabelMeta))
      gst_meta_register_custom(kLabelMeta, tags, nullptr, nullptr, nullptr);
    if (!gst_meta_get_info(kClassificationMeta))
      gst_meta_register_custom(kClassificationMeta, tags, nullptr, nullptr, nullptr);
    if (!gst_meta_get_info(kNormaliseMeta))
      gst_meta_register_custom(kNormaliseMeta, tags, nullptr, nullptr, nullptr);
    g_once_init_leave(&once, 1);
  }
}

GstCaps* markers_caps(const Layout& layout, int fps_n, int fps_d) {
  return gst_caps_new_simple(kMarkersCapsName, "markers", G_TYPE_STRING,
                             layout.names_string().c_str(), "bones", G_TYPE_STRING,
                             layout.bones_string().c_str(), "dims", G_TYPE_INT, layout.dims(),
                             "framerate", GST_TYPE_FRACTION, fps_n, fps_d, nullptr);
}

GstCaps* sequence_caps(const Layout& layout, int frames) {
  return gst_caps_new_simple(kSequenceCapsName, "markers", G_TYPE_STRING,
                             layout.names_string().c_str(), "bones", G_TYPE_STRING,
                             layout.bones_string().c_str(), "dims", G_TYPE_INT, layout.dims(),
                             "frames", G_TYPE_INT, frames, nullptr);
}

namespace {
constexpr const char* kPreparationFields[] = {"normalise", "root-marker", "root-reference",
                                              "scale-markers"};
}  // namespace

GstCaps* sequence_caps(const Layout& layout, const PrepareConfig& preparation) {
  GstCaps* caps = sequence_caps(layout, int(preparation.frames));
  GstStructure* s = gst_caps_get_structure(caps, 0);
  for (const auto& [name, value] : seqbuffer_properties(preparation))
    for (const char* field : kPreparationFields)
      if (name == field && !value.empty())
        gst_structure_set(s, field, G_TYPE_STRING, value.c_str(), nullptr);
  return caps;
}

std::optional<PrepareConfig> preparation_from_caps(const GstCaps* caps, const Layout& layout) {
  if (!caps || gst_caps_get_size(caps) < 1) return std::nullopt;
  const GstStructure* s = gst_caps_get_structure(caps, 0);
  if (!gst_structure_has_field(s, "normalise")) return std::nullopt;
  std::vector<std::pair<std::string, std::string>> props;
  int frames = 0;
  if (gst_structure_get_int(s, "frames", &frames))
    props.emplace_back("frames", std::to_string(frames));
  for (const char* field : kPreparationFields)
    if (const gchar* v = gst_structure_get_string(s, field)) props.emplace_back(field, v);
  return preparation_from_properties(props, layout);
}

std::optional<Layout> layout_from_caps(const GstCaps* caps, std::string* error) {
  auto fail = [&](const std::string& why) -> std::optional<Layout> {
    if (error) *error = why;
    return std::nullopt;
  };
  if (!caps || gst_caps_get_size(caps) < 1) return fail("no caps");
  const GstStructure* s = gst_caps_get_structure(caps, 0);
  const gchar* names = gst_structure_get_string(s, "markers");
  const gchar* bones = gst_structure_get_string(s, "bones");
  int dims = 0;
  if (!names) return fail("caps have no 'markers' field");
  if (!gst_structure_get_int(s, "dims", &dims)) return fail("caps have no 'dims' field");
  try {
    return Layout::from_strings(names, dims, bones ? bones : "");
  } catch (const Error& e) {
    return fail(e.what());
  }
}

GstBuffer* frame_to_buffer(const Layout& layout, const Frame& frame) {
  std::vector<double> v = pack(layout, frame);
  GstBuffer* buf = gst_buffer_new_allocate(nullptr, v.size() * sizeof(double), nullptr);
  gst_buffer_fill(buf, 0, v.data(), v.size() * sizeof(double));
  if (!frame.label.empty()) set_label_meta(buf, frame.label);
  return buf;
}

bool buffer_to_frame(GstBuffer* buf, const Layout& layout, Frame& frame) {
  GstMapInfo map;
  if (!gst_buffer_map(buf, &map, GST_MAP_READ)) return false;
  bool ok = map.size % sizeof(double) == 0;
  if (ok) {
    std::vector<double> v(map.size / sizeof(double));
    // An empty buffer maps to no memory at all: memcpy from a null pointer is undefined even for
    // 0 bytes (UBSan under make fuzz: payloads).
    if (map.size > 0) std::memcpy(v.data(), map.data, map.size);
    ok = unpack(v.data(), v.size(), layout, frame);
  }
  gst_buffer_unmap(buf, &map);
  if (ok) {
    if (GST_BUFFER_PTS_IS_VALID(buf)) frame.time = double(GST_BUFFER_PTS(buf)) / GST_SECOND;
    frame.label = get_label_meta(buf).value_or("");
  }
  return ok;
}

GstBuffer* text_buffer(std::string_view text, GstClockTime pts, GstClockTime duration,
                       guint64& offset, bool header) {
  GstBuffer* out = gst_buffer_new_allocate(nullptr, text.size(), nullptr);
  gst_buffer_fill(out, 0, text.data(), text.size());
  GST_BUFFER_PTS(out) = pts;
  GST_BUFFER_DURATION(out) = duration;
  GST_BUFFER_OFFSET(out) = offset;
  offset += text.size();
  GST_BUFFER_OFFSET_END(out) = offset;
  if (header) GST_BUFFER_FLAG_SET(out, GST_BUFFER_FLAG_HEADER);
  return out;
}

GstBuffer* sequence_to_buffer(const Sequence& seq) {
  const gsize n = gsize(seq.X.size()) * sizeof(double);
  GstBuffer* buf = gst_buffer_new_allocate(nullptr, n, nullptr);
  gst_buffer_fill(buf, 0, seq.X.data(), n);
  if (!seq.label.empty()) set_label_meta(buf, seq.label);
  return buf;
}

bool buffer_to_sequence(GstBuffer* buf, const Layout& layout, int frames, Sequence& seq) {
  if (frames <= 0) return false;
  const gsize want = layout.rows() * std::size_t(frames) * sizeof(double);
  if (gst_buffer_get_size(buf) != want) return false;
  seq.X.resize(Eigen::Index(layout.rows()), frames);
  gst_buffer_extract(buf, 0, seq.X.data(), want);
  seq.label = get_label_meta(buf).value_or("");
  if (GST_BUFFER_PTS_IS_VALID(buf)) {
    seq.t_begin = double(GST_BUFFER_PTS(buf)) / GST_SECOND;
    seq.t_end = seq.t_begin;
    if (GST_BUFFER_DURATION_IS_VALID(buf))
      seq.t_end += double(GST_BUFFER_DURATION(buf)) / GST_SECOND;
  }
  return true;
}

void add_markers_meta(GstBuffer* buf, const char* meta_name, const Layout& layout,
                      const Frame& frame, int width, int height) {
  register_metas();
  GstCustomMeta* meta = gst_buffer_add_custom_meta(buf, meta_name);
  GstStructure* s = gst_custom_meta_get_structure(meta);
  std::vector<double> v = pack(layout, frame);
  GBytes* bytes = g_bytes_new(v.data(), v.size() * sizeof(double));
  gst_structure_set(s, "markers", G_TYPE_STRING, layout.names_string().c_str(), "bones",
                    G_TYPE_STRING, layout.bones_string().c_str(), "dims", G_TYPE_INT, layout.dims(),
                    "width", G_TYPE_INT, width, "height", G_TYPE_INT, height, "data", G_TYPE_BYTES,
                    bytes, nullptr);
  if (!frame.label.empty())
    gst_structure_set(s, "label", G_TYPE_STRING, frame.label.c_str(), nullptr);
  g_bytes_unref(bytes);
}

bool get_markers_meta(GstBuffer* buf, const char* meta_name, Layout& layout, Frame& frame,
                      int* width, int* height) {
  GstCustomMeta* meta = gst_buffer_get_custom_meta(buf, meta_name);
  if (!meta) return false;
  GstStructure* s = gst_custom_meta_get_structure(meta);
  const gchar* names = gst_structure_get_string(s, "markers");
  const gchar* bones = gst_structure_get_string(s, "bones");
  int dims = 2;
  gst_structure_get_int(s, "dims", &dims);
  if (!names) return false;
  try {
    layout = Layout::from_strings(names, dims, bones ? bones : "");
  } catch (const Error&) {
    return false;
  }
  const GValue* v = gst_structure_get_value(s, "data");
  if (!v || !G_VALUE_HOLDS(v, G_TYPE_BYTES)) return false;
  gsize n = 0;
  const auto* d =
      static_cast<const double*>(g_bytes_get_data(static_cast<GBytes*>(g_value_get_boxed(v)), &n));
  if (!unpack(d, n / sizeof(double), layout, frame)) return false;
  if (width) gst_structure_get_int(s, "width", width);
  if (height) gst_structure_get_int(s, "height", height);
  const gchar* label = gst_structure_get_string(s, "label");
  frame.label = label ? label : "";
  if (GST_BUFFER_PTS_IS_VALID(buf)) frame.time = double(GST_BUFFER_PTS(buf)) / GST_SECOND;
  return true;
}

void set_label_meta(GstBuffer* buf, std::string_view label) {
  register_metas();
  GstCustomMeta* meta = gst_buffer_get_custom_meta(buf, kLabelMeta);
  if (!meta) meta = gst_buffer_add_custom_meta(buf, kLabelMeta);
  gst_structure_set(gst_custom_meta_get_structure(meta), "label", G_TYPE_STRING,
                    std::string(label).c_str(), nullptr);
}

std::optional<std::string> get_label_meta(GstBuffer* buf) {
  GstCustomMeta* meta = gst_buffer_get_custom_meta(buf, kLabelMeta);
  if (!meta) return std::nullopt;
  const gchar* l = gst_structure_get_string(gst_custom_meta_get_structure(meta), "label");
  if (!l) return std::nullopt;
  return std::string(l);
}

void set_classification_meta(GstBuffer* buf, const Classification& c) {
  register_metas();
  GstCustomMeta* meta = gst_buffer_get_custom_meta(buf, kClassificationMeta);
  if (!meta) meta = gst_buffer_add_custom_meta(buf, kClassificationMeta);
  gst_structure_set(gst_custom_meta_get_structure(meta), "label", G_TYPE_STRING, c.label.c_str(),
                    "distance", G_TYPE_DOUBLE, c.distance, "margin", G_TYPE_DOUBLE, c.margin,
                    "unknown", G_TYPE_BOOLEAN, gboolean(c.unknown), "learned", G_TYPE_BOOLEAN,
                    gboolean(c.learned), nullptr);
}

std::optional<Classification> get_classification_meta(GstBuffer* buf) {
  GstCustomMeta* meta = gst_buffer_get_custom_meta(buf, kClassificationMeta);
  if (!meta) return std::nullopt;
  const GstStructure* s = gst_custom_meta_get_structure(meta);
  const gchar* l = gst_structure_get_string(s, "label");
  if (!l) return std::nullopt;
  Classification c;
  c.label = l;
  gst_structure_get_double(s, "distance", &c.distance);
  gst_structure_get_double(s, "margin", &c.margin);
  gboolean unknown = FALSE;
  if (gst_structure_get_boolean(s, "unknown", &unknown)) c.unknown = unknown;
  gboolean learned = FALSE;
  if (gst_structure_get_boolean(s, "learned", &learned)) c.learned = learned;
  return c;
}

void set_normalise_meta(GstBuffer* buf, const NormaliseTransform& t) {
  if (t.identity()) return;
  register_metas();
  GstCustomMeta* meta = gst_buffer_get_custom_meta(buf, kNormaliseMeta);
  if (!meta) meta = gst_buffer_add_custom_meta(buf, kNormaliseMeta);
  GstStructure* s = gst_custom_meta_get_structure(meta);
  gst_structure_set(s, "scale", G_TYPE_DOUBLE, t.scale, nullptr);
  if (t.origin.size() == 0) {
    gst_structure_remove_field(s, "origin");
    return;
  }
  GBytes* bytes = g_bytes_new(t.origin.data(), std::size_t(t.origin.size()) * sizeof(double));
  gst_structure_set(s, "dims", G_TYPE_INT, int(t.origin.rows()), "origin", G_TYPE_BYTES, bytes,
                    nullptr);
  g_bytes_unref(bytes);
}

std::optional<NormaliseTransform> get_normalise_meta(GstBuffer* buf) {
  GstCustomMeta* meta = gst_buffer_get_custom_meta(buf, kNormaliseMeta);
  if (!meta) return std::nullopt;
  const GstStructure* s = gst_custom_meta_get_structure(meta);
  NormaliseTransform t;
  if (!gst_structure_get_double(s, "scale", &t.scale))
    throw Error(std::string(kNormaliseMeta) + ": no scale field");
  const GValue* v = gst_structure_get_value(s, "origin");
  if (!v) return t;
  int dims = 0;
  if (!G_VALUE_HOLDS(v, G_TYPE_BYTES) || !gst_structure_get_int(s, "dims", &dims) || dims < 1)
    throw Error(std::string(kNormaliseMeta) + ": origin without dims, or not bytes");
  gsize size = 0;
  const auto* data = static_cast<const double*>(
      g_bytes_get_data(static_cast<GBytes*>(g_value_get_boxed(v)), &size));
  const gsize per_frame = gsize(dims) * sizeof(double);
  if (size == 0 || size % per_frame != 0)
    throw Error(std::string(kNormaliseMeta) + ": origin of " + std::to_string(size) +
                " bytes is not a whole number of " + std::to_string(dims) + "-d points");
  t.origin = Eigen::Map<const Eigen::MatrixXd>(data, dims, Eigen::Index(size / per_frame));
  return t;
}

}  // namespace mimic::gst
