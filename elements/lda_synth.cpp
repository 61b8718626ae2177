// lda-synth: labelled behaviour sequences in, synthesised behaviours out as a marker stream
// (docs/elements.md, "lda-synth"). The method is core/lda.hpp (class statistics, eq. (11)),
// core/blend.hpp (blends), core/relative_trace.hpp (eq. (12)) and core/playback.hpp (resampling,
// chains with transitions); what is learned and played, and when, is core/lda_synth_plan.hpp.
// This file only feeds them and timestamps their frames; the properties are declared in
// elements/lda_synth_settings.cpp.
//
// A plain GstElement: output is produced at EOS, on an action signal or once per classified input
// sequence, with no relation to the input rate, so none of GstBaseTransform applies.
#include <gst/gst.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "base/error.hpp"
#include "core/lda_synth_plan.hpp"
#include "core/resample.hpp"
#include "elements/checkpoint_pair.hpp"
#include "elements/element.hpp"
#include "elements/elements.hpp"
#include "elements/lda_synth_settings.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(lda_synth_debug);
#define GST_CAT_DEFAULT lda_synth_debug

namespace {

using mimic::Layout;
using mimic::Programme;
using mimic::Sequence;

using Settings = mimic::gst::LdaSynthSettings;
using Trigger = mimic::SynthTrigger;

enum { SIGNAL_SYNTHESISE, LAST_SIGNAL };
guint signals[LAST_SIGNAL];

// Made in start() and dropped in stop(). Touched by the streaming thread, and by the
// "synthesise" action with the sink pad's stream lock held.
struct State {
  explicit State(const Settings& s, mimic::SynthSession ss)
      : cfg(s), session(std::move(ss)), clock(s.framerate.n, s.framerate.d) {
    gst_segment_init(&segment, GST_FORMAT_TIME);
  }
  Settings cfg;
  mimic::SynthSession session;  // the statistics and every rule (core/lda_synth_plan.hpp)
  mimic::PlaybackClock clock;   // the output's PTS
  GstSegment segment;           // the input's, for message times
  bool caps_sent = false, segment_sent = false, discont = true;
};

}  // namespace

// The State is the streaming thread's, and the action's under the stream lock.
struct _GstLdaSynth : mimic::gst::Instance<GstElement, State, Settings> {
  GstPad* sinkpad;
  GstPad* srcpad;
};
MIMIC_ELEMENT(GstLdaSynth, gst_lda_synth, LDA_SYNTH, GstElement, GST_TYPE_ELEMENT, lda_synth,
              "lda-synth")

namespace {

// The classifier's decision on a buffer, as the core plan reads it.
std::optional<mimic::Decision> decision_of(const std::optional<mimic::gst::Classification>& c) {
  if (!c) return std::nullopt;
  return mimic::Decision{c->label, c->learned, c->unknown};
}

GstLdaSynth* self_of(gpointer p) { return GST_LDA_SYNTH(p); }

void count(GstLdaSynth* self, guint64 Settings::*field, guint64 n = 1) {
  mimic::gst::ObjectLock lock(self);
  self->settings->*field += n;
}

// Saves the state: at the end, or as checkpoint `*at` of ipca's model (the pair's follower).
bool save_model(GstLdaSynth* self, State& st, const mimic::gst::CheckpointNotice* at = nullptr) {
  try {
    mimic::gst::writing("model-location", st.cfg.model_location, [&] {
      if (at)
        st.session.save_checkpoint(at->leader, at->id);
      else
        st.session.save();
    });
    if (at)
      GST_INFO_OBJECT(self, "saved the state as checkpoint %" G_GUINT64_FORMAT " of %s",
                      guint64(at->id.generation), at->leader.c_str());
    return true;
  } catch (const mimic::gst::PropertyError& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, WRITE, ("model-location: %s", e.message().c_str()),
                      ("file %s", st.cfg.model_location.c_str()));
    return false;
  }
}

// Tells an ipca upstream that saves its model that this state follows its checkpoints
// (elements/checkpoint_pair.hpp): ipca then names it in its model, announces each checkpoint,
// and at start takes back a checkpoint this state never reached. Sent from start(), before ipca
// starts (a bin starts its sinks first).
void tell_the_leader(GstLdaSynth* self, const std::string& path) {
  const std::string abs = mimic::gst::reading("model-location", path, [&] {
    return std::filesystem::absolute(path).lexically_normal().string();
  });
  GstQuery* q = gst_query_new_custom(
      GST_QUERY_CUSTOM, gst_structure_new(mimic::gst::kCheckpointFollowerQuery, "follower",
                                          G_TYPE_STRING, abs.c_str(), nullptr));
  if (gst_pad_peer_query(self->sinkpad, q)) {
    const char* leader = gst_structure_get_string(gst_query_get_structure(q), "leader");
    GST_INFO_OBJECT(self, "the state follows the checkpoints of %s", leader ? leader : "?");
  }
  gst_query_unref(q);
}

