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
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "core/base/checkpoint.hpp"
#include "core/defaults.hpp"
#include "core/error.hpp"
#include "core/initial_set.hpp"
#include "core/preparation.hpp"
#include "elements/checkpoint_pair.hpp"
#include "elements/element.hpp"
#include "elements/elements.hpp"
#include "elements/enums.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(ipca_debug);
#define GST_CAT_DEFAULT ipca_debug

namespace {

enum class Mode { train, classify, self_train };
enum class ThresholdForm { relative, absolute };

using mimic::gst::Mutable;

// The defaults of recognition (core/defaults.hpp), the ones `mimic eval` and `mimic reproduce` use:
// the properties' defaults, and the model's configuration beyond its properties.
const mimic::Config& defaults() {
  static const mimic::Config c = mimic::default_model_config();
  return c;
}
const mimic::Gate& default_gate() {
  static const mimic::Gate g = mimic::default_gate();
  return g;
}

// Properties (the object lock); the counters at the end are written by the streaming thread.
struct Settings {
  mimic::SampleSpace space = defaults().space;
  mimic::Method method = defaults().method;
  guint k = guint(defaults().k);
  guint k_max = guint(defaults().k_max);
  mimic::Criterion criterion = defaults().criterion;
  double sample_threshold = defaults().sample_threshold.value;
  double total_threshold = defaults().total_threshold.value;
  ThresholdForm form =
      defaults().sample_threshold.relative ? ThresholdForm::relative : ThresholdForm::absolute;
  Mode mode = Mode::train;
  std::string model_location;
  std::string initial_location;  // the off-line start's labelled recordings
  std::string initial_ranges;    // their labels, when the frames carry none
  guint save_interval = 0;
  mimic::ClassifyBy classify_by = defaults().classify_by;
  guint store_per_class = guint(defaults().store_per_class);
  double warp_window = defaults().warp.window;
  double warp_velocity = defaults().warp.velocity;
  double mirror = defaults().warp.mirror;
  double unknown = defaults().unknown.value;
  double unknown_distance = defaults().unknown_distance.value;
  double gate_min_margin = default_gate().min_margin;
  double gate_min_relative_margin = default_gate().min_relative_margin;
  double gate_max_distance = default_gate().max_distance;
  double forgetting = defaults().forgetting;
  bool post_messages = true;
  guint64 sequences = 0, classified = 0, learned = 0;  // since the last start
  gint current_k = 0;
  // lda-synth's state file, when one downstream follows the model's checkpoints (its query
  // before this element starts); taken by the next start.
  std::string follower;
};

// The streaming thread's, between start() and stop().
struct State {
  std::optional<mimic::IncrementalPca> model;
  bool loaded = false;  // from model-location
  std::string location;
  guint save_interval = 0;
  std::optional<mimic::Layout> layout;
  int frames = 0;
  std::uint64_t since_save = 0;
  // Sequences learned in this run, per class (the ipca-summary message at EOS).
  std::map<std::string, std::uint64_t> learned_per_class;
  Mode mode = Mode::train;
  bool changed = false;  // learned anything since the load or the last save
  // initial-location, read at start; learned by the off-line start once the caps say how the
  // stream's sequences are prepared.
  std::vector<mimic::MarkerFile> initial;
  std::vector<mimic::LabelRange> initial_ranges;
  std::string initial_location;
  // model-location's writer lock (from start to stop: a second writer is refused) and the
  // numbering of its checkpoints. With a follower (lda-synth's state), each checkpoint names it
  // and is announced downstream after the sequences it holds, so that the follower saves the same
  // checkpoint (elements/checkpoint_pair.hpp).
  std::optional<mimic::CheckpointFile> file;
  std::string leader;                         // model-location, absolute
  std::string follower;                       // "" when none follows
  std::optional<mimic::CheckpointId> unsent;  // saved, not yet announced
  GstSegment segment;
  State() { gst_segment_init(&segment, GST_FORMAT_TIME); }
};

}  // namespace

#define GST_TYPE_IPCA (gst_ipca_get_type())
G_DECLARE_FINAL_TYPE(GstIpca, gst_ipca, GST, IPCA, GstBaseTransform)

struct _GstIpca {
  GstBaseTransform parent;
  Settings* settings;  // the object lock
  State* state;        // the streaming thread
};

