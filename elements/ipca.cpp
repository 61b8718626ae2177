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

#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "core/error.hpp"
#include "elements/elements.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(ipca_debug);
#define GST_CAT_DEFAULT ipca_debug

namespace {

enum class Mode { train, classify, self_train };
enum class ThresholdForm { relative, absolute };

constexpr guint DEFAULT_K = 8;
constexpr guint DEFAULT_K_MAX = 0;
constexpr double DEFAULT_THRESHOLD = 0.05;
constexpr double DEFAULT_UNKNOWN = 10.0;
constexpr double DEFAULT_FORGETTING = 1.0;
constexpr guint DEFAULT_STORE = 0;
constexpr guint DEFAULT_SAVE_INTERVAL = 0;
constexpr double DEFAULT_GATE_MARGIN = 0.0;
constexpr double DEFAULT_GATE_REL_MARGIN = 0.0;
constexpr double DEFAULT_GATE_MAX_DISTANCE = G_MAXDOUBLE;
constexpr gboolean DEFAULT_POST_MESSAGES = TRUE;

enum {
  PROP_0,
  PROP_SPACE,
  PROP_METHOD,
  PROP_K,
  PROP_K_MAX,
  PROP_CRITERION,
  PROP_SAMPLE_THRESHOLD,
  PROP_TOTAL_THRESHOLD,
  PROP_THRESHOLD_FORM,
  PROP_MODE,
  PROP_MODEL_LOCATION,
  PROP_SAVE_INTERVAL,
  PROP_CLASSIFY_BY,
  PROP_STORE_PER_CLASS,
  PROP_UNKNOWN_THRESHOLD,
  PROP_GATE_MIN_MARGIN,
  PROP_GATE_MIN_RELATIVE_MARGIN,
  PROP_GATE_MAX_DISTANCE,
  PROP_FORGETTING,
  PROP_POST_MESSAGES,
  PROP_SEQUENCES,
  PROP_CLASSIFIED,
  PROP_LEARNED,
  PROP_CURRENT_K,
};

struct Settings {
  mimic::SampleSpace space = mimic::SampleSpace::kSpatial;
  mimic::Method method = mimic::Method::nonincremental_online;
  guint k = DEFAULT_K;
  guint k_max = DEFAULT_K_MAX;
  mimic::Criterion criterion = mimic::Criterion::sample;
  double sample_threshold = DEFAULT_THRESHOLD;
  double total_threshold = DEFAULT_THRESHOLD;
  ThresholdForm form = ThresholdForm::relative;
  Mode mode = Mode::train;
  std::string model_location;
  guint save_interval = DEFAULT_SAVE_INTERVAL;
  mimic::ClassifyBy classify_by = mimic::ClassifyBy::class_mean;
  guint store_per_class = DEFAULT_STORE;
  double unknown = DEFAULT_UNKNOWN;
  double gate_min_margin = DEFAULT_GATE_MARGIN;
  double gate_min_relative_margin = DEFAULT_GATE_REL_MARGIN;
  double gate_max_distance = DEFAULT_GATE_MAX_DISTANCE;
  double forgetting = DEFAULT_FORGETTING;
  bool post_messages = DEFAULT_POST_MESSAGES;
};

struct State {
  std::optional<mimic::IncrementalPca> model;
  bool loaded = false;  // from model-location
  std::string location;
  guint save_interval = 0;
  std::optional<mimic::Layout> layout;
  int frames = 0;
  std::uint64_t since_save = 0;
  bool changed = false;  // learned anything since the load or the last save
  GstSegment segment;
  State() { gst_segment_init(&segment, GST_FORMAT_TIME); }
};

}  // namespace

struct GstIpca {
  GstBaseTransform parent;
  Settings* settings;                      // object lock
  State* state;                            // streaming thread (and start/stop)
  guint64 sequences, classified, learned;  // object lock
  gint current_k;                          // object lock
};

struct GstIpcaClass {
  GstBaseTransformClass parent_class;
};

