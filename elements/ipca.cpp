// ipca: the on-line learning core (core/ipca.hpp) as an element (docs/elements.md, "ipca").
//
// An in-place GstBaseTransform on application/x-mimic-sequence: every sequence passes through
// unchanged, with a MimicClassificationMeta attached when it was classified. The MimicLabelMeta
// (the true label, when known) is never replaced by the prediction, so that downstream evaluators
// can score; the prediction is only in the classification meta and the "ipca-classification"
// message.
//
//   mode=train       labelled sequences are learned; unlabelled ones are classified (when anything
//                    is learned) but not learned.
//   mode=classify    every sequence is classified; nothing is learned.
//   mode=self-train  every sequence is classified and learned as the class found when the gate
//                    passes (IncrementalPca::self_train). The true label is NOT used for learning;
//                    it is only reported (true-label) so that the decision can be scored.
#include "core/ipca.hpp"

#include <gst/base/gstbasetransform.h>
#include <gst/gst.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "core/initial_set.hpp"
#include "core/ipca_stream.hpp"
#include "core/preparation.hpp"
#include "elements/checkpoint_pair.hpp"
#include "elements/element.hpp"
#include "elements/elements.hpp"
#include "elements/ipca_settings.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(ipca_debug);
#define GST_CAT_DEFAULT ipca_debug

namespace {

using Mode = mimic::IpcaMode;
using mimic::gst::ipca::make_config;
using mimic::gst::ipca::properties;
using mimic::gst::ipca::Settings;

// The streaming thread's, between start() and stop(): the policy (core/ipca_stream.hpp) and what
// the caps said.
struct State {
  std::optional<mimic::IpcaStream> stream;
  std::optional<mimic::Layout> layout;
  int frames = 0;
  GstSegment segment;
  State() { gst_segment_init(&segment, GST_FORMAT_TIME); }
};

}  // namespace

struct _GstIpca : mimic::gst::Instance<GstBaseTransform, State, Settings> {};
MIMIC_ELEMENT(GstIpca, gst_ipca, IPCA, GstBaseTransform, GST_TYPE_BASE_TRANSFORM, ipca, "ipca")

namespace {

double to_seconds(GstClockTime t) { return double(t) / double(GST_SECOND); }

// A refusal of core's IpcaStream as an element error; its kind says the domain and the code.
void post_problem(GstIpca* self, const mimic::IpcaProblem& p) {
  using K = mimic::IpcaProblem::Kind;
  GQuark domain = GST_RESOURCE_ERROR;
  gint code = GST_RESOURCE_ERROR_OPEN_WRITE;  // no_folder, locked
  if (p.kind == K::no_model) code = GST_RESOURCE_ERROR_NOT_FOUND;
  if (p.kind == K::unreadable) code = GST_RESOURCE_ERROR_READ;
  if (p.kind == K::bad_settings) domain = GST_LIBRARY_ERROR, code = GST_LIBRARY_ERROR_SETTINGS;
  if (p.kind == K::stream) domain = GST_CORE_ERROR, code = GST_CORE_ERROR_NEGOTIATION;
  GST_WARNING_OBJECT(self, "error: %s", p.message.c_str());
  gst_element_message_full(
      GST_ELEMENT(self), GST_MESSAGE_ERROR, domain, code, g_strdup(p.message.c_str()),
      p.detail.empty() ? nullptr : g_strdup(p.detail.c_str()), __FILE__, GST_FUNCTION, __LINE__);
}

// Saves the model as the next checkpoint (announced to the follower by announce_checkpoint).
bool save_model(GstIpca* self, mimic::IpcaStream& stream) {
  try {
    if (auto id = stream.save())
      GST_INFO_OBJECT(
          self,
          "saved the model (%" G_GUINT64_FORMAT " updates) to %s as checkpoint %" G_GUINT64_FORMAT,
          guint64(stream.model().updates()), stream.location().c_str(), guint64(id->generation));
    return true;
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, WRITE,
                      ("Could not save the model to \"%s\".", stream.location().c_str()),
                      ("%s", e.what()));
    return false;
  }
}