G_DEFINE_TYPE(GstIpca, gst_ipca, GST_TYPE_BASE_TRANSFORM)
GST_ELEMENT_REGISTER_DEFINE_WITH_CODE(ipca, "ipca", GST_RANK_NONE, GST_TYPE_IPCA,
                                      mimic::gst::register_metas())
using Life = mimic::gst::Lifecycle<GstIpca>;

namespace {

GType method_type() {
  using M = mimic::Method;
  static const GType t = mimic::gst::enum_type<M>(
      "GstIpcaMethod",
      {{M::new_training, "new-training", "Eigenspace frozen after the initial training"},
       {M::nonincremental_online, "nonincremental-online", "On-line, k fixed"},
       {M::incremental_online, "incremental-online", "On-line, k grown by the criterion"},
       {M::nonincremental_offline, "nonincremental-offline", "Batch PCA over all samples, k fixed"},
       {M::incremental_offline, "incremental-offline", "Batch PCA over all samples, k grown"}});
  return t;
}

GType criterion_type() {
  using C = mimic::Criterion;
  static const GType t = mimic::gst::enum_type<C>(
      "GstIpcaCriterion",
      {{C::none, "none", "Never grow k"},
       {C::sample, "sample", "Criterion 1: the new sample's reconstruction error"},
       {C::total, "total", "Criterion 2: the total reconstruction error"},
       {C::either, "either", "Criterion 1 or criterion 2"}});
  return t;
}

GType form_type() {
  static const GType t = mimic::gst::enum_type<ThresholdForm>(
      "GstIpcaThresholdForm",
      {{ThresholdForm::relative, "relative", "Fractions of the corresponding totals"},
       {ThresholdForm::absolute, "absolute", "Squared Frobenius norms (data units squared)"}});
  return t;
}

GType mode_type() {
  static const GType t = mimic::gst::enum_type<Mode>(
      "GstIpcaMode",
      {{Mode::train, "train", "Learn labelled sequences (unlabelled ones are only classified)"},
       {Mode::classify, "classify", "Classify every sequence, learn nothing"},
       {Mode::self_train, "self-train",
        "Classify, and learn as the class found when the gate passes"}});
  return t;
}

GType classify_by_type() {
  using B = mimic::ClassifyBy;
  static const GType t = mimic::gst::enum_type<B>(
      "GstIpcaClassifyBy",
      {{B::class_mean, "class-mean", "Nearest class mean in the eigenspace"},
       {B::nearest_neighbour, "nearest-neighbour",
        "Nearest stored sample of a class (needs store-per-class)"},
       {B::warped_neighbour, "warped-neighbour",
        "Nearest stored sample under time warping of the per-frame eigenspace coefficients "
        "(warp-window, warp-velocity, mirror; needs store-per-class), as `mimic eval`"}});
  return t;
}

// The model's configuration: core/defaults' with the properties in it.
mimic::Config make_config(const Settings& s) {
  mimic::Config c = defaults();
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
  c.warp.window = s.warp_window;
  c.warp.velocity = s.warp_velocity;
  c.warp.mirror = s.mirror;
  c.unknown = {s.unknown, true};
  c.unknown_distance = {s.unknown_distance, true};
  return c;
}

double to_seconds(GstClockTime t) { return double(t) / double(GST_SECOND); }

// Saves the model as the next checkpoint (announced to the follower by announce_checkpoint).
bool save_model(GstIpca* self, State& st) {
  if (!st.file || !st.model || !st.changed) return true;
  try {
    const mimic::CheckpointId id = st.file->next();
    std::string bytes = st.model->serialise(id);
    if (!st.follower.empty()) bytes = mimic::with_pair_record(bytes, "MIMICPCA", st.follower);
    st.file->save(bytes, id);
    st.since_save = 0;
    st.changed = false;
    if (!st.follower.empty()) st.unsent = id;
    GST_INFO_OBJECT(self,
                    "saved the model (%" G_GUINT64_FORMAT
                    " updates) to %s as checkpoint %" G_GUINT64_FORMAT,
                    guint64(st.model->updates()), st.location.c_str(), guint64(id.generation));
    return true;
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, WRITE,
                      ("Could not save the model to \"%s\".", st.location.c_str()),
                      ("%s", e.what()));
    return false;
  }
}