G_DEFINE_TYPE(GstIpca, gst_ipca, GST_TYPE_BASE_TRANSFORM)
GST_ELEMENT_REGISTER_DEFINE(ipca, "ipca", GST_RANK_NONE, gst_ipca_get_type())

namespace {

GstStaticPadTemplate sink_template = GST_STATIC_PAD_TEMPLATE(
    "sink", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS("application/x-mimic-sequence"));
GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS("application/x-mimic-sequence"));

template <std::size_t N>
GType register_enum(const char* name, const GEnumValue (&values)[N], GType* type) {
  if (g_once_init_enter(type)) g_once_init_leave(type, g_enum_register_static(name, values));
  return *type;
}

GType space_type() {
  static GType t = 0;
  static const GEnumValue v[] = {
      {int(mimic::SampleSpace::kSpatial), "X_i as a (dims*l) x q matrix (the paper's form)",
       "spatial"},
      {int(mimic::SampleSpace::kSpatiotemporal), "vec(X_i), dims*l*q values", "spatiotemporal"},
      {0, nullptr, nullptr}};
  return register_enum("GstIpcaSpace", v, &t);
}

GType method_type() {
  static GType t = 0;
  static const GEnumValue v[] = {
      {int(mimic::Method::new_training), "Eigenspace frozen after the initial training",
       "new-training"},
      {int(mimic::Method::nonincremental_online), "On-line, k fixed", "nonincremental-online"},
      {int(mimic::Method::incremental_online), "On-line, k grown by the criterion",
       "incremental-online"},
      {int(mimic::Method::nonincremental_offline), "Batch PCA over all samples, k fixed",
       "nonincremental-offline"},
      {int(mimic::Method::incremental_offline), "Batch PCA over all samples, k grown",
       "incremental-offline"},
      {0, nullptr, nullptr}};
  return register_enum("GstIpcaMethod", v, &t);
}

GType criterion_type() {
  static GType t = 0;
  static const GEnumValue v[] = {
      {int(mimic::Criterion::none), "Never grow k", "none"},
      {int(mimic::Criterion::sample), "Criterion 1: the new sample's reconstruction error",
       "sample"},
      {int(mimic::Criterion::total), "Criterion 2: the total reconstruction error", "total"},
      {int(mimic::Criterion::either), "Criterion 1 or criterion 2", "either"},
      {0, nullptr, nullptr}};
  return register_enum("GstIpcaCriterion", v, &t);
}

GType form_type() {
  static GType t = 0;
  static const GEnumValue v[] = {
      {int(ThresholdForm::relative), "Fractions of the corresponding totals", "relative"},
      {int(ThresholdForm::absolute), "Squared Frobenius norms (data units squared)", "absolute"},
      {0, nullptr, nullptr}};
  return register_enum("GstIpcaThresholdForm", v, &t);
}

GType mode_type() {
  static GType t = 0;
  static const GEnumValue v[] = {
      {int(Mode::train), "Learn labelled sequences (unlabelled ones are only classified)", "train"},
      {int(Mode::classify), "Classify every sequence, learn nothing", "classify"},
      {int(Mode::self_train), "Classify, and learn as the class found when the gate passes",
       "self-train"},
      {0, nullptr, nullptr}};
  return register_enum("GstIpcaMode", v, &t);
}

GType classify_by_type() {
  static GType t = 0;
  static const GEnumValue v[] = {
      {int(mimic::ClassifyBy::class_mean), "Nearest class mean in the eigenspace", "class-mean"},
      {int(mimic::ClassifyBy::nearest_neighbour),
       "Nearest stored sample of a class (needs store-per-class)", "nearest-neighbour"},
      {0, nullptr, nullptr}};
  return register_enum("GstIpcaClassifyBy", v, &t);
}

