// lda-synth: labelled behaviour sequences in, synthesised behaviours out as a marker stream
// (docs/elements.md, "lda-synth"). The method is core/lda.hpp (class statistics, eq. (11)),
// core/blend.hpp (blends), core/relative_trace.hpp (eq. (12)) and core/playback.hpp (resampling,
// chains with transitions); what is learned and played, and when, is core/lda_synth_plan.hpp.
// This file only feeds them and timestamps their frames.
//
// A plain GstElement: output is produced at EOS, on an action signal or once per classified input
// sequence, with no relation to the input rate, so none of GstBaseTransform applies.
#include <gst/gst.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "core/lda.hpp"
#include "core/lda_synth_plan.hpp"
#include "core/relative_trace.hpp"
#include "elements/element.hpp"
#include "elements/elements.hpp"
#include "elements/enums.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(lda_synth_debug);
#define GST_CAT_DEFAULT lda_synth_debug

namespace {

using mimic::Layout;
using mimic::Sequence;

enum class Select { none, automatic };
enum class Trigger { eos, action, imitate };
using mimic::LearnFrom;

using mimic::gst::Mutable;

constexpr guint CHOICE_TOP = 5;  // subsets listed in the choice message

enum { SIGNAL_SYNTHESISE, LAST_SIGNAL };
guint signals[LAST_SIGNAL];

// Properties (the object lock); copied into the State at start. The counters at the end are
// written by the streaming thread.
struct Settings {
  mimic::SampleSpace space = mimic::SampleSpace::kSpatial;
  mimic::SynthesisAnchor anchor = mimic::SynthesisAnchor::kGrandMean;
  std::string blend;
  Select select = Select::none;
  guint select_count = 4;
  Trigger trigger = Trigger::eos;
  LearnFrom learn_from = LearnFrom::kLabels;
  mimic::gst::Fraction framerate{30, 1};
  guint frames_per_behaviour = 0;
  double behaviour_duration = 0.0;
  double max_speed = 0.0;
  double rest_hold = 0.5;
  std::string model_location;
  bool keep_scatter = false;
  bool post_messages = false;
  guint64 learned = 0, ignored = 0, answered = 0, frames_pushed = 0;  // since the last start
};

// Made in start() and dropped in stop(). Touched by the streaming thread, and by the
// "synthesise" action with the sink pad's stream lock held.
struct State {
  Settings cfg;
  std::vector<mimic::BlendSpec> blends;  // parsed at start
  mimic::LdaModel model;
  GstSegment segment;            // the input's, for message times
  std::optional<Layout> layout;  // from the input caps or the loaded model
  int frames = 0;                // q of the input caps
  double span_sum = 0.0;         // spans of the learned sequences (default behaviour duration)
  std::size_t span_count = 0;
  bool caps_sent = false, segment_sent = false, discont = true;
  GstClockTime base = 0;  // PTS of output frame `out` = base + out / framerate
  guint64 out = 0;
  bool warned_unlearned = false, warned_unanswered = false;
  bool model_loaded = false;  // model-location existed at start and was loaded

  State() { gst_segment_init(&segment, GST_FORMAT_TIME); }
  GstClockTime pts(guint64 k) const {
    return base + gst_util_uint64_scale(k, GST_SECOND * guint64(cfg.framerate.d),
                                        guint64(cfg.framerate.n));
  }
  GstClockTime next_pts() const { return pts(out); }
};

}  // namespace

#define GST_TYPE_LDA_SYNTH (gst_lda_synth_get_type())
G_DECLARE_FINAL_TYPE(GstLdaSynth, gst_lda_synth, GST, LDA_SYNTH, GstElement)

struct _GstLdaSynth {
  GstElement parent;
  GstPad* sinkpad;
  GstPad* srcpad;
  Settings* settings;  // the object lock
  State* state;        // the streaming thread (and the action, under the stream lock)
};

