// decisionenc: the decisions a classifier made about a sequence stream, as the decisions CSV of
// docs/formats.md (core/decision_csv.hpp): application/x-mimic-sequence buffers carrying a
// MimicClassificationMeta (ipca's) in, text/x-csv out, one line per decision pushed as it comes,
// so `ipca ! decisionenc ! filesink location=decisions.csv` has every decision on disk as soon as
// it is made. Sequences without a decision (ipca mode=train learning a labelled one) are not
// written. The true label (the sequence's MimicLabelMeta) becomes a true_label column when the
// first decision has one.
#include <gst/gst.h>

#include <optional>
#include <string>

#include "core/decision_csv.hpp"
#include "elements/elements.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(decisionenc_debug);
#define GST_CAT_DEFAULT decisionenc_debug

namespace {

struct State {
  bool header_sent = false;
  bool with_true_label = false;
  bool caps_sent = false;
  guint64 offset = 0;
  guint64 rows = 0;
  GstSegment segment;
  State() { gst_segment_init(&segment, GST_FORMAT_TIME); }
};

}  // namespace

#define GST_TYPE_DECISION_ENC (gst_decision_enc_get_type())
G_DECLARE_FINAL_TYPE(GstDecisionEnc, gst_decision_enc, GST, DECISION_ENC, GstElement)

struct _GstDecisionEnc {
  GstElement parent;
  GstPad* sinkpad;
  GstPad* srcpad;
  State* state;  // streaming thread
};

G_DEFINE_TYPE(GstDecisionEnc, gst_decision_enc, GST_TYPE_ELEMENT)
GST_ELEMENT_REGISTER_DEFINE_WITH_CODE(decisionenc, "decisionenc", GST_RANK_NONE,
                                      GST_TYPE_DECISION_ENC, mimic::gst::register_metas())

static GstStaticPadTemplate sink_template = GST_STATIC_PAD_TEMPLATE(
    "sink", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS("application/x-mimic-sequence"));
static GstStaticPadTemplate src_template =
    GST_STATIC_PAD_TEMPLATE("src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS("text/x-csv"));

static bool ensure_caps(GstDecisionEnc* self) {
  State* st = self->state;
  if (st->caps_sent) return true;
  GstCaps* caps = gst_caps_new_empty_simple("text/x-csv");
  st->caps_sent = gst_pad_set_caps(self->srcpad, caps);
  gst_caps_unref(caps);
  return st->caps_sent;
}

static GstFlowReturn push_text(GstDecisionEnc* self, const std::string& text, GstClockTime pts,
                               GstClockTime duration, bool header) {
  State* st = self->state;
  if (!ensure_caps(self)) return GST_FLOW_NOT_NEGOTIATED;
  GstBuffer* out = gst_buffer_new_allocate(nullptr, text.size(), nullptr);
  gst_buffer_fill(out, 0, text.data(), text.size());
  GST_BUFFER_PTS(out) = pts;
  GST_BUFFER_DURATION(out) = duration;
  GST_BUFFER_OFFSET(out) = st->offset;
  st->offset += text.size();
  GST_BUFFER_OFFSET_END(out) = st->offset;
  if (header) GST_BUFFER_FLAG_SET(out, GST_BUFFER_FLAG_HEADER);
  return gst_pad_push(self->srcpad, out);
}

static double stream_seconds(const GstSegment& seg, GstClockTime t) {
  const guint64 st = gst_segment_to_stream_time(&seg, GST_FORMAT_TIME, t);
  return double(GST_CLOCK_TIME_IS_VALID(st) ? st : t) / double(GST_SECOND);
}

static GstFlowReturn gst_decision_enc_chain(GstPad*, GstObject* parent, GstBuffer* in) {
  auto* self = GST_DECISION_ENC(parent);
  State* st = self->state;
  const std::optional<mimic::gst::Classification> c = mimic::gst::get_classification_meta(in);
  if (!c) {  // not decided (learned as labelled, or a gap): nothing to write
    gst_buffer_unref(in);
    return GST_FLOW_OK;
  }
  const GstClockTime pts = GST_BUFFER_PTS(in);
  const GstClockTime dur = GST_BUFFER_DURATION(in);
  mimic::DecisionRow row;
  if (GST_CLOCK_TIME_IS_VALID(pts)) {
    row.start = stream_seconds(st->segment, pts);
    row.end = GST_CLOCK_TIME_IS_VALID(dur) ? stream_seconds(st->segment, pts + dur) : row.start;
  }
  row.label = c->label;
  row.distance = c->distance;
  row.margin = c->margin;
  row.unknown = c->unknown;
  row.true_label = mimic::gst::get_label_meta(in).value_or("");
  gst_buffer_unref(in);
  GstFlowReturn ret = GST_FLOW_OK;
  if (!st->header_sent) {
    st->with_true_label = !row.true_label.empty();
    ret = push_text(self, mimic::decision_csv_header(st->with_true_label), pts, 0, true);
    st->header_sent = true;
    if (ret != GST_FLOW_OK) return ret;
  }
  ++st->rows;
  GST_LOG_OBJECT(self, "decision %" G_GUINT64_FORMAT ": %s", st->rows, row.label.c_str());
  return push_text(self, mimic::decision_csv_row(row, st->with_true_label), pts, dur, false);
}

static gboolean gst_decision_enc_sink_event(GstPad* pad, GstObject* parent, GstEvent* event) {
  auto* self = GST_DECISION_ENC(parent);
  State* st = self->state;
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS:
      // The sequence caps say nothing the text needs; ours are fixed.
      gst_event_unref(event);
      return ensure_caps(self);
    case GST_EVENT_SEGMENT: {
      const GstSegment* seg = nullptr;
      gst_event_parse_segment(event, &seg);
      if (seg->format == GST_FORMAT_TIME) gst_segment_copy_into(seg, &st->segment);
      break;
    }
    case GST_EVENT_GAP:
      // Gaps let a sink preroll before the first decision (seqbuffer sends one at the start);
      // the text stream has no use for them past that.
      break;
    case GST_EVENT_EOS:
      if (!st->header_sent) {
        // A stream without a decision still gives a valid (empty) decisions CSV.
        push_text(self, mimic::decision_csv_header(false), GST_CLOCK_TIME_NONE, 0, true);
        st->header_sent = true;
      }
      GST_INFO_OBJECT(self, "%" G_GUINT64_FORMAT " decisions written", st->rows);
      break;
    case GST_EVENT_FLUSH_STOP:
      gst_segment_init(&st->segment, GST_FORMAT_TIME);
      break;
    default:
      break;
  }
  return gst_pad_event_default(pad, parent, event);
}