// A message at the input's position (the end of the last sequence).
GstStructure* timed_structure(const State& st, const char* name,
                              GstClockTime duration = GST_CLOCK_TIME_NONE) {
  return mimic::gst::timed_structure(name, st.segment, st.segment.position, duration);
}

// The relative-trace choice (eq. 12) as the "lda-synth-choice" message.
void post_choice(GstLdaSynth* self, const State& st, const mimic::SynthChoice& c) {
  GstStructure* s = timed_structure(st, "lda-synth-choice");
  gst_structure_set(s, "count", G_TYPE_UINT, guint(c.count), "classes", G_TYPE_UINT,
                    guint(c.classes), "chosen", G_TYPE_STRING, c.chosen.c_str(), "relative-trace",
                    G_TYPE_DOUBLE, c.relative_trace, "between-trace", G_TYPE_DOUBLE,
                    c.between_trace, "total-trace", G_TYPE_DOUBLE, c.total_trace, "criterion",
                    G_TYPE_STRING, mimic::to_string(c.criterion), nullptr);
  if (c.criterion == mimic::ChoiceCriterion::kDeterminant)
    gst_structure_set(s, "determinant", G_TYPE_DOUBLE, c.determinant, nullptr);
  mimic::gst::set_array(s, "labels", c.labels);
  mimic::gst::set_array(s, "top", c.top);
  mimic::gst::set_array(s, "top-relative-trace", c.top_relative_trace);
  GST_INFO_OBJECT(self, "relative-trace choice %" GST_PTR_FORMAT, s);
  mimic::gst::post_element_message(GST_ELEMENT(self), s);
}

// Caps (and, when upstream sent none, a stream-start) and our segment, before the first frame.
bool ensure_output(GstLdaSynth* self, State& st) {
  const std::optional<mimic::Layout>& layout = st.session.layout();
  if (!layout) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("No marker layout: no input caps and no model"),
                      (nullptr));
    return false;
  }
  if (!st.caps_sent) {
    GstCaps* caps = mimic::gst::markers_caps(*layout, st.cfg.framerate.n, st.cfg.framerate.d);
    if (!mimic::gst::push_stream_start_and_caps(self->srcpad, caps))
      GST_DEBUG_OBJECT(self, "downstream refused the caps (not linked yet?)");
    gst_caps_unref(caps);
    st.caps_sent = true;
  }
  if (!st.segment_sent) st.segment_sent = mimic::gst::push_time_segment(self->srcpad);
  return true;
}

GstFlowReturn push_programme(GstLdaSynth* self, State& st, const Programme& p) {
  if (!ensure_output(self, st)) return GST_FLOW_NOT_NEGOTIATED;
  const Layout& layout = *st.session.layout();
  if (st.cfg.post_messages)
    for (const Programme::Item& item : p.items) {
      const GstClockTime pts = st.clock.pts(st.clock.frames() + item.first);
      GstStructure* s = timed_structure(
          st, "lda-synth", st.clock.pts(st.clock.frames() + item.first + item.frames) - pts);
      gst_structure_set(s, "label", G_TYPE_STRING, item.label.c_str(), "pts", G_TYPE_UINT64, pts,
                        "frames", G_TYPE_UINT, guint(item.frames), nullptr);
      mimic::gst::post_element_message(GST_ELEMENT(self), s);
    }
  GstFlowReturn ret = GST_FLOW_OK;
  for (std::size_t j = 0; j < std::size_t(p.X.cols()); ++j) {
    const GstClockTime t = st.clock.next();
    GstBuffer* buf =
        mimic::gst::frame_to_buffer(layout, p.frame(layout, j, double(t) / double(GST_SECOND)));
    GST_BUFFER_PTS(buf) = t;
    GST_BUFFER_DTS(buf) = GST_CLOCK_TIME_NONE;
    GST_BUFFER_DURATION(buf) = st.clock.pts(st.clock.frames() + 1) - t;
    GST_BUFFER_OFFSET(buf) = st.clock.frames();
    if (st.discont) GST_BUFFER_FLAG_SET(buf, GST_BUFFER_FLAG_DISCONT);
    st.discont = false;
    st.clock.advance();
    ret = gst_pad_push(self->srcpad, buf);
    if (ret != GST_FLOW_OK) break;
    count(self, &Settings::frames_pushed);
  }
  return ret;
}