G_DEFINE_TYPE(GstLdaSynth, gst_lda_synth, GST_TYPE_ELEMENT)
GST_ELEMENT_REGISTER_DEFINE_WITH_CODE(lda_synth, "lda-synth", GST_RANK_NONE, GST_TYPE_LDA_SYNTH,
                                      mimic::gst::register_metas())
using Life = mimic::gst::Lifecycle<GstLdaSynth>;

namespace {

GType anchor_type() {
  using A = mimic::SynthesisAnchor;
  static const GType t = mimic::gst::enum_type<A>(
      "GstLdaSynthAnchor",
      {{A::kGrandMean, "grand-mean",
        "X' = m + E_B a_i: the class mean seen through the between-class eigen behaviours"},
       {A::kClassMean, "class-mean", "X' = m_i + E_B a_i: eq. (11) as printed"}});
  return t;
}

GType select_type() {
  static const GType t = mimic::gst::enum_type<Select>(
      "GstLdaSynthSelect",
      {{Select::none, "none", "No relative-trace choice"},
       {Select::automatic, "auto",
        "Choose the select-count most dissimilar behaviours (eq. 12), post them and play them"}});
  return t;
}

GType trigger_type() {
  static const GType t = mimic::gst::enum_type<Trigger>(
      "GstLdaSynthTrigger",
      {{Trigger::eos, "eos", "Synthesise at the end of training (EOS), then forward EOS"},
       {Trigger::action, "action", "Synthesise when the \"synthesise\" action signal is emitted"},
       {Trigger::imitate, "imitate",
        "Answer each classified (or labelled) input sequence with its class's synthesis"}});
  return t;
}

GType learn_from_type() {
  static const GType t = mimic::gst::enum_type<LearnFrom>(
      "GstLdaSynthLearnFrom",
      {{LearnFrom::kLabels, "labels",
        "Learn each sequence as its label (MimicLabelMeta, the ground truth); a classification "
        "is never learned"},
       {LearnFrom::kClassification, "classification",
        "Learn only the sequences the classifier learned (MimicClassificationMeta learned=true, "
        "not unknown), as the class it decided; the label meta is never read for learning "
        "(self-training)"},
       {LearnFrom::kBoth, "both",
        "A sequence with a classification meta is learned as with 'classification', one "
        "without as with 'labels' (training, then self-training, in one stream)"}});
  return t;
}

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

// Copies the settings, parses the blends and loads the model file (READY -> PAUSED).
bool prepare(GstLdaSynth* self, State& st) {
  st.cfg = mimic::gst::copy(self, *self->settings);
  try {
    st.blends = mimic::parse_blends(st.cfg.blend);
  } catch (const mimic::Error& e) {
    // The core's column counts from the start of the ';'-separated part it names.
    GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("%s", e.what()),
                      ("blend=\"%s\"", st.cfg.blend.c_str()));
    return false;
  }
  mimic::LdaOptions options;
  options.space = st.cfg.space;
  options.keep_scatter = st.cfg.keep_scatter;
  st.model = mimic::LdaModel(options);
  const std::string& path = st.cfg.model_location;
  if (!path.empty() &&
      mimic::gst::reading("model-location", path, [&] { return std::filesystem::exists(path); })) {
    try {
      mimic::LdaModel loaded = mimic::LdaModel::load(path);
      if (loaded.options().space != options.space) {
        GST_ELEMENT_ERROR(self, RESOURCE, READ,
                          ("model-location %s holds a %s model, but space=%s", path.c_str(),
                           std::string(to_string(loaded.options().space)).c_str(),
                           std::string(to_string(options.space)).c_str()),
                          (nullptr));
        return false;
      }
      st.model = std::move(loaded);
      st.model_loaded = true;
      if (st.model.layout()) st.layout = st.model.layout();
      GST_INFO_OBJECT(self, "loaded %zu classes (%zu sequences) from %s", st.model.classes(),
                      st.model.n(), path.c_str());
    } catch (const mimic::Error& e) {
      GST_ELEMENT_ERROR(self, RESOURCE, READ, ("model-location: %s", e.what()),
                        ("file %s", path.c_str()));
      return false;
    } catch (...) {
      mimic::gst::rethrow_for("model-location", path, mimic::gst::PropertyError::Doing::reading);
    }
  }
  return true;
}