mimic::Config make_config(const Settings& s) {
  mimic::Config c;
  c.space = s.space;
  c.method = s.method;
  c.k = int(s.k);
  c.k_max = int(s.k_max);
  c.criterion = s.criterion;
  const bool rel = s.form == ThresholdForm::relative;
  c.sample_threshold = {s.sample_threshold, rel};
  c.total_threshold = {s.total_threshold, rel};
  c.forgetting = s.forgetting;
  c.store_per_class = s.store_per_class;
  c.classify_by = s.classify_by;
  c.unknown = {s.unknown, true};
  return c;
}

double to_seconds(GstClockTime t) { return double(t) / double(GST_SECOND); }

bool save_model(GstIpca* self, State& st) {
  if (st.location.empty() || !st.model || !st.changed) return true;
  try {
    st.model->save(st.location);
    st.since_save = 0;
    st.changed = false;
    GST_INFO_OBJECT(self, "saved the model (%" G_GUINT64_FORMAT " updates) to %s",
                    guint64(st.model->updates()), st.location.c_str());
    return true;
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, WRITE,
                      ("Could not save the model to \"%s\".", st.location.c_str()),
                      ("%s", e.what()));
    return false;
  }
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
  gst_element_post_message(GST_ELEMENT(self), gst_message_new_element(GST_OBJECT(self), s));
}

gboolean ipca_start(GstBaseTransform* trans) {
  auto* self = reinterpret_cast<GstIpca*>(trans);
  GST_OBJECT_LOCK(self);
  const Settings s = *self->settings;
  self->sequences = self->classified = self->learned = 0;
  GST_OBJECT_UNLOCK(self);
  auto st = std::make_unique<State>();
  st->location = s.model_location;
  st->save_interval = s.save_interval;
  try {
    if (!s.model_location.empty() && std::filesystem::exists(s.model_location)) {
      st->model.emplace(mimic::IncrementalPca::load(s.model_location));
      st->loaded = true;
      GST_INFO_OBJECT(self, "loaded %s: k %d, %" G_GUINT64_FORMAT " updates",
                      s.model_location.c_str(), st->model->k(), guint64(st->model->updates()));
    } else {
      st->model.emplace(make_config(s));
    }
  } catch (const std::exception& e) {
    if (st->loaded || (!s.model_location.empty() && std::filesystem::exists(s.model_location)))
      GST_ELEMENT_ERROR(self, RESOURCE, READ,
                        ("Could not load the model \"%s\".", s.model_location.c_str()),
                        ("%s", e.what()));
    else
      GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("Invalid ipca settings: %s", e.what()),
                        (nullptr));
    return FALSE;
  }
  const mimic::Config cfg = st->model->config();
  st->model->on_growth([self, cfg](const mimic::GrowthEvent& g) {
    GST_INFO_OBJECT(self, "eigenspace grew: k %d -> %d", g.k_before, g.k_after);
    GST_OBJECT_LOCK(self);
    const bool post = self->settings->post_messages;
    GST_OBJECT_UNLOCK(self);
    if (post) post_growth(self, g, cfg);
  });
  GST_OBJECT_LOCK(self);
  self->current_k = st->model->k();
  GST_OBJECT_UNLOCK(self);
  delete self->state;
  self->state = st.release();
  return TRUE;
}

gboolean ipca_stop(GstBaseTransform* trans) {
  auto* self = reinterpret_cast<GstIpca*>(trans);
  delete self->state;
  self->state = nullptr;
  return TRUE;
}