static GstStateChangeReturn gst_decision_enc_change_state(GstElement* element,
                                                          GstStateChange transition) {
  auto* self = GST_DECISION_ENC(element);
  if (transition == GST_STATE_CHANGE_READY_TO_PAUSED) {
    delete self->state;
    self->state = new State();
  }
  return GST_ELEMENT_CLASS(gst_decision_enc_parent_class)->change_state(element, transition);
}

static void gst_decision_enc_finalize(GObject* object) {
  auto* self = GST_DECISION_ENC(object);
  delete self->state;
  G_OBJECT_CLASS(gst_decision_enc_parent_class)->finalize(object);
}

static void gst_decision_enc_class_init(GstDecisionEncClass* klass) {
  auto* gobject_class = G_OBJECT_CLASS(klass);
  auto* element_class = GST_ELEMENT_CLASS(klass);
  gobject_class->finalize = gst_decision_enc_finalize;
  element_class->change_state = GST_DEBUG_FUNCPTR(gst_decision_enc_change_state);
  gst_element_class_set_static_metadata(
      element_class, "Decisions CSV encoder", "Codec/Encoder/Metadata",
      "Writes the decisions of a classifier (ipca) about a sequence stream as a CSV, one line per "
      "decision as it is made: start,end,label,distance,margin,unknown[,true_label]",
      "mimic");
  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  GST_DEBUG_CATEGORY_INIT(decisionenc_debug, "decisionenc", 0, "mimic decisions CSV encoder");
}

static void gst_decision_enc_init(GstDecisionEnc* self) {
  self->state = new State();
  self->sinkpad = gst_pad_new_from_static_template(&sink_template, "sink");
  gst_pad_set_chain_function(self->sinkpad, GST_DEBUG_FUNCPTR(gst_decision_enc_chain));
  gst_pad_set_event_function(self->sinkpad, GST_DEBUG_FUNCPTR(gst_decision_enc_sink_event));
  gst_element_add_pad(GST_ELEMENT(self), self->sinkpad);
  self->srcpad = gst_pad_new_from_static_template(&src_template, "src");
  gst_pad_use_fixed_caps(self->srcpad);
  gst_element_add_pad(GST_ELEMENT(self), self->srcpad);
}