bool save_model(GstLdaSynth* self, State& st) {
  if (st.cfg.model_location.empty() || st.model.classes() == 0) return true;
  try {
    if (st.layout && !st.model.layout()) st.model.set_layout(*st.layout);
    st.model.save(st.cfg.model_location);
    return true;
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, WRITE, ("model-location: %s", e.what()),
                      ("file %s", st.cfg.model_location.c_str()));
    return false;
  } catch (...) {
    mimic::gst::rethrow_for("model-location", st.cfg.model_location,
                            mimic::gst::PropertyError::Doing::writing);
  }
}

using mimic::Programme;

// Behaviours laid out as the properties say (core plan_playback).
Programme play(const State& st, const std::vector<Sequence>& behaviours) {
  mimic::PlaybackOptions o;
  o.rate = double(st.cfg.framerate.n) / double(st.cfg.framerate.d);
  o.frames_per_behaviour = st.cfg.frames_per_behaviour;
  o.behaviour_duration = st.cfg.behaviour_duration;
  o.mean_span = st.span_count > 0 ? st.span_sum / double(st.span_count) : 0.0;
  o.sequence_frames = std::size_t(std::max<Eigen::Index>(0, st.model.frames()));
  o.max_speed = st.cfg.max_speed;
  o.rest_hold = st.cfg.rest_hold;
  o.dims = st.layout ? st.layout->dims() : 2;
  const Eigen::VectorXd rest = o.max_speed > 0.0 ? st.model.rest_pose() : Eigen::VectorXd();
  return mimic::plan_playback(behaviours, st.model.rows(), rest, o);
}

void post_message(GstLdaSynth* self, GstStructure* s) {
  mimic::gst::post_element_message(GST_ELEMENT(self), s);
}

// A message at the input's position (the end of the last sequence).
GstStructure* timed_structure(const State& st, const char* name,
                              GstClockTime duration = GST_CLOCK_TIME_NONE) {
  return mimic::gst::timed_structure(name, st.segment, st.segment.position, duration);
}

// The relative-trace choice (eq. 12): posts "lda-synth-choice" and returns the chosen classes.
std::vector<std::size_t> choose(GstLdaSynth* self, State& st) {
  const mimic::ClassScalars sc = mimic::ClassScalars::from_model(st.model);
  const std::size_t p = st.cfg.select_count;
  const std::vector<mimic::SubsetScore> ranking = mimic::choose_behaviours(sc, p, CHOICE_TOP);
  const mimic::SubsetScore& best = ranking.front();
  GValue labels = G_VALUE_INIT, top = G_VALUE_INIT, top_j = G_VALUE_INIT, v = G_VALUE_INIT;
  gst_value_array_init(&labels, 0);
  gst_value_array_init(&top, 0);
  gst_value_array_init(&top_j, 0);
  for (std::size_t i : best.members()) {
    g_value_init(&v, G_TYPE_STRING);
    g_value_set_string(&v, sc.labels[i].c_str());
    gst_value_array_append_and_take_value(&labels, &v);
  }
  for (const mimic::SubsetScore& r : ranking) {
    g_value_init(&v, G_TYPE_STRING);
    g_value_set_string(&v, mimic::subset_name(sc, r.mask).c_str());
    gst_value_array_append_and_take_value(&top, &v);
    g_value_init(&v, G_TYPE_DOUBLE);
    g_value_set_double(&v, r.relative_trace);
    gst_value_array_append_and_take_value(&top_j, &v);
  }
  GstStructure* s = timed_structure(st, "lda-synth-choice");
  gst_structure_set(s, "count", G_TYPE_UINT, guint(p), "classes", G_TYPE_UINT, guint(sc.classes()),
                    "chosen", G_TYPE_STRING, mimic::subset_name(sc, best.mask).c_str(),
                    "relative-trace", G_TYPE_DOUBLE, best.relative_trace, "between-trace",
                    G_TYPE_DOUBLE, best.between_trace, "total-trace", G_TYPE_DOUBLE,
                    best.total_trace, nullptr);
  gst_structure_take_value(s, "labels", &labels);
  gst_structure_take_value(s, "top", &top);
  gst_structure_take_value(s, "top-relative-trace", &top_j);
  GST_INFO_OBJECT(self, "relative-trace choice %" GST_PTR_FORMAT, s);
  post_message(self, s);
  return best.members();
}