gboolean ipca_set_caps(GstBaseTransform* trans, GstCaps* incaps, GstCaps* /*outcaps*/) {
  auto* self = reinterpret_cast<GstIpca*>(trans);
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
  const mimic::IncrementalPca& m = *st.model;
  if (m.frames() > 0) {
    const mimic::Layout& ml = m.layout();
    const bool layout_known = ml.size() > 0;
    const bool same_layout = !layout_known || (ml.names_string() == layout->names_string() &&
                                               ml.dims() == layout->dims());
    if (!same_layout || std::size_t(frames) != m.frames()) {
      const std::string src = st.loaded ? "the model \"" + st.location + "\"" : "the model";
      GST_ELEMENT_ERROR(
          self, CORE, NEGOTIATION, ("Input sequences do not match %s.", src.c_str()),
          ("input: markers=%s dims=%d frames=%d; model: markers=%s dims=%d frames=%zu",
           layout->names_string().c_str(), layout->dims(), frames,
           layout_known ? ml.names_string().c_str() : "?", layout_known ? ml.dims() : 0,
           m.frames()));
      return FALSE;
    }
  }
  if (m.frames() == 0) {  // nothing learned yet: this stream's layout is the model's
    try {
      st.model->set_layout(*layout);
    } catch (const std::exception& e) {
      GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("Input sequences do not match the model."),
                        ("%s", e.what()));
      return FALSE;
    }
  }
  st.layout = *layout;
  st.frames = frames;
  return TRUE;
}

gboolean ipca_sink_event(GstBaseTransform* trans, GstEvent* event) {
  auto* self = reinterpret_cast<GstIpca*>(trans);
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_SEGMENT:
      if (self->state) {
        const GstSegment* seg = nullptr;
        gst_event_parse_segment(event, &seg);
        if (seg->format == GST_FORMAT_TIME) gst_segment_copy_into(seg, &self->state->segment);
      }
      break;
    case GST_EVENT_EOS:
      // Nothing is pending between sequences: the model is saved and EOS goes on.
      if (self->state) save_model(self, *self->state);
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
  const GstClockTime pts = GST_BUFFER_PTS(buf);
  const GstClockTime dur = GST_BUFFER_DURATION(buf);
  const GstClockTime stream = gst_segment_to_stream_time(&st.segment, GST_FORMAT_TIME, pts);
  const GstClockTime running = gst_segment_to_running_time(&st.segment, GST_FORMAT_TIME, pts);
  GstStructure* s = gst_structure_new(
      "ipca-classification", "label", G_TYPE_STRING, c.label.c_str(), "distance", G_TYPE_DOUBLE,
      c.distance, "margin", G_TYPE_DOUBLE, c.margin, "runner-up", G_TYPE_STRING,
      c.runner_up.c_str(), "unknown", G_TYPE_BOOLEAN, gboolean(c.unknown), "recon-error",
      G_TYPE_DOUBLE, c.recon_error, "recon-error-relative", G_TYPE_DOUBLE, c.recon_error_relative,
      "learned", G_TYPE_BOOLEAN, gboolean(learned), "timestamp", G_TYPE_UINT64, guint64(pts),
      "stream-time", G_TYPE_UINT64, guint64(stream), "running-time", G_TYPE_UINT64,
      guint64(running), "duration", G_TYPE_UINT64, guint64(dur), nullptr);
  if (!true_label.empty())
    gst_structure_set(s, "true-label", G_TYPE_STRING, true_label.c_str(), nullptr);
  gst_element_post_message(GST_ELEMENT(self), gst_message_new_element(GST_OBJECT(self), s));
}