// The configured output (eos / action triggers): every blend, then the relative-trace choice;
// with neither configured, every learned behaviour in label order.
GstFlowReturn synthesise_configured(GstLdaSynth* self, State& st, bool* produced) {
  *produced = false;
  try {
    std::optional<mimic::SynthChoice> choice;
    const Programme p = st.session.configured(&choice);
    if (choice) post_choice(self, st, *choice);
    *produced = true;
    return push_programme(self, st, p);
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("%s", e.what()),
                      ("blend=\"%s\", %zu behaviours learned", st.cfg.blend.c_str(),
                       st.session.model().classes()));
    return GST_FLOW_ERROR;
  }
}

bool have_training(GstLdaSynth* self, State& st, bool error) {
  const std::optional<mimic::SynthProblem> none = st.session.no_training();
  if (!none) return true;
  if (error)
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("%s", none->message.c_str()),
                      ("%s", none->detail.c_str()));
  else
    GST_ELEMENT_WARNING(self, STREAM, FAILED,
                        ("synthesise: no training data yet, nothing to synthesise"), (nullptr));
  return false;
}

GstFlowReturn chain(GstPad* /*pad*/, GstObject* parent, GstBuffer* buf) {
  GstLdaSynth* self = self_of(parent);
  if (!Life::state_for(self, buf)) return GST_FLOW_FLUSHING;
  State& st = *self->state;
  const std::optional<Layout>& layout = st.session.layout();
  if (!layout || st.session.frames() <= 0) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("Data before caps"), (nullptr));
    gst_buffer_unref(buf);
    return GST_FLOW_NOT_NEGOTIATED;
  }
  Sequence seq;
  if (!mimic::gst::buffer_to_sequence(buf, *layout, st.session.frames(), seq)) {
    GST_ELEMENT_ERROR(self, STREAM, DECODE, ("A sequence buffer does not match its caps"),
                      ("%" G_GSIZE_FORMAT " bytes, the caps need %zu", gst_buffer_get_size(buf),
                       layout->rows() * std::size_t(st.session.frames()) * 8));
    gst_buffer_unref(buf);
    return GST_FLOW_ERROR;
  }
  // A normalised sequence (seqbuffer's normalise) is mapped back to the stream's coordinates:
  // lda-synth learns and plays what the camera saw (pixels), so its marker output, max-speed and
  // skeletonrender fit=none keep their units (docs/architecture.md, "Coordinates").
  try {
    if (const auto t = mimic::gst::get_normalise_meta(buf)) mimic::denormalise(*layout, seq.X, *t);
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, STREAM, DECODE, ("A sequence's normalisation cannot be undone"),
                      ("%s", e.what()));
    gst_buffer_unref(buf);
    return GST_FLOW_ERROR;
  }
  const std::optional<mimic::gst::Classification> cls = mimic::gst::get_classification_meta(buf);
  GstClockTime end = GST_CLOCK_TIME_NONE;
  if (GST_BUFFER_PTS_IS_VALID(buf)) {
    end = GST_BUFFER_PTS(buf);
    if (GST_BUFFER_DURATION_IS_VALID(buf)) end += GST_BUFFER_DURATION(buf);
    st.segment.position = end;
  }
  gst_buffer_unref(buf);

  // What the sequence is learned as (learn-from); its own label stays the imitate answer of a
  // sequence without classification.
  const std::string label = seq.label;
  const std::optional<mimic::Decision> decision = decision_of(cls);
  try {
    const mimic::SynthSession::Learned l = st.session.learn(std::move(seq), decision);
    count(self, l.as.empty() ? &Settings::ignored : &Settings::learned);
    if (!l.as.empty())
      GST_LOG_OBJECT(self, "learned a sequence as '%s' (label '%s'%s%s)", l.as.c_str(),
                     label.c_str(), cls ? ", classified " : "", cls ? cls->label.c_str() : "");
    if (!l.warning.empty()) GST_WARNING_OBJECT(self, "%s", l.warning.c_str());
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("%s", e.what()),
                      ("a sequence of %d frames, label '%s'", st.session.frames(), label.c_str()));
    return GST_FLOW_ERROR;
  }

  if (st.cfg.trigger != Trigger::kImitate) return GST_FLOW_OK;
  // Imitate: answer with the class the classifier chose, else the sequence's own label. The
  // answer starts when the input sequence ended (running time), or right after the previous
  // answer if that is still playing; a hole in between is announced with a GAP event.
  try {
    std::string not_learned;
    const std::optional<Programme> p = st.session.answer(label, decision, &not_learned);
    if (!p) {
      if (!not_learned.empty())
        GST_ELEMENT_WARNING(
            self, STREAM, FAILED,
            ("imitate: behaviour '%s' has not been learned, not answered", not_learned.c_str()),
            ("%zu behaviours learned", st.session.model().classes()));
      return GST_FLOW_OK;
    }
    if (!ensure_output(self, st)) return GST_FLOW_NOT_NEGOTIATED;
    const GstClockTime rt = GST_CLOCK_TIME_IS_VALID(end)
                                ? gst_segment_to_running_time(&st.segment, GST_FORMAT_TIME, end)
                                : GST_CLOCK_TIME_NONE;
    if (GST_CLOCK_TIME_IS_VALID(rt))
      if (const auto hole = st.clock.start_at(rt))
        gst_pad_push_event(self->srcpad, gst_event_new_gap(hole->start, hole->duration));
    const GstFlowReturn ret = push_programme(self, st, *p);
    if (ret == GST_FLOW_OK) count(self, &Settings::answered);
    return ret;
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("%s", e.what()), ("imitating '%s'", label.c_str()));
    return GST_FLOW_ERROR;
  }
}