// After the buffers a checkpoint holds have gone downstream: tells the follower to save its state
// as the same checkpoint (a serialized event, so it comes after those buffers through a queue).
void announce_checkpoint(GstIpca* self, State& st) {
  if (!st.unsent) return;
  const mimic::gst::CheckpointNotice c{st.leader, *st.unsent};
  st.unsent.reset();
  gst_pad_push_event(GST_BASE_TRANSFORM_SRC_PAD(self), mimic::gst::checkpoint_event(c));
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
      std::error_code ec;
      const auto abs = std::filesystem::absolute(location, ec).lexically_normal();
      gst_structure_set(gst_query_writable_structure(query), "leader", G_TYPE_STRING,
                        (ec ? location : abs.string()).c_str(), nullptr);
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

gboolean ipca_start(GstBaseTransform* trans) {
  auto* self = GST_IPCA(trans);
  Settings s;
  {
    mimic::gst::ObjectLock lock(self);
    self->settings->sequences = self->settings->classified = self->settings->learned = 0;
    s = *self->settings;
    self->settings->follower.clear();
  }
  auto st = std::make_unique<State>();
  st->location = s.model_location;
  st->save_interval = s.save_interval;
  // Whether the model exists: a symbolic-link loop or an unreadable folder is an error naming it.
  const bool exists =
      !s.model_location.empty() && mimic::gst::reading("model-location", s.model_location, [&] {
        return std::filesystem::exists(s.model_location);
      });
  st->mode = s.mode;
  // Fail before the first sequence, not after the stream (`mimic run` checks the same before
  // start: pipelines/spec/preflight.cpp).
  if (!exists && s.mode != Mode::train && s.initial_location.empty()) {
    const char* mode = s.mode == Mode::classify ? "classify" : "self-train";
    if (s.model_location.empty())
      GST_ELEMENT_ERROR(self, RESOURCE, NOT_FOUND,
                        ("ipca mode=%s needs a model: set model-location to a model learned with "
                         "mode=train (or initial-location to labelled recordings)",
                         mode),
                        (nullptr));
    else
      GST_ELEMENT_ERROR(self, RESOURCE, NOT_FOUND,
                        ("ipca model-location \"%s\": the model does not exist; mode=%s starts "
                         "from a learned model (train one with mode=train, or fix the path)",
                         s.model_location.c_str(), mode),
                        (nullptr));
    return FALSE;
  }
  if (!s.model_location.empty() && s.mode != Mode::classify) {
    // The model is written at the end: its folder must be there now.
    std::filesystem::path folder = std::filesystem::path(s.model_location).parent_path();
    if (folder.empty()) folder = ".";
    std::error_code ec;
    if (!std::filesystem::is_directory(folder, ec)) {
      GST_ELEMENT_ERROR(self, RESOURCE, OPEN_WRITE,
                        ("ipca model-location \"%s\": the folder \"%s\" does not exist, so the "
                         "model could not be saved at the end (create it, or fix the path)",
                         s.model_location.c_str(), folder.string().c_str()),
                        (nullptr));
      return FALSE;
    }
  }
  bool present = exists;
  if (!s.model_location.empty() && s.mode != Mode::classify) {
    const std::string& path = s.model_location;
    try {
      st->file.emplace(path, "MIMICPCA", "ipca");
    } catch (const mimic::Error& e) {
      GST_ELEMENT_ERROR(self, RESOURCE, OPEN_WRITE,
                        ("ipca model-location \"%s\": %s", path.c_str(), e.what()), (nullptr));
      return FALSE;
    }
    std::error_code ec;
    const auto abs = std::filesystem::absolute(path, ec).lexically_normal();
    st->leader = ec ? path : abs.string();
    st->follower = s.follower;
    if (exists && !st->follower.empty()) {
      // A checkpoint the follower never reached (the run before stopped between the two saves)
      // is taken back before loading.
      const std::string said = mimic::rewind_leader(
          st->file->lock(), "MIMICPCA", st->follower, "MIMICLDA", mimic::kModelFileKind,
          [&](std::string_view bytes) {
            try {
              return mimic::partner_in(bytes, "MIMICPCA", path) == st->follower;
            } catch (const mimic::Error&) {
              return false;
            }
          });
      if (!said.empty()) {
        GST_ELEMENT_WARNING(self, RESOURCE, READ, ("%s", said.c_str()), (nullptr));
        present = mimic::gst::reading("model-location", path,
                                      [&] { return std::filesystem::exists(path); });
      }
    }
  }
  try {
    if (present) {
      const std::string bytes = mimic::read_file(s.model_location, mimic::kModelFileKind);
      st->model.emplace(mimic::IncrementalPca::deserialise(bytes, s.model_location));
      if (st->file)
        if (auto id = mimic::IncrementalPca::checkpoint_of(bytes)) st->file->continue_from(*id);
      st->loaded = true;
      GST_INFO_OBJECT(self, "loaded %s: k %d, %" G_GUINT64_FORMAT " updates",
                      s.model_location.c_str(), st->model->k(), guint64(st->model->updates()));
    } else {
      st->model.emplace(make_config(s));
    }
  } catch (const std::exception& e) {
    if (present)
      GST_ELEMENT_ERROR(self, RESOURCE, READ,
                        ("Could not load the model \"%s\".", s.model_location.c_str()),
                        ("%s", e.what()));
    else
      GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("Invalid ipca settings: %s", e.what()),
                        (nullptr));
    return FALSE;
  }
  if (!s.initial_location.empty()) {
    // The off-line start is the beginning of a model: a model that has learned is refused
    // (before any frame), and the recordings are read now so that a bad file fails at start.
    if (st->model->updates() > 0) {
      GST_ELEMENT_ERROR(
          self, LIBRARY, SETTINGS,
          ("ipca initial-location \"%s\": the model \"%s\" has already learned %" G_GUINT64_FORMAT
           " sequences; the off-line start begins a new model (unset "
           "initial-location, or name a new model-location)",
           s.initial_location.c_str(), s.model_location.c_str(), guint64(st->model->updates())),
          (nullptr));
      return FALSE;
    }
    st->initial = mimic::gst::reading("initial-location", s.initial_location, [&] {
      return mimic::read_initial_recordings(s.initial_location);
    });
    if (!s.initial_ranges.empty())
      st->initial_ranges = mimic::gst::reading("initial-ranges-location", s.initial_ranges, [&] {
        return mimic::read_label_ranges(s.initial_ranges);
      });
    st->initial_location = s.initial_location;
    GST_INFO_OBJECT(self, "initial-location %s: %zu recordings for the off-line start",
                    s.initial_location.c_str(), st->initial.size());
  }
  const mimic::Config cfg = st->model->config();
  st->model->on_growth([self, cfg](const mimic::GrowthEvent& g) {
    GST_INFO_OBJECT(self, "eigenspace grew: k %d -> %d", g.k_before, g.k_after);
    if (mimic::gst::copy(self, self->settings->post_messages)) post_growth(self, g, cfg);
  });
  {
    mimic::gst::ObjectLock lock(self);
    self->settings->current_k = st->model->k();
  }
  Life::adopt(self, std::move(st));
  return TRUE;
}

