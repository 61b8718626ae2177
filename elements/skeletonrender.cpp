// skeletonrender: the virtual robot. application/x-mimic-markers in, video of the articulated
// figure (bones from the layout, marker discs) out, one video frame per marker frame with the
// same timestamps, so any behaviour (tracked, replayed, learned or synthesised) can be watched or
// recorded:  ... ! skeletonrender ! videoconvert ! x264enc ! mp4mux ! filesink
#include <gst/gst.h>
#include <gst/video/video.h>

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>

#include "core/figure_draw.hpp"
#include "core/render_view.hpp"
#include "elements/element.hpp"
#include "elements/elements.hpp"
#include "elements/stream_video.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(skeletonrender_debug);
#define GST_CAT_DEFAULT skeletonrender_debug

namespace {

using mimic::gst::Mutable;

using Fit = mimic::RenderView::Fit;

// Properties (the object lock).
struct Settings {
  gint width = 0;
  gint height = 0;
  guint background = 0xfff4f4f0;  // paper white
  guint bone_colour = 0xff303030;
  double marker_radius = 0.0;  // 0: from the picture height (core/figure_draw.hpp)
  gint bone_thickness = 0;     // 0: from the picture height
  bool show_labels = false;
  bool show_behaviour = true;
  Fit fit = Fit::automatic;
  double margin = 0.3;
};

// The streaming thread's, between start() and stop().
struct State {
  std::optional<mimic::Layout> layout;
  gint fps_n = 0, fps_d = 1;
  bool negotiated = false;
  bool pushed = false;  // a frame went out
  GstVideoInfo info{};
  mimic::gst::BgrVideoWriter writer;
  std::vector<cv::Scalar> colours;
  mimic::RenderView view;  // marker coordinates -> pixels (core/render_view.hpp)
};

cv::Scalar argb_to_bgr(guint argb) {
  return cv::Scalar((argb >> 0) & 0xff, (argb >> 8) & 0xff, (argb >> 16) & 0xff);
}

}  // namespace

struct _GstSkeletonRender : mimic::gst::Instance<GstElement, State, Settings> {
  GstPad* sinkpad;
  GstPad* srcpad;
};
MIMIC_ELEMENT(GstSkeletonRender, gst_skeleton_render, SKELETON_RENDER, GstElement, GST_TYPE_ELEMENT,
              skeletonrender, "skeletonrender")