GstFlowReturn ipca_transform_ip(GstBaseTransform* trans, GstBuffer* buf) {
  auto* self = reinterpret_cast<GstIpca*>(trans);
  State& st = *self->state;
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
  GST_OBJECT_LOCK(self);
  const Mode mode = self->settings->mode;
  const mimic::Gate gate{self->settings->gate_min_margin, self->settings->gate_min_relative_margin,
                         self->settings->gate_max_distance};
  const bool post = self->settings->post_messages;
  ++self->sequences;
  GST_OBJECT_UNLOCK(self);

  mimic::IncrementalPca& m = *st.model;
  const std::string true_label = seq.label;
  std::optional<mimic::Classification> cls;
  bool learned = false;
  try {
    if (mode != Mode::train && m.config().method == mimic::Method::new_training && !m.frozen() &&
        m.updates() > 0)
      m.freeze();
    if (mode == Mode::train) {
      if (!seq.label.empty()) {
        m.update(seq);
        learned = true;
      } else if (!m.classes().empty()) {
        cls = m.classify(seq);
      }
    } else if (mode == Mode::classify) {
      seq.label.clear();
      cls = m.classify(seq);
    } else {
      seq.label.clear();  // the true label is never learned from in self-training
      if (m.updates() == 0) {
        cls = m.classify(seq);
      } else {
        mimic::SelfTrainResult r = m.self_train(seq, gate);
        cls = r.classification;
        learned = r.accepted;
      }
    }
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(
        self, STREAM, FAILED, ("Could not learn or classify a sequence."),
        ("sequence at %" GST_TIME_FORMAT ": %s", GST_TIME_ARGS(GST_BUFFER_PTS(buf)), e.what()));
    return GST_FLOW_ERROR;
  }
  GST_OBJECT_LOCK(self);
  if (cls) ++self->classified;
  if (learned) ++self->learned;
  self->current_k = m.k();
  GST_OBJECT_UNLOCK(self);
  if (cls) {
    mimic::gst::Classification meta;
    meta.label = cls->label;
    meta.distance = cls->distance;
    meta.margin = cls->margin;
    meta.unknown = cls->unknown;
    meta.learned = learned;
    mimic::gst::set_classification_meta(buf, meta);
    GST_LOG_OBJECT(self, "sequence %" GST_TIME_FORMAT ": '%s' (true '%s') distance %g margin %g%s",
                   GST_TIME_ARGS(GST_BUFFER_PTS(buf)), cls->label.c_str(), true_label.c_str(),
                   cls->distance, cls->margin, cls->unknown ? " unknown" : "");
    if (post) post_classification(self, st, buf, *cls, true_label, learned);
  }
  if (learned) st.changed = true;
  if (learned && st.save_interval > 0 && ++st.since_save >= st.save_interval &&
      !save_model(self, st))
    return GST_FLOW_ERROR;
  return GST_FLOW_OK;
}

void ipca_set_property(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  auto* self = reinterpret_cast<GstIpca*>(object);
  GST_OBJECT_LOCK(self);
  Settings& s = *self->settings;
  switch (id) {
    case PROP_SPACE:
      s.space = mimic::SampleSpace(g_value_get_enum(value));
      break;
    case PROP_METHOD:
      s.method = mimic::Method(g_value_get_enum(value));
      break;
    case PROP_K:
      s.k = g_value_get_uint(value);
      break;
    case PROP_K_MAX:
      s.k_max = g_value_get_uint(value);
      break;
    case PROP_CRITERION:
      s.criterion = mimic::Criterion(g_value_get_enum(value));
      break;
    case PROP_SAMPLE_THRESHOLD:
      s.sample_threshold = g_value_get_double(value);
      break;
    case PROP_TOTAL_THRESHOLD:
      s.total_threshold = g_value_get_double(value);
      break;
    case PROP_THRESHOLD_FORM:
      s.form = ThresholdForm(g_value_get_enum(value));
      break;
    case PROP_MODE:
      s.mode = Mode(g_value_get_enum(value));
      break;
    case PROP_MODEL_LOCATION: {
      const gchar* v = g_value_get_string(value);
      s.model_location = v ? v : "";
      break;
    }
    case PROP_SAVE_INTERVAL:
      s.save_interval = g_value_get_uint(value);
      break;
    case PROP_CLASSIFY_BY:
      s.classify_by = mimic::ClassifyBy(g_value_get_enum(value));
      break;
    case PROP_STORE_PER_CLASS:
      s.store_per_class = g_value_get_uint(value);
      break;
    case PROP_UNKNOWN_THRESHOLD:
      s.unknown = g_value_get_double(value);
      break;
    case PROP_GATE_MIN_MARGIN:
      s.gate_min_margin = g_value_get_double(value);
      break;
    case PROP_GATE_MIN_RELATIVE_MARGIN:
      s.gate_min_relative_margin = g_value_get_double(value);
      break;
    case PROP_GATE_MAX_DISTANCE:
      s.gate_max_distance = g_value_get_double(value);
      break;
    case PROP_FORGETTING:
      s.forgetting = g_value_get_double(value);
      break;
    case PROP_POST_MESSAGES:
      s.post_messages = g_value_get_boolean(value);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
      break;
  }
  GST_OBJECT_UNLOCK(self);
}