// The paper's off-line start (section 4.1): the initial recordings, cut at their labels and
// prepared as this stream's sequences are (the caps' preparation; caps without one: q frames, not
// normalised), learned by one batch PCA before the first sequence of the stream.
bool offline_start(GstIpca* self, State& st, const std::optional<mimic::PrepareConfig>& prep) {
  mimic::PrepareConfig p;
  if (prep) {
    p = *prep;
  } else {
    p = mimic::default_preparation(*st.layout);
    p.normalise = {};
  }
  p.frames = std::size_t(st.frames);
  mimic::InitialSet set;
  try {
    set = mimic::initial_set(st.initial, *st.layout, p, st.initial_ranges);
    st.model->start_offline(set.sequences);
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS,
                      ("ipca initial-location \"%s\": %s", st.initial_location.c_str(), e.what()),
                      (nullptr));
    return false;
  }
  std::map<std::string, std::uint64_t> per_class;
  for (const mimic::Sequence& q : set.sequences) ++per_class[q.label];
  st.initial.clear();
  st.initial.shrink_to_fit();
  st.changed = st.mode != Mode::classify;  // classify only reads: nothing is written
  {
    mimic::gst::ObjectLock lock(self);
    self->settings->current_k = st.model->k();
  }
  GST_INFO_OBJECT(self, "off-line start from %s: %zu sequences of %zu classes (%zu runs refused)",
                  st.initial_location.c_str(), set.sequences.size(), per_class.size(), set.dropped);
  if (mimic::gst::copy(self, self->settings->post_messages)) {
    GstStructure* classes = gst_structure_new_empty("classes");
    for (const auto& [label, n] : per_class)
      gst_structure_set(classes, label.c_str(), G_TYPE_UINT64, guint64(n), nullptr);
    GstStructure* s = gst_structure_new("ipca-offline-start", "initial-location", G_TYPE_STRING,
                                        st.initial_location.c_str(), "sequences", G_TYPE_UINT64,
                                        guint64(set.sequences.size()), "refused", G_TYPE_UINT64,
                                        guint64(set.dropped), "per-class", GST_TYPE_STRUCTURE,
                                        classes, "k", G_TYPE_INT, st.model->k(), nullptr);
    gst_structure_free(classes);
    mimic::gst::post_element_message(GST_ELEMENT(self), s);
  }
  return true;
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
  const mimic::IncrementalPca& m = *st.model;
  if (m.frames() > 0) {
    const mimic::Layout& ml = m.layout();
    const bool layout_known = ml.size() > 0;
    const bool same_layout = !layout_known || (ml.names_string() == layout->names_string() &&
                                               ml.dims() == layout->dims());
    if (!same_layout || std::size_t(frames) != m.frames()) {
      const std::string src = st.loaded ? "the model \"" + st.location + "\"" : "the model";
      if (same_layout)
        // The one a property fixes: say which ("mimic run" says it before start, with the place
        // of the property in the file).
        GST_ELEMENT_ERROR(self, CORE, NEGOTIATION,
                          ("Input sequences of frames=%d, but %s was trained with frames=%zu: "
                           "set seqbuffer frames=%zu.",
                           frames, src.c_str(), m.frames(), m.frames()),
                          ("input: markers=%s dims=%d frames=%d", layout->names_string().c_str(),
                           layout->dims(), frames));
      else
        GST_ELEMENT_ERROR(
            self, CORE, NEGOTIATION,
            ("Input sequences do not match %s: other markers (the model's: %s, %d D).", src.c_str(),
             layout_known ? ml.names_string().c_str() : "?", layout_known ? ml.dims() : 0),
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
  // The preparation seqbuffer made the sequences with: recorded in a model that has none (the
  // mirrored matches of warped-neighbour need its root), and a model that has one refuses a
  // stream prepared otherwise, saying which seqbuffer property fixes it.
  std::optional<mimic::PrepareConfig> prep;
  try {
    prep = mimic::gst::preparation_from_caps(incaps, *layout);
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("Unusable sequence caps."),
                      ("preparation: %s", e.what()));
    return FALSE;
  }
  if (prep && m.preparation() && !mimic::same_preparation(*m.preparation(), *prep)) {
    std::string differs;
    for (const std::string& d : mimic::preparation_differences(*m.preparation(), *prep))
      differs += (differs.empty() ? "" : "; ") + d;
    const std::string src = st.loaded ? "the model \"" + st.location + "\"" : "the model";
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION,
                      ("Input sequences are prepared otherwise than %s was trained with: %s.",
                       src.c_str(), differs.c_str()),
                      ("stream: %s; model: %s", mimic::describe(*prep).c_str(),
                       mimic::describe(*m.preparation()).c_str()));
    return FALSE;
  }
  if (prep && !m.preparation()) st.model->set_preparation(*prep);
  st.layout = *layout;
  st.frames = frames;
  if (!st.initial.empty() && !offline_start(self, st, prep)) return FALSE;
  return TRUE;
}