// After the buffers a checkpoint holds have gone downstream: tells the follower to save its state
// as the same checkpoint (a serialized event, so it comes after those buffers through a queue).
void announce_checkpoint(GstIpca* self, mimic::IpcaStream& stream) {
  if (auto id = stream.take_unannounced())
    gst_pad_push_event(GST_BASE_TRANSFORM_SRC_PAD(self),
                       mimic::gst::checkpoint_event({stream.leader(), *id}));
}

// lda-synth's query (elements/checkpoint_pair.hpp): when this element saves its
// model, it answers with the model's path and leads the pair from its next start.
gboolean ipca_query(GstBaseTransform* trans, GstPadDirection direction, GstQuery* query) {
  auto* self = GST_IPCA(trans);
  const GstStructure* q = GST_QUERY_TYPE(query) == GST_QUERY_CUSTOM && direction == GST_PAD_SRC
                              ? gst_query_get_structure(query)
                              : nullptr;
  if (q && gst_structure_has_name(q, mimic::gst::kCheckpointFollowerQuery)) {
    const char* follower = gst_structure_get_string(q, "follower");
    std::string location;
    {
      mimic::gst::ObjectLock lock(self);
      if (self->settings->mode != Mode::classify) location = self->settings->model_location;
      if (follower && !location.empty()) self->settings->follower = follower;
    }
    if (follower && !location.empty()) {
      gst_structure_set(gst_query_writable_structure(query), "leader", G_TYPE_STRING,
                        mimic::leader_path(location).c_str(), nullptr);
      return TRUE;
    }
  }
  return GST_BASE_TRANSFORM_CLASS(gst_ipca_parent_class)->query(trans, direction, query);
}

void post_growth(GstIpca* self, const mimic::GrowthEvent& g, const mimic::Config& cfg) {
  const char* crit = g.by_sample && g.by_total ? "either" : g.by_sample ? "sample" : "total";
  GstStructure* s =
      gst_structure_new("ipca-growth", "k-before", G_TYPE_INT, g.k_before, "k-after", G_TYPE_INT,
                        g.k_after, "criterion", G_TYPE_STRING, crit, "configured-criterion",
                        G_TYPE_STRING, mimic::to_string(cfg.criterion).c_str(), "error",
                        G_TYPE_DOUBLE, g.by_sample ? g.sample_error : g.total_error, "sample-error",
                        G_TYPE_DOUBLE, g.sample_error, "total-error", G_TYPE_DOUBLE, g.total_error,
                        "update", G_TYPE_UINT64, guint64(g.update), nullptr);
  mimic::gst::post_element_message(GST_ELEMENT(self), s);
}

void set_current_k(GstIpca* self, const mimic::IpcaStream& stream) {
  int before = 0, configured = 0;
  bool set = false;
  const int now = stream.model().k();
  {
    mimic::gst::ObjectLock lock(self);
    before = self->settings->current_k;
    configured = int(self->settings->k);
    set = self->settings->k_set;
    self->settings->current_k = now;
  }
  // k only grows, except once: the default k made the frame dimension on a smaller layout.
  if (!set && before == configured && now < before)
    GST_INFO_OBJECT(self, "k %d: the default k %d exceeds the frame dimension d = %zu", now,
                    configured, stream.model().dimension());
}

// The property k set explicitly (an explicit k above the frame dimension is refused).
void ipca_changed(GObject* object, const Settings& /*now*/, const char* name) {
  if (g_strcmp0(name, "k") != 0) return;
  mimic::gst::ObjectLock lock(object);
  GST_IPCA(object)->settings->k_set = true;
}