// Caps (and, when upstream sent none, a stream-start) and our segment, before the first frame.
bool ensure_output(GstLdaSynth* self, State& st) {
  if (!st.layout) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("No marker layout: no input caps and no model"),
                      (nullptr));
    return false;
  }
  if (!st.caps_sent) {
    GstEvent* ss = gst_pad_get_sticky_event(self->srcpad, GST_EVENT_STREAM_START, 0);
    if (ss)
      gst_event_unref(ss);
    else {
      gchar* id = gst_pad_create_stream_id(self->srcpad, GST_ELEMENT(self), nullptr);
      gst_pad_push_event(self->srcpad, gst_event_new_stream_start(id));
      g_free(id);
    }
    GstCaps* caps = mimic::gst::markers_caps(*st.layout, st.cfg.framerate.n, st.cfg.framerate.d);
    const bool ok = gst_pad_push_event(self->srcpad, gst_event_new_caps(caps));
    gst_caps_unref(caps);
    if (!ok) GST_DEBUG_OBJECT(self, "downstream refused the caps (not linked yet?)");
    st.caps_sent = true;
  }
  if (!st.segment_sent) {
    GstSegment seg;
    gst_segment_init(&seg, GST_FORMAT_TIME);
    gst_pad_push_event(self->srcpad, gst_event_new_segment(&seg));
    st.segment_sent = true;
  }
  return true;
}

GstFlowReturn push_programme(GstLdaSynth* self, State& st, const Programme& p) {
  if (!ensure_output(self, st)) return GST_FLOW_NOT_NEGOTIATED;
  const Layout& layout = *st.layout;
  if (st.cfg.post_messages)
    for (const Programme::Item& item : p.items) {
      const GstClockTime pts = st.pts(st.out + item.first);
      GstStructure* s =
          timed_structure(st, "lda-synth", st.pts(st.out + item.first + item.frames) - pts);
      gst_structure_set(s, "label", G_TYPE_STRING, item.label.c_str(), "pts", G_TYPE_UINT64, pts,
                        "frames", G_TYPE_UINT, guint(item.frames), nullptr);
      post_message(self, s);
    }
  Sequence seq;
  seq.X = p.X;
  GstFlowReturn ret = GST_FLOW_OK;
  for (Eigen::Index j = 0; j < p.X.cols(); ++j) {
    const GstClockTime t = st.next_pts();
    mimic::Frame f = seq.frame(layout, std::size_t(j), double(t) / double(GST_SECOND));
    f.label = p.labels[std::size_t(j)];
    GstBuffer* buf = mimic::gst::frame_to_buffer(layout, f);
    GST_BUFFER_PTS(buf) = t;
    GST_BUFFER_DTS(buf) = GST_CLOCK_TIME_NONE;
    GST_BUFFER_DURATION(buf) = st.pts(st.out + 1) - t;
    GST_BUFFER_OFFSET(buf) = st.out;
    if (st.discont) GST_BUFFER_FLAG_SET(buf, GST_BUFFER_FLAG_DISCONT);
    st.discont = false;
    ++st.out;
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
    std::optional<std::vector<std::size_t>> chosen;
    if (st.cfg.select == Select::automatic) chosen = choose(self, st);
    const Programme p =
        play(st, mimic::configured_behaviours(st.model, st.blends, chosen, st.cfg.anchor));
    *produced = true;
    return push_programme(self, st, p);
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(
        self, STREAM, FAILED, ("%s", e.what()),
        ("blend=\"%s\", %zu behaviours learned", st.cfg.blend.c_str(), st.model.classes()));
    return GST_FLOW_ERROR;
  }
}