// "ipca-summary" at the end of the stream: what this run did, and the sequences it learned per
// class (`mimic run` ends with them: docs/pipelines.md, "The closing summary").
void post_summary(GstIpca* self, const State& st) {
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
  for (const auto& [label, n] : st.learned_per_class)
    gst_structure_set(per, label.c_str(), G_TYPE_UINT64, guint64(n), nullptr);
  const char* mode = st.mode == Mode::train      ? "train"
                     : st.mode == Mode::classify ? "classify"
                                                 : "self-train";
  GstStructure* s = gst_structure_new(
      "ipca-summary", "mode", G_TYPE_STRING, mode, "sequences", G_TYPE_UINT64, sequences,
      "classified", G_TYPE_UINT64, classified, "learned", G_TYPE_UINT64, learned,
      "learned-per-class", GST_TYPE_STRUCTURE, per, "model-sequences", G_TYPE_UINT64,
      guint64(st.model ? st.model->updates() : 0), "model-classes", G_TYPE_UINT,
      guint(st.model ? st.model->classes().size() : 0), "model-location", G_TYPE_STRING,
      st.location.c_str(), nullptr);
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
        save_model(self, *self->state);
        announce_checkpoint(self, *self->state);
        post_summary(self, *self->state);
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
  announce_checkpoint(self, st);  // the sequences before this one are downstream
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
  {
    mimic::gst::ObjectLock lock(self);
    if (cls) ++self->settings->classified;
    if (learned) ++self->settings->learned;
    self->settings->current_k = m.k();
  }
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
  if (learned) {
    st.changed = true;
    ++st.learned_per_class[mode == Mode::train ? true_label : cls->label];
  }
  if (learned && st.save_interval > 0 && ++st.since_save >= st.save_interval &&
      !save_model(self, st))
    return GST_FLOW_ERROR;
  return GST_FLOW_OK;
}