namespace {

constexpr mimic::gst::EnumValue<Fit> fit_values[] = {
    {Fit::automatic, "auto",
     "Fit the figure of the first frames into the picture and keep that scale (grow it only "
     "when a marker would leave the picture)"},
    {Fit::none, "none", "Marker coordinates are output pixels"}};

const mimic::gst::Properties<Settings>& properties() {
  using S = Settings;
  static const auto p =
      mimic::gst::Properties<Settings>()
          .number("width", "Width",
                  "Output width in pixels (0 = what downstream prefers, else 640)", &S::width, 0,
                  8192, Mutable::ready)
          .number("height", "Height",
                  "Output height in pixels (0 = what downstream prefers, else 480)", &S::height, 0,
                  8192, Mutable::ready)
          .number("background", "Background", "Background colour as 0xAARRGGBB (alpha ignored)",
                  &S::background, 0u, G_MAXUINT32, Mutable::playing)
          .number("bone-colour", "Bone colour", "Colour of the bones as 0xAARRGGBB",
                  &S::bone_colour, 0u, G_MAXUINT32, Mutable::playing)
          .number("marker-radius", "Marker radius",
                  "Radius of the joint discs in output pixels, 0 = from the picture (height/55, "
                  "at least 3); colours: the humanoid's for its marker names, evenly spread hues "
                  "otherwise; a marker named head is drawn as a circle 2.2 times as large",
                  &S::marker_radius, 0.0, 200.0, Mutable::playing)
          .number("bone-thickness", "Bone thickness",
                  "Thickness of the bones (from the layout in the caps) in pixels, 0 = from the "
                  "picture (height/80, at least 2)",
                  &S::bone_thickness, 0, 100, Mutable::playing)
          .boolean("show-labels", "Show labels", "Write each marker's name beside it",
                   &S::show_labels, Mutable::playing)
          .boolean("show-behaviour", "Show behaviour",
                   "Write the frame's behaviour label (MimicLabelMeta) in the top-left corner",
                   &S::show_behaviour, Mutable::playing)
          .enumeration("fit", "Fit", "How marker coordinates map to output pixels", &S::fit,
                       mimic::gst::enum_type("GstSkeletonRenderFit", fit_values), Mutable::ready)
          .number("margin", "Margin",
                  "fit=auto: room left around the first frame's figure on every side, as a "
                  "fraction of its size (limbs moving out of it grow the view)",
                  &S::margin, 0.0, 5.0, Mutable::ready);
  return p;
}

// Picks the output caps: the properties' size (or downstream's preference near 640x480), the
// marker stream's framerate.
// An error before the first frame went out: downstream prerolls first (element.hpp).
void preroll_if_first(GstSkeletonRender* self) {
  if (!self->state->pushed) mimic::gst::preroll_downstream(self->srcpad);
}

bool negotiate_output(GstSkeletonRender* self) {
  State* st = self->state;
  const Settings s = mimic::gst::copy(self, *self->settings);
  GstCaps* want = gst_pad_get_pad_template_caps(self->srcpad);
  want = gst_caps_make_writable(want);
  gst_caps_set_simple(want, "framerate", GST_TYPE_FRACTION, st->fps_n, st->fps_d, nullptr);
  if (s.width > 0) gst_caps_set_simple(want, "width", G_TYPE_INT, s.width, nullptr);
  if (s.height > 0) gst_caps_set_simple(want, "height", G_TYPE_INT, s.height, nullptr);
  GstCaps* caps = gst_pad_peer_query_caps(self->srcpad, want);
  gst_caps_unref(want);
  if (gst_caps_is_empty(caps)) {
    gst_caps_unref(caps);
    preroll_if_first(self);
    GST_ELEMENT_ERROR(
        self, CORE, NEGOTIATION, ("skeletonrender: downstream accepts no raw video"),
        ("width=%d height=%d framerate=%d/%d", s.width, s.height, st->fps_n, st->fps_d));
    return false;
  }
  caps = gst_caps_truncate(caps);
  caps = gst_caps_make_writable(caps);
  GstStructure* str = gst_caps_get_structure(caps, 0);
  gst_structure_fixate_field_nearest_int(str, "width", 640);
  gst_structure_fixate_field_nearest_int(str, "height", 480);
  gst_structure_fixate_field_nearest_fraction(str, "framerate", st->fps_n, st->fps_d);
  gst_structure_fixate_field(str, "format");
  caps = gst_caps_fixate(caps);
  GstVideoInfo info;
  if (!gst_video_info_from_caps(&info, caps) || !st->writer.configure(info)) {
    preroll_if_first(self);
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION,
                      ("skeletonrender cannot produce %" GST_PTR_FORMAT, caps), (nullptr));
    gst_caps_unref(caps);
    return false;
  }
  const bool ok = gst_pad_set_caps(self->srcpad, caps);
  GST_INFO_OBJECT(self, "output %" GST_PTR_FORMAT, caps);
  gst_caps_unref(caps);
  if (!ok) {
    preroll_if_first(self);
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("skeletonrender: downstream refused the caps"),
                      (nullptr));
    return false;
  }
  st->info = info;
  st->negotiated = true;
  st->view = mimic::RenderView(s.fit, s.margin);
  return true;
}

gboolean sink_event(GstSkeletonRender* self, State& st, GstPad* pad, GstEvent* event) {
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS: {
      GstCaps* caps = mimic::gst::caps_of(event);
      std::string why;
      auto layout = mimic::gst::layout_from_caps(caps, &why);
      if (!layout) {
        GST_ELEMENT_ERROR(self, STREAM, FORMAT,
                          ("skeletonrender: invalid marker caps: %s", why.c_str()),
                          ("caps %" GST_PTR_FORMAT, caps));
        gst_event_unref(event);
        return FALSE;
      }
      const GstStructure* s = gst_caps_get_structure(caps, 0);
      gint n = 0, d = 1;
      if (!gst_structure_get_fraction(s, "framerate", &n, &d) || n < 0 || d <= 0) n = 0, d = 1;
      st.layout = *layout;
      st.colours = mimic::figure_joint_colours(*layout);
      st.fps_n = n;
      st.fps_d = d;
      st.negotiated = false;
      gst_event_unref(event);
      return negotiate_output(self);
    }
    case GST_EVENT_FLUSH_STOP:
      break;
    default:
      break;
  }
  return gst_pad_event_default(pad, GST_OBJECT(self), event);
}