gboolean ipca_start(GstBaseTransform* trans) {
  auto* self = GST_IPCA(trans);
  Settings s;
  {
    mimic::gst::ObjectLock lock(self);
    self->settings->sequences = self->settings->classified = self->settings->learned = 0;
    s = *self->settings;
    self->settings->follower.clear();
  }
  const mimic::IpcaStart start{s.mode,          s.model_location,   make_config(s),
                               s.save_interval, s.initial_location, s.follower};
  // Whether the model exists: a symbolic-link loop or an unreadable folder is an error naming it.
  const auto exists = [](const std::string& path) {
    return mimic::gst::reading("model-location", path,
                               [&] { return std::filesystem::exists(path); });
  };
  mimic::IpcaProblem problem{};
  std::string rewound;
  auto stream = mimic::IpcaStream::open(start, exists, &problem, &rewound);
  if (!rewound.empty())
    GST_ELEMENT_WARNING(self, RESOURCE, READ, ("%s", rewound.c_str()), (nullptr));
  if (!stream) {
    post_problem(self, problem);
    return FALSE;
  }
  if (stream->loaded())
    GST_INFO_OBJECT(self, "loaded %s: k %d, %" G_GUINT64_FORMAT " updates",
                    s.model_location.c_str(), stream->model().k(),
                    guint64(stream->model().updates()));
  if (!s.initial_location.empty()) {
    // Read now, so that a bad file fails at start; learned once the caps say how the stream's
    // sequences are prepared.
    auto recordings = mimic::gst::reading("initial-location", s.initial_location, [&] {
      return mimic::read_initial_recordings(s.initial_location);
    });
    std::vector<mimic::LabelRange> ranges;
    if (!s.initial_ranges.empty())
      ranges = mimic::gst::reading("initial-ranges-location", s.initial_ranges,
                                   [&] { return mimic::read_label_ranges(s.initial_ranges); });
    GST_INFO_OBJECT(self, "initial-location %s: %zu recordings for the off-line start",
                    s.initial_location.c_str(), recordings.size());
    stream->set_initial(std::move(recordings), std::move(ranges));
  }
  const mimic::Config cfg = stream->model().config();
  stream->model().on_growth([self, cfg](const mimic::GrowthEvent& g) {
    GST_INFO_OBJECT(self, "eigenspace grew: k %d -> %d", g.k_before, g.k_after);
    if (mimic::gst::copy(self, self->settings->post_messages)) post_growth(self, g, cfg);
  });
  set_current_k(self, *stream);
  auto st = std::make_unique<State>();
  st->stream.emplace(std::move(*stream));
  Life::adopt(self, std::move(st));
  return TRUE;
}

// The paper's off-line start, made by IpcaStream::set_preparation: logged and posted.
void post_offline_start(GstIpca* self, const mimic::IpcaStream& stream,
                        const mimic::IpcaStream::OfflineStart& o) {
  const std::string& location = stream.initial_location();
  set_current_k(self, stream);
  GST_INFO_OBJECT(self, "off-line start from %s: %zu sequences of %zu classes (%zu runs refused)",
                  location.c_str(), o.sequences, o.per_class.size(), o.refused);
  if (!mimic::gst::copy(self, self->settings->post_messages)) return;
  GstStructure* classes = gst_structure_new_empty("classes");
  for (const auto& [label, n] : o.per_class)
    gst_structure_set(classes, label.c_str(), G_TYPE_UINT64, guint64(n), nullptr);
  GstStructure* s = gst_structure_new(
      "ipca-offline-start", "initial-location", G_TYPE_STRING, location.c_str(), "sequences",
      G_TYPE_UINT64, guint64(o.sequences), "refused", G_TYPE_UINT64, guint64(o.refused),
      "per-class", GST_TYPE_STRUCTURE, classes, "k", G_TYPE_INT, stream.model().k(), nullptr);
  gst_structure_free(classes);
  mimic::gst::post_element_message(GST_ELEMENT(self), s);
}

gboolean ipca_set_caps(GstBaseTransform* trans, GstCaps* incaps, GstCaps* /*outcaps*/) {
  auto* self = GST_IPCA(trans);
  State& st = *self->state;
  std::string why;
  auto layout = mimic::gst::layout_from_caps(incaps, &why);
  int frames = 0;
  const GstStructure* s = gst_caps_get_structure(incaps, 0);
  if (!layout || !gst_structure_get_int(s, "frames", &frames) || frames < 1) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("Unusable sequence caps."),
                      ("%s", layout ? "caps have no positive 'frames' field" : why.c_str()));
    return FALSE;
  }
  auto problem = st.stream->check_stream(*layout, frames);
  std::optional<mimic::PrepareConfig> prep;
  if (!problem) {
    try {
      prep = mimic::gst::preparation_from_caps(incaps, *layout);
    } catch (const std::exception& e) {
      GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("Unusable sequence caps."),
                        ("preparation: %s", e.what()));
      return FALSE;
    }
    problem = st.stream->set_preparation(prep);
  }
  if (problem) {
    post_problem(self, *problem);
    return FALSE;
  }
  st.layout = *layout;
  st.frames = frames;
  if (auto o = st.stream->take_offline_start()) post_offline_start(self, *st.stream, *o);
  return TRUE;
}