bool have_training(GstLdaSynth* self, State& st, bool error) {
  if (st.model.classes() > 0) return true;
  if (error)
    GST_ELEMENT_ERROR(
        self, STREAM, FAILED,
        ("No training data: no sequence was learned (learn-from=%s: %s)",
         mimic::to_string(st.cfg.learn_from),
         st.cfg.learn_from == LearnFrom::kClassification ? "none that the classifier learned"
                                                         : "no labelled sequence was seen"),
        ("model-location=\"%s\"%s", st.cfg.model_location.c_str(),
         st.cfg.model_location.empty() || st.model_loaded
             ? ""
             : " did not exist at start: nothing was learned before this run"));
  else
    GST_ELEMENT_WARNING(self, STREAM, FAILED,
                        ("synthesise: no training data yet, nothing to synthesise"), (nullptr));
  return false;
}

GstFlowReturn chain(GstPad* /*pad*/, GstObject* parent, GstBuffer* buf) {
  GstLdaSynth* self = self_of(parent);
  if (!self->state) {
    gst_buffer_unref(buf);
    return GST_FLOW_FLUSHING;
  }
  State& st = *self->state;
  if (!st.layout || st.frames <= 0) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("Data before caps"), (nullptr));
    gst_buffer_unref(buf);
    return GST_FLOW_NOT_NEGOTIATED;
  }
  Sequence seq;
  if (!mimic::gst::buffer_to_sequence(buf, *st.layout, st.frames, seq)) {
    GST_ELEMENT_ERROR(self, STREAM, DECODE, ("A sequence buffer does not match its caps"),
                      ("%" G_GSIZE_FORMAT " bytes, the caps need %zu", gst_buffer_get_size(buf),
                       st.layout->rows() * std::size_t(st.frames) * 8));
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
  seq.label = mimic::learn_as(st.cfg.learn_from, label, decision);
  if (!seq.label.empty()) {
    try {
      st.model.add(seq);
    } catch (const mimic::Error& e) {
      GST_ELEMENT_ERROR(self, STREAM, FAILED, ("%s", e.what()),
                        ("sequence learned as '%s' of %d frames", seq.label.c_str(), st.frames));
      return GST_FLOW_ERROR;
    }
    GST_LOG_OBJECT(self, "learned a sequence as '%s' (label '%s'%s%s)", seq.label.c_str(),
                   label.c_str(), cls ? ", classified " : "", cls ? cls->label.c_str() : "");
    if (seq.t_end > seq.t_begin) {
      st.span_sum += seq.t_end - seq.t_begin;
      ++st.span_count;
    }
    count(self, &Settings::learned);
  } else {
    count(self, &Settings::ignored);
    // Rejections by the classifier are normal; no meta at all to learn from is worth a warning.
    if (!st.warned_unlearned && mimic::nothing_to_learn_from(st.cfg.learn_from, label, decision)) {
      st.warned_unlearned = true;
      GST_WARNING_OBJECT(self, "learn-from=%s: sequences without %s are not learned",
                         mimic::to_string(st.cfg.learn_from),
                         st.cfg.learn_from == LearnFrom::kClassification
                             ? "a classification (MimicClassificationMeta) from a classifier"
                             : "a label or a classification");
    }
  }

  if (st.cfg.trigger != Trigger::imitate) return GST_FLOW_OK;
  // Imitate: answer with the class the classifier chose, else the sequence's own label.
  const std::string answer = mimic::imitation_answer(label, decision);
  const std::optional<std::size_t> i = answer.empty() ? std::nullopt : st.model.index_of(answer);
  if (!i) {
    if (!answer.empty() && !st.warned_unanswered) {
      st.warned_unanswered = true;
      GST_ELEMENT_WARNING(
          self, STREAM, FAILED,
          ("imitate: behaviour '%s' has not been learned, not answered", answer.c_str()),
          ("%zu behaviours learned", st.model.classes()));
    }
    return GST_FLOW_OK;
  }
  // The answer starts when the input sequence ended (running time), or right after the previous
  // answer if that is still playing; a hole in between is announced with a GAP event.
  if (!ensure_output(self, st)) return GST_FLOW_NOT_NEGOTIATED;
  if (GST_CLOCK_TIME_IS_VALID(end)) {
    const GstClockTime rt = gst_segment_to_running_time(&st.segment, GST_FORMAT_TIME, end);
    const GstClockTime next = st.next_pts();
    if (GST_CLOCK_TIME_IS_VALID(rt) && rt > next) {
      if (st.out > 0) gst_pad_push_event(self->srcpad, gst_event_new_gap(next, rt - next));
      st.base = rt;
      st.out = 0;
    }
  }
  try {
    const Sequence syn = st.model.synthesise(*i, st.cfg.anchor);
    const GstFlowReturn ret = push_programme(self, st, play(st, {syn}));
    if (ret == GST_FLOW_OK) count(self, &Settings::answered);
    return ret;
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("%s", e.what()), ("imitating '%s'", answer.c_str()));
    return GST_FLOW_ERROR;
  }
}