void draw(GstSkeletonRender* self, const Settings& s, const mimic::Frame& frame,
          mimic::Frame& drawn) {
  State* st = self->state;
  cv::Mat& canvas = st->writer.canvas();
  canvas.setTo(argb_to_bgr(s.background));
  const mimic::Layout& layout = *st->layout;
  const double W = canvas.cols, H = canvas.rows;

  if (st->view.update(frame, W, H)) {
    const mimic::ViewBox& v = *st->view.view();
    GST_DEBUG_OBJECT(self, "view %.3f,%.3f %.3fx%.3f", v.x, v.y, v.width, v.height);
  }
  drawn = st->view.project(frame, W);
  // The stick figure of the paper's Figure 6: bones, joints, the head as a circle
  // (core/figure_draw.hpp; sizes from the picture unless the properties set them).
  mimic::FigureStyle style;
  style.bone = argb_to_bgr(s.bone_colour);
  style.joint = st->colours;
  style.joint_outline = cv::Scalar(30, 30, 30);
  style.bone_thickness = s.bone_thickness;
  style.joint_radius = s.marker_radius;
  style.names = s.show_labels;
  mimic::draw_figure(canvas, layout, drawn, style);
  if (s.show_behaviour && !frame.label.empty()) {
    const int pad = std::max(2, canvas.rows / 60);
    mimic::draw_caption(canvas, frame.label, {pad, pad});
  }
}

GstFlowReturn chain(GstPad*, GstObject* parent, GstBuffer* in) {
  auto* self = GST_SKELETON_RENDER(parent);
  State* st = Life::state_for(self, in);
  if (!st) return GST_FLOW_FLUSHING;
  if (!st->layout || !st->negotiated) {
    gst_buffer_unref(in);
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("skeletonrender: marker buffer before caps"),
                      (nullptr));
    return GST_FLOW_NOT_NEGOTIATED;
  }
  if (gst_pad_check_reconfigure(self->srcpad) && !negotiate_output(self)) {
    gst_buffer_unref(in);
    return GST_FLOW_NOT_NEGOTIATED;
  }
  mimic::Frame frame;
  if (!mimic::gst::buffer_to_frame(in, *st->layout, frame)) {
    GST_ELEMENT_ERROR(self, STREAM, FORMAT,
                      ("skeletonrender: marker buffer does not match the "
                       "layout"),
                      ("%" G_GSIZE_FORMAT " bytes, layout of %zu markers in %d dims needs %zu",
                       gst_buffer_get_size(in), st->layout->size(), st->layout->dims(),
                       st->layout->size() * std::size_t(st->layout->dims() + 1) * sizeof(double)));
    gst_buffer_unref(in);
    return GST_FLOW_ERROR;
  }
  const Settings s = mimic::gst::copy(self, *self->settings);
  mimic::Frame drawn;
  draw(self, s, frame, drawn);
  GstBuffer* out = gst_buffer_new_allocate(nullptr, GST_VIDEO_INFO_SIZE(&st->info), nullptr);
  if (!st->writer.write(out)) {
    gst_buffer_unref(out);
    gst_buffer_unref(in);
    GST_ELEMENT_ERROR(self, RESOURCE, WRITE, ("skeletonrender: cannot write the frame"), (nullptr));
    return GST_FLOW_ERROR;
  }
  gst_buffer_copy_into(
      out, in, GstBufferCopyFlags(GST_BUFFER_COPY_TIMESTAMPS | GST_BUFFER_COPY_FLAGS), 0, -1);
  if (!frame.label.empty()) mimic::gst::set_label_meta(out, frame.label);
  mimic::gst::add_markers_meta(out, mimic::gst::kTruthMeta, *st->layout, drawn, st->info.width,
                               st->info.height);
  gst_buffer_unref(in);
  st->pushed = true;
  return gst_pad_push(self->srcpad, out);
}

}  // namespace

static void gst_skeleton_render_class_init(GstSkeletonRenderClass* klass) {
  Life::class_init(klass, {&skeletonrender_debug, "mimic virtual robot",
                           "Virtual robot (skeleton renderer)", "Converter/Video",
                           "Renders a marker stream as video of the articulated figure: bones from "
                           "the layout, coloured marker discs; same timestamps as the markers",
                           MIMIC_MARKERS_CAPS, MIMIC_DRAW_VIDEO_CAPS("0/1")});
  Life::install(klass, properties());
  GST_ELEMENT_CLASS(klass)->change_state = mimic::gst::guard<Life::change_state<>, "change_state">;
}

static void gst_skeleton_render_init(GstSkeletonRender* self) {
  using mimic::gst::pad_guard;
  Life::init(self, {.chain = pad_guard<chain, "chain">,
                    .event = mimic::gst::sink_event_guard<sink_event, "sink event">});
}