void ipca_get_property(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  auto* self = reinterpret_cast<GstIpca*>(object);
  GST_OBJECT_LOCK(self);
  const Settings& s = *self->settings;
  switch (id) {
    case PROP_SPACE:
      g_value_set_enum(value, int(s.space));
      break;
    case PROP_METHOD:
      g_value_set_enum(value, int(s.method));
      break;
    case PROP_K:
      g_value_set_uint(value, s.k);
      break;
    case PROP_K_MAX:
      g_value_set_uint(value, s.k_max);
      break;
    case PROP_CRITERION:
      g_value_set_enum(value, int(s.criterion));
      break;
    case PROP_SAMPLE_THRESHOLD:
      g_value_set_double(value, s.sample_threshold);
      break;
    case PROP_TOTAL_THRESHOLD:
      g_value_set_double(value, s.total_threshold);
      break;
    case PROP_THRESHOLD_FORM:
      g_value_set_enum(value, int(s.form));
      break;
    case PROP_MODE:
      g_value_set_enum(value, int(s.mode));
      break;
    case PROP_MODEL_LOCATION:
      g_value_set_string(value, s.model_location.empty() ? nullptr : s.model_location.c_str());
      break;
    case PROP_SAVE_INTERVAL:
      g_value_set_uint(value, s.save_interval);
      break;
    case PROP_CLASSIFY_BY:
      g_value_set_enum(value, int(s.classify_by));
      break;
    case PROP_STORE_PER_CLASS:
      g_value_set_uint(value, s.store_per_class);
      break;
    case PROP_UNKNOWN_THRESHOLD:
      g_value_set_double(value, s.unknown);
      break;
    case PROP_GATE_MIN_MARGIN:
      g_value_set_double(value, s.gate_min_margin);
      break;
    case PROP_GATE_MIN_RELATIVE_MARGIN:
      g_value_set_double(value, s.gate_min_relative_margin);
      break;
    case PROP_GATE_MAX_DISTANCE:
      g_value_set_double(value, s.gate_max_distance);
      break;
    case PROP_FORGETTING:
      g_value_set_double(value, s.forgetting);
      break;
    case PROP_POST_MESSAGES:
      g_value_set_boolean(value, s.post_messages);
      break;
    case PROP_SEQUENCES:
      g_value_set_uint64(value, self->sequences);
      break;
    case PROP_CLASSIFIED:
      g_value_set_uint64(value, self->classified);
      break;
    case PROP_LEARNED:
      g_value_set_uint64(value, self->learned);
      break;
    case PROP_CURRENT_K:
      g_value_set_int(value, self->current_k);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
      break;
  }
  GST_OBJECT_UNLOCK(self);
}

void ipca_finalize(GObject* object) {
  auto* self = reinterpret_cast<GstIpca*>(object);
  delete self->state;
  delete self->settings;
  G_OBJECT_CLASS(gst_ipca_parent_class)->finalize(object);
}

}  // namespace