gboolean sink_event(GstLdaSynth* self, State& st, GstPad* pad, GstEvent* event) {
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS: {
      GstCaps* caps = mimic::gst::caps_of(event);
      std::string why;
      auto layout = mimic::gst::layout_from_caps(caps, &why);
      int q = 0;
      const bool has_q = gst_structure_get_int(gst_caps_get_structure(caps, 0), "frames", &q);
      gst_event_unref(event);
      if (!layout || !has_q || q <= 0) {
        GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("Input caps carry no usable sequence layout"),
                          ("%s", layout ? "no positive 'frames' field" : why.c_str()));
        return FALSE;
      }
      const bool new_layout = !st.session.layout() || !(*st.session.layout() == *layout);
      if (const auto problem = st.session.set_stream(*layout, q)) {
        GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("%s", problem->message.c_str()),
                          ("%s", problem->detail.c_str()));
        return FALSE;
      }
      if (new_layout) st.caps_sent = false;  // new output caps
      return ensure_output(self, st) ? TRUE : FALSE;
    }
    case GST_EVENT_SEGMENT:
      gst_event_copy_segment(event, &st.segment);
      gst_event_unref(event);
      if (st.segment.format != GST_FORMAT_TIME) {
        GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("Only TIME segments are supported"),
                          ("got a %s segment", gst_format_get_name(st.segment.format)));
        return FALSE;
      }
      return TRUE;  // our output has its own segment, from 0
    case GST_EVENT_FLUSH_STOP:
      // A seek: the output timeline starts again from 0; the learned statistics are kept.
      st.clock.restart();
      st.segment_sent = false;
      st.discont = true;
      gst_segment_init(&st.segment, GST_FORMAT_TIME);
      return gst_pad_event_default(pad, GST_OBJECT(self), event);
    case GST_EVENT_EOS: {
      bool ok = true;
      if (st.cfg.trigger == Trigger::kEos) {
        if (!have_training(self, st, true)) {
          gst_event_unref(event);
          return FALSE;
        }
        bool produced = false;
        const GstFlowReturn ret = synthesise_configured(self, st, &produced);
        if (ret == GST_FLOW_ERROR || ret == GST_FLOW_NOT_NEGOTIATED) ok = false;
      }
      if (!save_model(self, st)) ok = false;
      if (!ok) {
        gst_event_unref(event);
        return FALSE;
      }
      if (!st.segment_sent && st.session.layout()) ensure_output(self, st);
      return gst_pad_push_event(self->srcpad, event);
    }
    case GST_EVENT_GAP:
      gst_event_unref(event);  // input time says nothing about the output's
      return TRUE;
    case GST_EVENT_CUSTOM_DOWNSTREAM:
      if (const auto at = mimic::gst::parse_checkpoint_event(event)) {
        // ipca saved its model as checkpoint `at`, holding the sequences before this event: the
        // state is saved as the same checkpoint. Not forwarded.
        gst_event_unref(event);
        return save_model(self, st, &*at) ? TRUE : FALSE;
      }
      return gst_pad_event_default(pad, GST_OBJECT(self), event);
    default:
      return gst_pad_event_default(pad, GST_OBJECT(self), event);
  }
}