gboolean sink_event(GstPad* pad, GstObject* parent, GstEvent* event) {
  GstLdaSynth* self = self_of(parent);
  if (!self->state) return gst_pad_event_default(pad, parent, event);
  State& st = *self->state;
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS: {
      GstCaps* caps = nullptr;
      gst_event_parse_caps(event, &caps);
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
      if (st.model.classes() > 0 &&
          (Eigen::Index(layout->rows()) != st.model.rows() || q != st.model.frames())) {
        GST_ELEMENT_ERROR(self, STREAM, FORMAT,
                          ("Input sequences are %zu x %d but the learned statistics are %ld x %ld",
                           layout->rows(), q, long(st.model.rows()), long(st.model.frames())),
                          ("resample upstream (seqbuffer frames=%ld)", long(st.model.frames())));
        return FALSE;
      }
      if (st.model.classes() > 0 && st.model.layout() && !(*st.model.layout() == *layout)) {
        // Say what differs: the marker names, else the bones (the same markers, linked otherwise).
        const Layout& learned = *st.model.layout();
        const bool names = layout->names_string() != learned.names_string();
        GST_ELEMENT_ERROR(
            self, STREAM, FORMAT,
            ("Input %s %s differ from the learned statistics' %s%s", names ? "markers" : "bones",
             names ? layout->names_string().c_str() : layout->bones_string().c_str(),
             names ? learned.names_string().c_str() : learned.bones_string().c_str(),
             names ? "" : " (the markers are the same)"),
            ("model-location=\"%s\"", st.cfg.model_location.c_str()));
        return FALSE;
      }
      if (!st.model.layout() || st.model.classes() == 0) st.model.set_layout(*layout);
      if (st.caps_sent && !(*st.layout == *layout)) st.caps_sent = false;  // new output caps
      st.layout = *layout;
      st.frames = q;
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
      st.base = 0;
      st.out = 0;
      st.segment_sent = false;
      st.discont = true;
      gst_segment_init(&st.segment, GST_FORMAT_TIME);
      return gst_pad_event_default(pad, parent, event);
    case GST_EVENT_EOS: {
      bool ok = true;
      if (st.cfg.trigger == Trigger::eos) {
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
      if (!st.segment_sent && st.layout) ensure_output(self, st);
      return gst_pad_push_event(self->srcpad, event);
    }
    case GST_EVENT_GAP:
      gst_event_unref(event);  // input time says nothing about the output's
      return TRUE;
    default:
      return gst_pad_event_default(pad, parent, event);
  }
}

gboolean sink_query(GstPad* pad, GstObject* parent, GstQuery* query) {
  switch (GST_QUERY_TYPE(query)) {
    case GST_QUERY_ALLOCATION:
      return FALSE;
    case GST_QUERY_CAPS: {
      GstCaps* filter = nullptr;
      gst_query_parse_caps(query, &filter);
      GstCaps* caps = gst_pad_get_pad_template_caps(pad);
      if (filter) {
        GstCaps* i = gst_caps_intersect_full(filter, caps, GST_CAPS_INTERSECT_FIRST);
        gst_caps_unref(caps);
        caps = i;
      }
      gst_query_set_caps_result(query, caps);
      gst_caps_unref(caps);
      return TRUE;
    }
    case GST_QUERY_ACCEPT_CAPS: {
      GstCaps* caps = nullptr;
      gst_query_parse_accept_caps(query, &caps);
      GstCaps* templ = gst_pad_get_pad_template_caps(pad);
      gst_query_set_accept_caps_result(query, gst_caps_can_intersect(caps, templ));
      gst_caps_unref(templ);
      return TRUE;
    }
    default:
      return gst_pad_query_default(pad, parent, query);
  }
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

}  // namespace

namespace {

const mimic::gst::Properties<Settings>& properties() {
  using S = Settings;
  const auto when = Mutable::ready;
  static const auto p =
      mimic::gst::Properties<Settings>()
          .enumeration("space", "Sample space",
                       "Space of the scatter matrices: spatial (frames) or spatiotemporal (whole "
                       "sequences)",
                       &S::space, mimic::gst::sample_space_type(), when)
          .enumeration("anchor", "Synthesis anchor",
                       "What eq. (11) adds to E_B a_i: the grand mean (reconstruction form) or the "
                       "class mean (as printed)",
                       &S::anchor, anchor_type(), when)
          .string("blend", "Blends",
                  "Blends to synthesise, e.g. \"M2+M5\" or \"M1:0.5+M4\"; several separated by "
                  "';' are played one after another (empty: none)",
                  &S::blend, when)
          .enumeration("select", "Select",
                       "Relative-trace choice of the select-count most dissimilar behaviours "
                       "(posted as \"lda-synth-choice\" and played after the blends)",
                       &S::select, select_type(), when)
          .number("select-count", "Select count",
                  "p, the number of behaviours the relative-trace choice picks", &S::select_count,
                  2u, 64u, when)
          .enumeration("trigger", "Trigger",
                       "When to synthesise: at EOS, on the \"synthesise\" action signal, or "
                       "answering each classified input sequence (imitate)",
                       &S::trigger, trigger_type(), when)
          .enumeration("learn-from", "Learn from",
                       "What a sequence is learned as: its label (labels: the ground truth), the "
                       "class a classifier such as ipca learned it as (classification: "
                       "MimicClassificationMeta learned=true; the label is never read, as in "
                       "self-training), or the classification when there is one, else the label "
                       "(both)",
                       &S::learn_from, learn_from_type(), when)
          .fraction("framerate", "Frame rate", "Output frames per second", &S::framerate, {1, 1},
                    {1000, 1}, when)
          .number("frames-per-behaviour", "Frames per behaviour",
                  "Output frames of each played behaviour (0: from behaviour-duration)",
                  &S::frames_per_behaviour, 0u, 1000000u, when)
          .number("behaviour-duration", "Behaviour duration",
                  "Seconds each played behaviour lasts, round(duration * framerate) frames (0: the "
                  "mean span of the learned sequences, else q frames)",
                  &S::behaviour_duration, 0.0, 3600.0, when)
          .number("max-speed", "Maximum marker speed",
                  "Bound on any marker's speed in coordinate units (px) per second; > 0 plays "
                  "behaviours from and back to rest with transitions within it (slowing too fast "
                  "behaviours), 0 plays them back to back as they are",
                  &S::max_speed, 0.0, 1e9, when)
          .number("rest-hold", "Rest hold",
                  "Seconds held at rest before, between and after behaviours (only with max-speed "
                  "> 0)",
                  &S::rest_hold, 0.0, 60.0, when)
          .path("model-location", "Model location",
                "LDA model file (the class statistics): loaded at start when it exists, saved "
                "atomically at EOS (empty: none)",
                &S::model_location, mimic::gst::PathKind::both, when)
          .alias("state-location", "model-location")
          .boolean("keep-scatter", "Keep scatter",
                   "Keep each class's full scatter matrix (synthesis and the relative trace need "
                   "only its trace)",
                   &S::keep_scatter, when)
          .boolean("post-messages", "Post messages",
                   "Post an element message \"lda-synth\" per played behaviour (label, pts, "
                   "frames, timestamp, stream-time, running-time, duration)",
                   &S::post_messages, when)
          .readonly("learned", "Learned", "Sequences learned (see learn-from) since the last start",
                    &S::learned)
          .readonly("ignored", "Ignored",
                    "Sequences not learned (see learn-from) since the last start", &S::ignored)
          .readonly("answered", "Answered", "Input sequences answered (trigger=imitate)",
                    &S::answered)
          .readonly("frames-pushed", "Frames pushed", "Output frames since the last start",
                    &S::frames_pushed);
  return p;
}

bool start(GstElement* element) {
  GstLdaSynth* self = self_of(element);
  {
    mimic::gst::ObjectLock lock(self);
    Settings& s = *self->settings;
    s.learned = s.ignored = s.answered = s.frames_pushed = 0;
  }
  auto st = std::make_unique<State>();
  if (!prepare(self, *st)) return false;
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
  GObjectClass* gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass* element_class = GST_ELEMENT_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(lda_synth_debug, "lda-synth", 0,
                          "mimic: class statistics and LDA behaviour synthesis");
  Life::class_init(klass);
  properties().install(gobject_class, lda_synth_debug, Life::settings_of);
  element_class->change_state = mimic::gst::guard<Life::change_state<start, stop>, "change_state">;

  // gboolean synthesise (void): an action signal, handled by synthesise_action.
  signals[SIGNAL_SYNTHESISE] = g_signal_new_class_handler(
      "synthesise", G_TYPE_FROM_CLASS(klass), GSignalFlags(G_SIGNAL_RUN_LAST | G_SIGNAL_ACTION),
      G_CALLBACK((mimic::gst::guard<synthesise_action, "synthesise">)), nullptr, nullptr, nullptr,
      G_TYPE_BOOLEAN, 0);

  mimic::gst::add_pad_template(element_class, "sink", GST_PAD_SINK, MIMIC_SEQUENCE_CAPS);
  mimic::gst::add_pad_template(element_class, "src", GST_PAD_SRC, MIMIC_MARKERS_CAPS);
  gst_element_class_set_static_metadata(
      element_class, "LDA behaviour synthesis", "Filter/Generator",
      "Learns class statistics from labelled (or classified) behaviour sequences and synthesises "
      "behaviours, blends and the relative-trace choice as a marker stream",
      MIMIC_AUTHOR);
}

static void gst_lda_synth_init(GstLdaSynth* self) {
  using mimic::gst::pad_guard;
  Life::init(self);
  self->sinkpad = mimic::gst::add_pad(GST_ELEMENT(self), "sink",
                                      {.chain = pad_guard<chain, "chain">,
                                       .event = pad_guard<sink_event, "sink event">,
                                       .query = pad_guard<sink_query, "sink query">});
  self->srcpad = mimic::gst::add_pad(GST_ELEMENT(self), "src");
}