static void gst_ipca_class_init(GstIpcaClass* klass) {
  GST_DEBUG_CATEGORY_INIT(ipca_debug, "ipca", 0, "mimic incremental PCA learner/classifier");
  auto* gobject = G_OBJECT_CLASS(klass);
  auto* element = GST_ELEMENT_CLASS(klass);
  auto* trans = GST_BASE_TRANSFORM_CLASS(klass);
  gobject->set_property = ipca_set_property;
  gobject->get_property = ipca_get_property;
  gobject->finalize = ipca_finalize;

  constexpr auto RW = GParamFlags(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS);
  constexpr auto READY = GParamFlags(RW | GST_PARAM_MUTABLE_READY);
  constexpr auto PLAYING = GParamFlags(RW | GST_PARAM_MUTABLE_PLAYING);
  constexpr auto RO = GParamFlags(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS);

  g_object_class_install_property(
      gobject, PROP_SPACE,
      g_param_spec_enum("space", "Sample space", "How a sequence X_i is seen", space_type(),
                        int(mimic::SampleSpace::kSpatial), READY));
  g_object_class_install_property(
      gobject, PROP_METHOD,
      g_param_spec_enum("method", "Method", "Which of the paper's five methods learns",
                        method_type(), int(mimic::Method::nonincremental_online), READY));
  g_object_class_install_property(
      gobject, PROP_K,
      g_param_spec_uint("k", "k",
                        "Eigen behaviours used (the initial k for the incremental methods)", 1,
                        4096, DEFAULT_K, READY));
  g_object_class_install_property(
      gobject, PROP_K_MAX,
      g_param_spec_uint("k-max", "Maximum k",
                        "Ceiling for growth (0: the dimension, or k for the truncated solver)", 0,
                        1u << 20, DEFAULT_K_MAX, READY));
  g_object_class_install_property(
      gobject, PROP_CRITERION,
      g_param_spec_enum("criterion", "Growth criterion",
                        "When the incremental methods grow k to k + 1", criterion_type(),
                        int(mimic::Criterion::sample), READY));
  g_object_class_install_property(
      gobject, PROP_SAMPLE_THRESHOLD,
      g_param_spec_double("sample-threshold", "Criterion 1 threshold",
                          "Grow when the new sample's reconstruction error exceeds this", 0,
                          G_MAXDOUBLE, DEFAULT_THRESHOLD, READY));
  g_object_class_install_property(
      gobject, PROP_TOTAL_THRESHOLD,
      g_param_spec_double("total-threshold", "Criterion 2 threshold",
                          "Grow when the total reconstruction error exceeds this", 0, G_MAXDOUBLE,
                          DEFAULT_THRESHOLD, READY));
  g_object_class_install_property(
      gobject, PROP_THRESHOLD_FORM,
      g_param_spec_enum("threshold-form", "Threshold form",
                        "relative: fractions of the sample's squared distance from the mean "
                        "(criterion 1) or of the scatter's trace (criterion 2); absolute: squared "
                        "norms",
                        form_type(), int(ThresholdForm::relative), READY));
  g_object_class_install_property(
      gobject, PROP_MODE,
      g_param_spec_enum("mode", "Mode", "What is done with each sequence", mode_type(),
                        int(Mode::train), PLAYING));
  g_object_class_install_property(
      gobject, PROP_MODEL_LOCATION,
      g_param_spec_string("model-location", "Model location",
                          "Model file: loaded at start when it exists (its configuration then "
                          "wins over the properties), saved atomically at EOS and every "
                          "save-interval updates; none when unset",
                          nullptr, READY));
  g_object_class_install_property(
      gobject, PROP_SAVE_INTERVAL,
      g_param_spec_uint("save-interval", "Save interval",
                        "Also save the model after every this many learned sequences (0: only "
                        "at EOS)",
                        0, G_MAXUINT, DEFAULT_SAVE_INTERVAL, READY));
  g_object_class_install_property(
      gobject, PROP_CLASSIFY_BY,
      g_param_spec_enum("classify-by", "Classify by", "How the nearest behaviour is found",
                        classify_by_type(), int(mimic::ClassifyBy::class_mean), READY));
  g_object_class_install_property(
      gobject, PROP_STORE_PER_CLASS,
      g_param_spec_uint("store-per-class", "Store per class",
                        "Samples kept per class for nearest-neighbour classification", 0, 1u << 20,
                        DEFAULT_STORE, READY));
  g_object_class_install_property(
      gobject, PROP_UNKNOWN_THRESHOLD,
      g_param_spec_double("unknown-threshold", "Unknown threshold",
                          "A sequence is unknown when its reconstruction error exceeds this many "
                          "times the mean of the learned samples (0: never)",
                          0, G_MAXDOUBLE, DEFAULT_UNKNOWN, READY));
  g_object_class_install_property(
      gobject, PROP_GATE_MIN_MARGIN,
      g_param_spec_double("gate-min-margin", "Gate: minimum margin",
                          "Self-training learns a sequence only when its margin over the "
                          "runner-up is at least this",
                          0, G_MAXDOUBLE, DEFAULT_GATE_MARGIN, PLAYING));
  g_object_class_install_property(
      gobject, PROP_GATE_MIN_RELATIVE_MARGIN,
      g_param_spec_double("gate-min-relative-margin", "Gate: minimum relative margin",
                          "Self-training: minimum margin / runner-up distance", 0, 1,
                          DEFAULT_GATE_REL_MARGIN, PLAYING));
  g_object_class_install_property(
      gobject, PROP_GATE_MAX_DISTANCE,
      g_param_spec_double("gate-max-distance", "Gate: maximum distance",
                          "Self-training: maximum eigenspace distance to the class found", 0,
                          G_MAXDOUBLE, DEFAULT_GATE_MAX_DISTANCE, PLAYING));
  g_object_class_install_property(
      gobject, PROP_FORGETTING,
      g_param_spec_double("forgetting", "Forgetting",
                          "Old statistics are multiplied by this at each update (1: none)", 1e-6, 1,
                          DEFAULT_FORGETTING, READY));
  g_object_class_install_property(
      gobject, PROP_POST_MESSAGES,
      g_param_spec_boolean("post-messages", "Post messages",
                           "Post ipca-classification and ipca-growth element messages",
                           DEFAULT_POST_MESSAGES, PLAYING));
  g_object_class_install_property(
      gobject, PROP_SEQUENCES,
      g_param_spec_uint64("sequences", "Sequences", "Sequences received", 0, G_MAXUINT64, 0, RO));
  g_object_class_install_property(
      gobject, PROP_CLASSIFIED,
      g_param_spec_uint64("classified", "Classified", "Sequences classified", 0, G_MAXUINT64, 0,
                          RO));
  g_object_class_install_property(
      gobject, PROP_LEARNED,
      g_param_spec_uint64("learned", "Learned", "Sequences learned", 0, G_MAXUINT64, 0, RO));
  g_object_class_install_property(
      gobject, PROP_CURRENT_K,
      g_param_spec_int("current-k", "Current k", "Eigen behaviours in use now", 0, G_MAXINT, 0,
                       RO));

  for (GType t : {space_type(), method_type(), criterion_type(), form_type(), mode_type(),
                  classify_by_type()})
    gst_type_mark_as_plugin_api(t, GstPluginAPIFlags(0));

  gst_element_class_add_static_pad_template(element, &sink_template);
  gst_element_class_add_static_pad_template(element, &src_template);
  gst_element_class_set_static_metadata(
      element, "Incremental PCA behaviour learner", "Filter/Analyzer",
      "Learns eigen behaviours on-line (incremental PCA), classifies sequences, self-trains",
      "mimic maintainers");
  trans->start = ipca_start;
  trans->stop = ipca_stop;
  trans->set_caps = ipca_set_caps;
  trans->sink_event = ipca_sink_event;
  trans->transform_ip = ipca_transform_ip;
  trans->passthrough_on_same_caps = FALSE;
}

static void gst_ipca_init(GstIpca* self) {
  self->settings = new Settings();
  self->state = nullptr;
  self->sequences = self->classified = self->learned = 0;
  self->current_k = 0;
  gst_base_transform_set_in_place(GST_BASE_TRANSFORM(self), TRUE);
  gst_base_transform_set_passthrough(GST_BASE_TRANSFORM(self), FALSE);
}