// "ipca-summary" at the end of the stream: what this run did, and the sequences it learned per
// class (`mimic run` ends with them: docs/pipelines.md, "The closing summary").
void post_summary(GstIpca* self, const mimic::IpcaStream& stream) {
  guint64 sequences, classified, learned;
  bool post;
  {
    mimic::gst::ObjectLock lock(self);
    sequences = self->settings->sequences;
    classified = self->settings->classified;
    learned = self->settings->learned;
    post = self->settings->post_messages;
  }
  if (!post) return;
  GstStructure* per = gst_structure_new_empty("learned");
  for (const auto& [label, n] : stream.learned_per_class())
    gst_structure_set(per, label.c_str(), G_TYPE_UINT64, guint64(n), nullptr);
  const mimic::IncrementalPca& m = stream.model();
  GstStructure* s = gst_structure_new(
      "ipca-summary", "mode", G_TYPE_STRING, mimic::to_string(stream.mode()), "sequences",
      G_TYPE_UINT64, sequences, "classified", G_TYPE_UINT64, classified, "learned", G_TYPE_UINT64,
      learned, "learned-per-class", GST_TYPE_STRUCTURE, per, "model-sequences", G_TYPE_UINT64,
      guint64(m.updates()), "model-classes", G_TYPE_UINT, guint(m.classes().size()),
      "model-location", G_TYPE_STRING, stream.location().c_str(), nullptr);
  gst_structure_free(per);
  mimic::gst::post_element_message(GST_ELEMENT(self), s);
}

gboolean ipca_sink_event(GstBaseTransform* trans, GstEvent* event) {
  auto* self = GST_IPCA(trans);
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_SEGMENT:
      if (self->state) {
        const GstSegment* seg = nullptr;
        gst_event_parse_segment(event, &seg);
        if (seg->format == GST_FORMAT_TIME) gst_segment_copy_into(seg, &self->state->segment);
      }
      break;
    case GST_EVENT_EOS:
      // Nothing is pending between sequences: the model is saved, what this run learned is
      // posted, and EOS goes on.
      if (self->state) {
        mimic::IpcaStream& stream = *self->state->stream;
        save_model(self, stream);
        announce_checkpoint(self, stream);
        post_summary(self, stream);
      }
      break;
    case GST_EVENT_FLUSH_STOP:
      // One buffer is one sequence: nothing is held, so a flush only resets the segment.
      if (self->state) gst_segment_init(&self->state->segment, GST_FORMAT_TIME);
      break;
    default:
      break;
  }
  return GST_BASE_TRANSFORM_CLASS(gst_ipca_parent_class)->sink_event(trans, event);
}

void post_classification(GstIpca* self, const State& st, GstBuffer* buf,
                         const mimic::Classification& c, const std::string& true_label,
                         bool learned) {
  GstStructure* s = mimic::gst::timed_structure("ipca-classification", st.segment,
                                                GST_BUFFER_PTS(buf), GST_BUFFER_DURATION(buf));
  gst_structure_set(s, "label", G_TYPE_STRING, c.label.c_str(), "distance", G_TYPE_DOUBLE,
                    c.distance, "margin", G_TYPE_DOUBLE, c.margin, "runner-up", G_TYPE_STRING,
                    c.runner_up.c_str(), "unknown", G_TYPE_BOOLEAN, gboolean(c.unknown),
                    "recon-error", G_TYPE_DOUBLE, c.recon_error, "recon-error-relative",
                    G_TYPE_DOUBLE, c.recon_error_relative, "learned", G_TYPE_BOOLEAN,
                    gboolean(learned), nullptr);
  if (!true_label.empty())
    gst_structure_set(s, "true-label", G_TYPE_STRING, true_label.c_str(), nullptr);
  mimic::gst::post_element_message(GST_ELEMENT(self), s);
}