// Caps and accept-caps come from the pad template (the pad's flags); allocation stops here.
gboolean sink_query(GstPad* pad, GstObject* parent, GstQuery* query) {
  if (GST_QUERY_TYPE(query) == GST_QUERY_ALLOCATION) return FALSE;
  return gst_pad_query_default(pad, parent, query);
}

gboolean synthesise_action(GstLdaSynth* self) {
  mimic::gst::StreamLock lock(self->sinkpad);
  if (!self->state || GST_STATE(self) < GST_STATE_PAUSED) {
    GST_WARNING_OBJECT(self, "synthesise: not running");
    return FALSE;
  }
  State& st = *self->state;
  if (!have_training(self, st, false)) return FALSE;
  bool produced = false;
  return synthesise_configured(self, st, &produced) == GST_FLOW_OK && produced;
}

bool start(GstElement* element) {
  GstLdaSynth* self = self_of(element);
  Settings cfg;
  {
    mimic::gst::ObjectLock lock(self);
    Settings& s = *self->settings;
    s.learned = s.ignored = s.answered = s.frames_pushed = 0;
    cfg = s;
  }
  std::optional<mimic::SynthSession> session;
  try {
    session.emplace(mimic::synth_options(cfg, double(cfg.framerate.n) / double(cfg.framerate.d)));
  } catch (const mimic::Error& e) {
    // The core's column counts from the start of the ';'-separated part it names.
    GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("%s", e.what()),
                      ("blend=\"%s\"", cfg.blend.c_str()));
    return false;
  }
  const std::string& path = cfg.model_location;
  try {
    if (mimic::gst::reading("model-location", path, [&] { return session->load(); }))
      GST_INFO_OBJECT(self, "loaded %zu classes (%zu sequences) from %s",
                      session->model().classes(), session->model().n(), path.c_str());
  } catch (const mimic::gst::PropertyError& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, READ, ("model-location: %s", e.message().c_str()),
                      ("file %s", path.c_str()));
    return false;
  }
  if (!path.empty()) tell_the_leader(self, path);
  auto st = std::make_unique<State>(cfg, std::move(*session));
  mimic::gst::StreamLock lock(self->sinkpad);
  Life::adopt(self, std::move(st));
  return true;
}

// The action signal reads the State under the stream lock.
void stop(GstElement* element) {
  GstLdaSynth* self = self_of(element);
  mimic::gst::StreamLock lock(self->sinkpad);
  Life::drop(self);
}

}  // namespace

static void gst_lda_synth_class_init(GstLdaSynthClass* klass) {
  Life::class_init(
      klass, {&lda_synth_debug, "mimic: class statistics and LDA behaviour synthesis",
              "LDA behaviour synthesis", "Filter/Generator/Metadata",
              "Learns class statistics from labelled (or classified) behaviour sequences and "
              "synthesises behaviours, blends and the relative-trace choice as a marker stream",
              MIMIC_SEQUENCE_CAPS, MIMIC_MARKERS_CAPS});
  Life::install(klass, mimic::gst::lda_synth_properties());
  GST_ELEMENT_CLASS(klass)->change_state =
      mimic::gst::guard<Life::change_state<start, stop>, "change_state">;

  // gboolean synthesise (void): an action signal, handled by synthesise_action.
  signals[SIGNAL_SYNTHESISE] = g_signal_new_class_handler(
      "synthesise", G_TYPE_FROM_CLASS(klass), GSignalFlags(G_SIGNAL_RUN_LAST | G_SIGNAL_ACTION),
      G_CALLBACK((mimic::gst::guard<synthesise_action, "synthesise">)), nullptr, nullptr, nullptr,
      G_TYPE_BOOLEAN, 0);
}

static void gst_lda_synth_init(GstLdaSynth* self) {
  using mimic::gst::pad_guard;
  Life::init(self, {.chain = pad_guard<chain, "chain">,
                    .event = mimic::gst::sink_event_guard<sink_event, "sink event">,
                    .query = pad_guard<sink_query, "sink query">});
  // The default caps and accept-caps queries answer from the template, by intersection.
  GST_PAD_SET_ACCEPT_TEMPLATE(self->sinkpad);
  GST_PAD_SET_ACCEPT_INTERSECT(self->sinkpad);
}
