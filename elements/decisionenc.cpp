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
#include "elements/element.hpp"
#include "elements/elements.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(decisionenc_debug);
#define GST_CAT_DEFAULT decisionenc_debug

namespace {

// The streaming thread's, between start() and stop().
struct State {
  bool header_sent = false;
  bool with_true_label = false;
  bool caps_sent = false;
  guint64 offset = 0;  // bytes pushed
  guint64 rows = 0;
  GstSegment segment;
  State() { gst_segment_init(&segment, GST_FORMAT_TIME); }
};

}  // namespace

struct _GstDecisionEnc : mimic::gst::Instance<GstElement, State> {
  GstPad* sinkpad;
  GstPad* srcpad;
};
MIMIC_ELEMENT(GstDecisionEnc, gst_decision_enc, DECISION_ENC, GstElement, GST_TYPE_ELEMENT,
              decisionenc, "decisionenc")

namespace {

bool ensure_caps(GstDecisionEnc* self) {
  State* st = self->state;
  if (st->caps_sent) return true;
  GstCaps* caps = gst_caps_new_empty_simple(mimic::gst::kCsvCapsName);
  st->caps_sent = gst_pad_set_caps(self->srcpad, caps);
  gst_caps_unref(caps);
  return st->caps_sent;
}

GstFlowReturn push_text(GstDecisionEnc* self, const std::string& text, GstClockTime pts,
                        GstClockTime duration, bool header) {
  if (!ensure_caps(self)) return GST_FLOW_NOT_NEGOTIATED;
  return gst_pad_push(self->srcpad,
                      mimic::gst::text_buffer(text, pts, duration, self->state->offset, header));
}

double stream_seconds(const GstSegment& seg, GstClockTime t) {
  const guint64 st = gst_segment_to_stream_time(&seg, GST_FORMAT_TIME, t);
  return double(GST_CLOCK_TIME_IS_VALID(st) ? st : t) / double(GST_SECOND);
}

GstFlowReturn chain(GstPad*, GstObject* parent, GstBuffer* in) {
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
  if (!st->header_sent) {
    st->with_true_label = !row.true_label.empty();
    st->header_sent = true;
    const GstFlowReturn ret =
        push_text(self, mimic::decision_csv_header(st->with_true_label), pts, 0, true);
    if (ret != GST_FLOW_OK) return ret;
  }
  ++st->rows;
  GST_LOG_OBJECT(self, "decision %" G_GUINT64_FORMAT ": %s", st->rows, row.label.c_str());
  return push_text(self, mimic::decision_csv_row(row, st->with_true_label), pts, dur, false);
}

gboolean sink_event(GstDecisionEnc* self, State& st, GstPad* pad, GstEvent* event) {
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS:
      // The sequence caps say nothing the text needs; ours are fixed.
      gst_event_unref(event);
      return ensure_caps(self);
    case GST_EVENT_SEGMENT: {
      const GstSegment* seg = nullptr;
      gst_event_parse_segment(event, &seg);
      if (seg->format == GST_FORMAT_TIME) gst_segment_copy_into(seg, &st.segment);
      break;
    }
    case GST_EVENT_EOS:
      if (!st.header_sent) {
        // A stream without a decision still gives a valid (empty) decisions CSV.
        st.header_sent = true;
        push_text(self, mimic::decision_csv_header(false), GST_CLOCK_TIME_NONE, 0, true);
      }
      GST_INFO_OBJECT(self, "%" G_GUINT64_FORMAT " decisions written", st.rows);
      break;
    case GST_EVENT_FLUSH_STOP:
      gst_segment_init(&st.segment, GST_FORMAT_TIME);
      break;
    default:
      // GAP included: it lets the sinks preroll before the first decision (seqbuffer sends one
      // at the start).
      break;
  }
  return gst_pad_event_default(pad, GST_OBJECT(self), event);
}

}  // namespace

static void gst_decision_enc_class_init(GstDecisionEncClass* klass) {
  Life::class_init(
      klass,
      {&decisionenc_debug, "mimic decisions CSV encoder", "Decisions CSV encoder",
       "Codec/Encoder/Metadata",
       "Writes the decisions of a classifier (ipca) about a sequence stream as a CSV, one line per "
       "decision as it is made: start,end,label,distance,margin,unknown[,true_label]",
       MIMIC_SEQUENCE_CAPS, MIMIC_CSV_CAPS});
  GST_ELEMENT_CLASS(klass)->change_state = mimic::gst::guard<Life::change_state<>, "change_state">;
}

static void gst_decision_enc_init(GstDecisionEnc* self) {
  using mimic::gst::pad_guard;
  Life::init(self, {.chain = pad_guard<chain, "chain">,
                    .event = mimic::gst::sink_event_guard<sink_event, "sink event">});
}