GstFlowReturn ipca_transform_ip(GstBaseTransform* trans, GstBuffer* buf) {
  auto* self = GST_IPCA(trans);
  State& st = *self->state;
  announce_checkpoint(self, *st.stream);  // the sequences before this one are downstream
  if (!st.layout) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("No caps before the first sequence."), (nullptr));
    return GST_FLOW_NOT_NEGOTIATED;
  }
  mimic::Sequence seq;
  if (!mimic::gst::buffer_to_sequence(buf, *st.layout, st.frames, seq)) {
    GST_ELEMENT_ERROR(self, STREAM, DECODE, ("Sequence buffer of the wrong size."),
                      ("%zu bytes for %zu markers x %d dims x %d frames", gst_buffer_get_size(buf),
                       st.layout->size(), st.layout->dims(), st.frames));
    return GST_FLOW_ERROR;
  }
  if (GST_BUFFER_PTS_IS_VALID(buf)) {
    seq.t_begin = to_seconds(GST_BUFFER_PTS(buf));
    seq.t_end = seq.t_begin +
                (GST_BUFFER_DURATION_IS_VALID(buf) ? to_seconds(GST_BUFFER_DURATION(buf)) : 0);
  }
  Mode mode;
  mimic::Gate gate;
  bool post;
  {
    mimic::gst::ObjectLock lock(self);
    const Settings& s = *self->settings;
    mode = s.mode;
    gate = {s.gate_min_margin, s.gate_min_relative_margin, s.gate_max_distance};
    post = s.post_messages;
    ++self->settings->sequences;
  }
  const std::string true_label = seq.label;
  mimic::IpcaStream::Outcome o;
  try {
    o = st.stream->take(std::move(seq), mode, gate);
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(
        self, STREAM, FAILED, ("Could not learn or classify a sequence."),
        ("sequence at %" GST_TIME_FORMAT ": %s", GST_TIME_ARGS(GST_BUFFER_PTS(buf)), e.what()));
    return GST_FLOW_ERROR;
  }
  const std::optional<mimic::Classification>& cls = o.classification;
  {
    mimic::gst::ObjectLock lock(self);
    if (cls) ++self->settings->classified;
    if (o.learned) ++self->settings->learned;
  }
  set_current_k(self, *st.stream);
  if (cls) {
    mimic::gst::Classification meta;
    meta.label = cls->label;
    meta.distance = cls->distance;
    meta.margin = cls->margin;
    meta.unknown = cls->unknown;
    meta.learned = o.learned;
    mimic::gst::set_classification_meta(buf, meta);
    GST_LOG_OBJECT(self, "sequence %" GST_TIME_FORMAT ": '%s' (true '%s') distance %g margin %g%s",
                   GST_TIME_ARGS(GST_BUFFER_PTS(buf)), cls->label.c_str(), true_label.c_str(),
                   cls->distance, cls->margin, cls->unknown ? " unknown" : "");
    if (post) post_classification(self, st, buf, *cls, true_label, o.learned);
  }
  if (o.save_now && !save_model(self, *st.stream)) return GST_FLOW_ERROR;
  return GST_FLOW_OK;
}

}  // namespace

static void gst_ipca_class_init(GstIpcaClass* klass) {
  using mimic::gst::guard;
  auto* trans = GST_BASE_TRANSFORM_CLASS(klass);
  Life::class_init(
      klass,
      {&ipca_debug, "mimic incremental PCA learner/classifier", "Incremental PCA behaviour learner",
       "Filter/Analyzer/Metadata",
       "Learns eigen behaviours on-line (incremental PCA), classifies sequences, self-trains",
       MIMIC_SEQUENCE_CAPS, MIMIC_SEQUENCE_CAPS});
  Life::install(klass, properties(), nullptr, ipca_changed);
  trans->start = guard<ipca_start, "start">;
  trans->stop = guard<Life::stop<GstBaseTransform>, "stop">;
  trans->set_caps = guard<ipca_set_caps, "set_caps">;
  trans->sink_event = guard<ipca_sink_event, "sink event">;
  trans->query = guard<ipca_query, "query">;
  trans->transform_ip = guard<ipca_transform_ip, "transform_ip">;
  trans->passthrough_on_same_caps = FALSE;
}

static void gst_ipca_init(GstIpca* self) {
  Life::init(self);
  gst_base_transform_set_in_place(GST_BASE_TRANSFORM(self), TRUE);
  gst_base_transform_set_passthrough(GST_BASE_TRANSFORM(self), FALSE);
}