const mimic::gst::Properties<Settings>& properties() {
  using S = Settings;
  static const auto p =
      mimic::gst::Properties<Settings>()
          .enumeration("space", "Sample space", "How a sequence X_i is seen", &S::space,
                       mimic::gst::sample_space_type(), Mutable::ready)
          .enumeration("method", "Method", "Which of the paper's five methods learns", &S::method,
                       method_type(), Mutable::ready)
          .number("k", "k", "Eigen behaviours used (the initial k for the incremental methods)",
                  &S::k, 1u, 4096u, Mutable::ready)
          .number("k-max", "Maximum k",
                  "Ceiling for growth (0: the dimension, or k for the truncated solver)", &S::k_max,
                  0u, 1u << 20, Mutable::ready)
          .enumeration("criterion", "Growth criterion",
                       "When the incremental methods grow k to k + 1", &S::criterion,
                       criterion_type(), Mutable::ready)
          .number("sample-threshold", "Criterion 1 threshold",
                  "Grow when the new sample's reconstruction error exceeds this",
                  &S::sample_threshold, 0.0, G_MAXDOUBLE, Mutable::ready)
          .number("total-threshold", "Criterion 2 threshold",
                  "Grow when the total reconstruction error exceeds this", &S::total_threshold, 0.0,
                  G_MAXDOUBLE, Mutable::ready)
          .enumeration("threshold-form", "Threshold form",
                       "relative: fractions of the sample's squared distance from the mean "
                       "(criterion 1) or of the scatter's trace (criterion 2); absolute: squared "
                       "norms",
                       &S::form, form_type(), Mutable::ready)
          .enumeration("mode", "Mode", "What is done with each sequence", &S::mode, mode_type(),
                       Mutable::playing)
          .path("model-location", "Model location",
                "Model file: loaded at start when it exists (its configuration then wins over the "
                "properties), saved atomically at EOS and every save-interval updates; none when "
                "unset",
                &S::model_location, mimic::gst::PathKind::both, Mutable::ready)
          .path("initial-location", "Initial labelled set",
                "The paper's off-line start (section 4.1): labelled marker recordings (a marker "
                "file with a label column, or a folder of .csv marker files), read at start, cut "
                "at their label boundaries and prepared as the stream's sequences (the caps' "
                "frames and normalise), learned by one batch PCA before the first sequence; the "
                "stream is then learned on-line. Only for a new model (refused when model-location "
                "holds one); in classify mode it stands in for the model. Empty: on-line from the "
                "first sequence",
                &S::initial_location, mimic::gst::PathKind::input, Mutable::ready)
          .path("initial-ranges-location", "Initial labels",
                "initial-location's labels as labelled time ranges (docs/formats.md), for "
                "recordings whose frames carry none (empty: the recordings' own labels)",
                &S::initial_ranges, mimic::gst::PathKind::input, Mutable::ready)
          .number("save-interval", "Save interval",
                  "Also save the model after every this many learned sequences (0: only at EOS)",
                  &S::save_interval, 0u, G_MAXUINT, Mutable::ready)
          .enumeration("classify-by", "Classify by", "How the nearest behaviour is found",
                       &S::classify_by, classify_by_type(), Mutable::ready)
          .number("store-per-class", "Store per class",
                  "Samples kept per class for nearest-neighbour classification",
                  &S::store_per_class, 0u, 1u << 20, Mutable::ready)
          .number("warp-window", "Warping window",
                  "classify-by=warped-neighbour: the band of the time warping, a fraction of the "
                  "sequence (frame i meets frames i +- round(window (q - 1)); 0: frame by frame)",
                  &S::warp_window, 0.0, 1.0, Mutable::ready)
          .number("warp-velocity", "Warping velocity weight",
                  "classify-by=warped-neighbour: weight of the coefficients' velocity appended to "
                  "each frame's (0: positions only)",
                  &S::warp_velocity, 0.0, 1000.0, Mutable::ready)
          .number("mirror", "Mirrored matches",
                  "classify-by=warped-neighbour: also match the sequence mirrored left to right "
                  "(left-handed performers; needs l_/r_-style marker names) and take it when its "
                  "distance is below this many times the direct one (0: off)",
                  &S::mirror, 0.0, 10.0, Mutable::ready)
          .number("unknown-threshold", "Unknown threshold",
                  "A sequence is unknown when its reconstruction error exceeds this many times the "
                  "mean of the learned samples (0: never)",
                  &S::unknown, 0.0, G_MAXDOUBLE, Mutable::ready)
          .number(
              "unknown-distance", "Unknown distance",
              "classify-by=warped-neighbour: a sequence is unknown when its distance to the "
              "nearest class exceeds this many times the reference spread: the pooled within-class "
              "spread, at least the between-class spread (0: never)",
              &S::unknown_distance, 0.0, G_MAXDOUBLE, Mutable::ready)
          .number("gate-min-margin", "Gate: minimum margin",
                  "Self-training learns a sequence only when its margin over the runner-up is at "
                  "least this",
                  &S::gate_min_margin, 0.0, G_MAXDOUBLE, Mutable::playing)
          .number("gate-min-relative-margin", "Gate: minimum relative margin",
                  "Self-training: minimum margin / runner-up distance",
                  &S::gate_min_relative_margin, 0.0, 1.0, Mutable::playing)
          .number("gate-max-distance", "Gate: maximum distance",
                  "Self-training: maximum eigenspace distance to the class found",
                  &S::gate_max_distance, 0.0, std::numeric_limits<double>::infinity(),
                  Mutable::playing)
          .number("forgetting", "Forgetting",
                  "Old statistics are multiplied by this at each update (1: none)", &S::forgetting,
                  1e-6, 1.0, Mutable::ready)
          .boolean("post-messages", "Post messages",
                   "Post ipca-classification and ipca-growth element messages", &S::post_messages,
                   Mutable::playing)
          .readonly("sequences", "Sequences", "Sequences received", &S::sequences)
          .readonly("classified", "Classified", "Sequences classified", &S::classified)
          .readonly("learned", "Learned", "Sequences learned", &S::learned)
          .readonly("current-k", "Current k", "Eigen behaviours in use now", &S::current_k);
  return p;
}

}  // namespace

static void gst_ipca_class_init(GstIpcaClass* klass) {
  using mimic::gst::guard;
  GST_DEBUG_CATEGORY_INIT(ipca_debug, "ipca", 0, "mimic incremental PCA learner/classifier");
  auto* gobject = G_OBJECT_CLASS(klass);
  auto* element = GST_ELEMENT_CLASS(klass);
  auto* trans = GST_BASE_TRANSFORM_CLASS(klass);
  Life::class_init(klass);
  properties().install(gobject, ipca_debug, Life::settings_of);

  mimic::gst::add_pad_template(element, "sink", GST_PAD_SINK, MIMIC_SEQUENCE_CAPS);
  mimic::gst::add_pad_template(element, "src", GST_PAD_SRC, MIMIC_SEQUENCE_CAPS);
  gst_element_class_set_static_metadata(
      element, "Incremental PCA behaviour learner", "Filter/Analyzer/Metadata",
      "Learns eigen behaviours on-line (incremental PCA), classifies sequences, self-trains",
      MIMIC_AUTHOR);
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
