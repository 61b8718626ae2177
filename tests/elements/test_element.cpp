// The element skeleton (elements/element.hpp): the property table, the exception boundary, the
// enum helper, the timed messages and the path marks, on a small element built with it here
// ("mimictoy") and on the plugin's elements.
#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <new>
#include <string>
#include <system_error>
#include <vector>

#include "base/error.hpp"
#include "element_test_support.hpp"
#include "elements/element.hpp"
#include "elements/path_mark.hpp"
#include "elements/streams.hpp"

namespace gst = mimic::gst;

GST_DEBUG_CATEGORY_STATIC(toy_debug);
#define GST_CAT_DEFAULT toy_debug

namespace {

enum class Throw { nothing, bad_alloc, filesystem, mimic_error, in_property, integer };

struct Settings {
  Throw what = Throw::nothing;
  std::string file;
  std::string label = "rest";
  gint n = 3;
  guint64 seed = 7;
  double gain = 0.5;
  bool flag = true;
  gst::Fraction rate{30, 1};
  guint64 pushed = 0;  // a counter
  bool refuse = false;
};

}  // namespace

struct Toy {
  GstElement parent;
  GstPad* sinkpad;
  GstPad* srcpad;
  Settings* settings;
  int* state;  // made in start(), dropped in stop()
};
struct ToyClass {
  GstElementClass parent_class;
};

G_DEFINE_TYPE(Toy, toy, GST_TYPE_ELEMENT)

namespace {

Toy* self_of(gpointer p) { return reinterpret_cast<Toy*>(p); }

GType throw_type() {
  static const GType t = gst::enum_type<Throw>(
      "GstToyThrow", {{Throw::nothing, "nothing", "Pass buffers on"},
                      {Throw::bad_alloc, "bad-alloc", "std::bad_alloc"},
                      {Throw::filesystem, "filesystem", "std::filesystem::filesystem_error"},
                      {Throw::mimic_error, "mimic-error", "mimic::Error"},
                      {Throw::in_property, "in-property", "a filesystem_error reading 'file'"},
                      {Throw::integer, "integer", "an int"}});
  return t;
}

bool accept(GObject* o, const Settings& next, const char* name) {
  if (g_strcmp0(name, "label") == 0 && next.label == "throw") throw std::bad_alloc();
  return !(g_strcmp0(name, "label") == 0 && self_of(o)->settings->refuse);
}

const gst::Properties<Settings>& properties() {
  static const auto p =
      gst::Properties<Settings>()
          .enumeration("throw", "Throw", "What the chain function throws", &Settings::what,
                       throw_type(), gst::Mutable::playing)
          .path("file", "File", "A file it reads", &Settings::file, gst::PathKind::input,
                gst::Mutable::ready)
          .string("label", "Label", "A string with a default", &Settings::label,
                  gst::Mutable::playing)
          .number("n", "N", "An integer", &Settings::n, 1, 10, gst::Mutable::ready)
          .alias("old-n", "n")
          .number("seed", "Seed", "A 64-bit number", &Settings::seed, guint64(0), G_MAXUINT64,
                  gst::Mutable::ready)
          .number("gain", "Gain", "A double", &Settings::gain, 0.0, 1.0, gst::Mutable::paused)
          .boolean("flag", "Flag", "A boolean", &Settings::flag, gst::Mutable::playing)
          .boolean("refuse", "Refuse", "Refuse changes of label", &Settings::refuse,
                   gst::Mutable::playing)
          .fraction("rate", "Rate", "A fraction", &Settings::rate, {1, 1}, {1000, 1},
                    gst::Mutable::ready)
          .readonly("pushed", "Pushed", "Buffers pushed", &Settings::pushed);
  return p;
}

GstFlowReturn chain(GstPad*, GstObject* parent, GstBuffer* buf) {
  Toy* self = self_of(parent);
  const Settings s = gst::copy(self, *self->settings);
  gst_buffer_unref(buf);
  switch (s.what) {
    case Throw::bad_alloc:
      throw std::bad_alloc();
    case Throw::filesystem:
      throw std::filesystem::filesystem_error(
          "status", "/no/such", std::make_error_code(std::errc::too_many_symbolic_link_levels));
    case Throw::mimic_error:
      throw mimic::Error("the method failed");
    case Throw::in_property:
      gst::reading("file", s.file, [&] { return std::filesystem::exists(s.file); });
      break;
    case Throw::integer:
      throw 42;
    case Throw::nothing:
      break;
  }
  {
    gst::ObjectLock lock(self);
    ++self->settings->pushed;
  }
  return gst_pad_push(self->srcpad, gst_buffer_new());
}

bool start(GstElement* e) {
  Toy* self = self_of(e);
  if (gst::copy(self, self->settings->n) == 10) {
    GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("n=10 cannot start"), (nullptr));
    return false;
  }
  delete self->state;
  self->state = new int(1);
  return true;
}

void stop(GstElement* e) {
  Toy* self = self_of(e);
  delete self->state;
  self->state = nullptr;
}

GstStateChangeReturn change_state(GstElement* e, GstStateChange t) {
  return gst::change_state(e, t, GST_ELEMENT_CLASS(toy_parent_class), start, stop);
}

void finalize(GObject* o) {
  delete self_of(o)->settings;
  delete self_of(o)->state;
  G_OBJECT_CLASS(toy_parent_class)->finalize(o);
}

}  // namespace

static void toy_class_init(ToyClass* klass) {
  GST_DEBUG_CATEGORY_INIT(toy_debug, "mimictoy", 0, "the skeleton's test element");
  G_OBJECT_CLASS(klass)->finalize = finalize;
  properties().install(
      G_OBJECT_CLASS(klass), toy_debug,
      [](GObject* o) -> Settings& { return *self_of(o)->settings; }, accept);
  GST_ELEMENT_CLASS(klass)->change_state = gst::guard<change_state, "change_state">;
  gst::add_pad_template(GST_ELEMENT_CLASS(klass), "sink", GST_PAD_SINK, "ANY");
  gst::add_pad_template(GST_ELEMENT_CLASS(klass), "src", GST_PAD_SRC, "ANY");
  gst_element_class_set_static_metadata(GST_ELEMENT_CLASS(klass), "Toy", "Testing", "A toy",
                                        "The mimic project");
}

static void toy_init(Toy* self) {
  self->settings = new Settings();
  self->state = nullptr;
  GstElementClass* k = GST_ELEMENT_GET_CLASS(self);
  self->sinkpad = gst_pad_new_from_template(gst_element_class_get_pad_template(k, "sink"), "sink");
  gst_pad_set_chain_function(self->sinkpad, (gst::pad_guard<chain, "chain">));
  gst_element_add_pad(GST_ELEMENT(self), self->sinkpad);
  self->srcpad = gst_pad_new_from_template(gst_element_class_get_pad_template(k, "src"), "src");
  gst_element_add_pad(GST_ELEMENT(self), self->srcpad);
}

namespace {

GstElement* make_toy() {
  mimic_test::init_gst();
  static const bool registered =
      gst_element_register(nullptr, "mimictoy", GST_RANK_NONE, toy_get_type());
  EXPECT_TRUE(registered);
  return gst_element_factory_make("mimictoy", nullptr);
}

GParamSpec* spec(GstElement* e, const char* name) {
  return g_object_class_find_property(G_OBJECT_GET_CLASS(e), name);
}

// Debug log lines of the toy's category ("LEVEL message"), while alive.
struct LogCapture {
  std::vector<std::string> lines;
  static void fn(GstDebugCategory* cat, GstDebugLevel level, const gchar*, const gchar*, gint,
                 GObject*, GstDebugMessage* m, gpointer user) {
    if (cat != toy_debug) return;
    const char* name = level == GST_LEVEL_WARNING ? "WARNING"
                       : level == GST_LEVEL_INFO  ? "INFO"
                       : level == GST_LEVEL_DEBUG ? "DEBUG"
                                                  : "OTHER";
    static_cast<LogCapture*>(user)->lines.push_back(std::string(name) + " " +
                                                    gst_debug_message_get(m));
  }
  LogCapture() {
    gst_debug_set_threshold_for_name("mimictoy", GST_LEVEL_DEBUG);
    gst_debug_add_log_function(fn, this, nullptr);
  }
  ~LogCapture() { gst_debug_remove_log_function_by_data(this); }
  bool has(const std::string& s) const {
    for (const auto& l : lines)
      if (l.find(s) != std::string::npos) return true;
    return false;
  }
};

// g_warning messages, while alive.
struct WarningCapture {
  std::vector<std::string> texts;
  guint id;
  static void fn(const gchar*, GLogLevelFlags, const gchar* message, gpointer user) {
    static_cast<WarningCapture*>(user)->texts.push_back(message);
  }
  WarningCapture() { id = g_log_set_handler(nullptr, G_LOG_LEVEL_WARNING, fn, this); }
  ~WarningCapture() { g_log_remove_handler(nullptr, id); }
};

}  // namespace

TEST(ElementProperties, DefaultsRangesAndFlagsComeFromTheTable) {
  GstElement* e = make_toy();
  ASSERT_NE(e, nullptr);
  GParamSpec* n = spec(e, "n");
  ASSERT_NE(n, nullptr);
  EXPECT_EQ(G_PARAM_SPEC_INT(n)->default_value, 3);
  EXPECT_EQ(G_PARAM_SPEC_INT(n)->minimum, 1);
  EXPECT_EQ(G_PARAM_SPEC_INT(n)->maximum, 10);
  EXPECT_STREQ(g_param_spec_get_blurb(n), "An integer");
  EXPECT_NE(n->flags & GST_PARAM_MUTABLE_READY, 0u);
  EXPECT_EQ(n->flags & GST_PARAM_MUTABLE_PLAYING, 0u);
  EXPECT_NE(spec(e, "gain")->flags & GST_PARAM_MUTABLE_PAUSED, 0u);
  EXPECT_NE(spec(e, "flag")->flags & GST_PARAM_MUTABLE_PLAYING, 0u);
  EXPECT_DOUBLE_EQ(G_PARAM_SPEC_DOUBLE(spec(e, "gain"))->default_value, 0.5);
  EXPECT_EQ(G_PARAM_SPEC_UINT64(spec(e, "seed"))->default_value, 7u);
  EXPECT_TRUE(G_PARAM_SPEC_BOOLEAN(spec(e, "flag"))->default_value);
  EXPECT_STREQ(G_PARAM_SPEC_STRING(spec(e, "label"))->default_value, "rest");
  EXPECT_EQ(G_PARAM_SPEC_STRING(spec(e, "file"))->default_value, nullptr);
  EXPECT_EQ(G_PARAM_SPEC_ENUM(spec(e, "throw"))->enum_class->values[2].value_nick,
            std::string("filesystem"));
  GParamSpec* pushed = spec(e, "pushed");
  EXPECT_EQ(pushed->flags & G_PARAM_WRITABLE, 0u);
  EXPECT_EQ(G_PARAM_SPEC_UINT64(pushed)->minimum, 0u);
  EXPECT_EQ(G_PARAM_SPEC_UINT64(pushed)->maximum, G_MAXUINT64);
  auto* rate = GST_PARAM_SPEC_FRACTION(spec(e, "rate"));
  EXPECT_EQ(rate->def_num, 30);
  EXPECT_EQ(rate->def_den, 1);
  EXPECT_EQ(rate->max_num, 1000);
  gst_object_unref(e);
}

TEST(ElementProperties, SetAndGetGoThroughTheSettings) {
  GstElement* e = make_toy();
  Settings& s = *self_of(e)->settings;
  g_object_set(e, "n", 5, "seed", G_GUINT64_CONSTANT(1) << 40, "gain", 0.25, "flag", FALSE, "file",
               "/a/b.yaml", "rate", 25, 2, "throw", int(Throw::integer), nullptr);
  EXPECT_EQ(s.n, 5);
  EXPECT_EQ(s.seed, guint64(1) << 40);
  EXPECT_DOUBLE_EQ(s.gain, 0.25);
  EXPECT_FALSE(s.flag);
  EXPECT_EQ(s.file, "/a/b.yaml");
  EXPECT_EQ(s.rate, (gst::Fraction{25, 2}));
  EXPECT_EQ(s.what, Throw::integer);
  gint n = 0;
  gchar* file = nullptr;
  gchar* label = nullptr;
  g_object_get(e, "n", &n, "file", &file, "label", &label, nullptr);
  EXPECT_EQ(n, 5);
  EXPECT_STREQ(file, "/a/b.yaml");
  EXPECT_STREQ(label, "rest");
  g_free(file);
  g_free(label);
  // NULL sets the default; an empty string whose default is empty reads as NULL.
  g_object_set(e, "label", "x", nullptr);
  g_object_set(e, "label", nullptr, "file", "", nullptr);
  EXPECT_EQ(s.label, "rest");
  g_object_get(e, "file", &file, nullptr);
  EXPECT_EQ(file, nullptr);
  gst_object_unref(e);
}

TEST(ElementProperties, ChangesAreLoggedAndLateOnesSaySo) {
  GstElement* e = make_toy();
  LogCapture log;
  g_object_set(e, "n", 4, nullptr);
  EXPECT_TRUE(log.has("INFO n: 3 -> 4")) << (log.lines.empty() ? "" : log.lines[0]);
  g_object_set(e, "n", 4, nullptr);
  EXPECT_TRUE(log.has("DEBUG n: 4 (unchanged)"));
  ASSERT_EQ(gst_element_set_state(e, GST_STATE_PAUSED), GST_STATE_CHANGE_SUCCESS);
  g_object_set(e, "n", 6, nullptr);
  EXPECT_TRUE(log.has("WARNING n: 4 -> 6 while PAUSED: it takes effect at the next start"));
  g_object_set(e, "gain", 0.75, nullptr);  // mutable in PAUSED
  EXPECT_TRUE(log.has("INFO gain: 0.5"));  // "0.500000 -> 0.750000"
  gst_element_set_state(e, GST_STATE_NULL);
  gst_object_unref(e);
}

TEST(ElementProperties, AnAliasIsTheOldNameWithAWarning) {
  GstElement* e = make_toy();
  GParamSpec* old = spec(e, "old-n");
  ASSERT_NE(old, nullptr);
  EXPECT_NE(old->flags & G_PARAM_DEPRECATED, 0u);
  EXPECT_NE(std::string(g_param_spec_get_blurb(old)).find("'n'"), std::string::npos);
  WarningCapture w;
  g_object_set(e, "old-n", 8, nullptr);
  EXPECT_EQ(self_of(e)->settings->n, 8);
  gint n = 0;
  g_object_get(e, "old-n", &n, nullptr);
  EXPECT_EQ(n, 8);
  ASSERT_EQ(w.texts.size(), 1u) << "warned once per process";
  EXPECT_NE(w.texts[0].find("'old-n' is deprecated, use 'n'"), std::string::npos) << w.texts[0];
  gst_object_unref(e);
}

TEST(ElementProperties, AHookRefusesOrThrowsAndTheValueStays) {
  GstElement* e = make_toy();
  g_object_set(e, "refuse", TRUE, "label", "walk", nullptr);
  EXPECT_EQ(self_of(e)->settings->label, "rest");
  g_object_set(e, "refuse", FALSE, nullptr);
  WarningCapture w;
  g_object_set(e, "label", "throw", nullptr);  // the hook throws std::bad_alloc
  EXPECT_EQ(self_of(e)->settings->label, "rest");
  ASSERT_EQ(w.texts.size(), 1u);
  EXPECT_NE(w.texts[0].find("property 'label' refused: out of memory (std::bad_alloc)"),
            std::string::npos)
      << w.texts[0];
  gst_object_unref(e);
}

// Every kind of exception in the chain function becomes an element error of the toy (and
// GST_FLOW_ERROR), never an abort.
TEST(ElementGuard, EveryExceptionBecomesAnElementError) {
  const std::string loop = mimic_test::temp_dir("guard") + "/loop";
  std::filesystem::remove(loop);
  std::filesystem::create_symlink(loop, loop);
  const std::map<Throw, std::string> expected = {
      {Throw::bad_alloc, "chain: out of memory (std::bad_alloc)"},
      {Throw::filesystem, "chain: Too many levels of symbolic links (/no/such)"},
      {Throw::mimic_error, "chain: the method failed"},
      {Throw::in_property, "file: Too many levels of symbolic links (" + loop + ")"},
      {Throw::integer, "chain: an unknown C++ exception"},
  };
  for (const auto& [what, text] : expected) {
    GstElement* e = make_toy();
    g_object_set(e, "throw", int(what), "file", loop.c_str(), nullptr);
    GstBus* bus = gst_bus_new();
    gst_element_set_bus(e, bus);
    GstHarness* h = gst_harness_new_with_element(e, "sink", "src");
    gst_harness_set_src_caps_str(h, "application/x-test");
    EXPECT_EQ(gst_harness_push(h, gst_buffer_new()), GST_FLOW_ERROR) << text;
    GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR);
    ASSERT_NE(m, nullptr) << text;
    EXPECT_EQ(GST_MESSAGE_SRC(m), GST_OBJECT(e));
    GError* err = nullptr;
    gchar* dbg = nullptr;
    gst_message_parse_error(m, &err, &dbg);
    EXPECT_EQ(std::string(err->message), text);
    EXPECT_NE(std::string(dbg).find(std::string(GST_ELEMENT_NAME(e)) +
                                    " (Toy): a C++ exception in chain"),
              std::string::npos)
        << dbg;
    EXPECT_EQ(err->domain, what == Throw::in_property ? GST_RESOURCE_ERROR : GST_LIBRARY_ERROR);
    g_error_free(err);
    g_free(dbg);
    gst_message_unref(m);
    gst_element_set_bus(e, nullptr);
    gst_object_unref(bus);
    gst_harness_teardown(h);
    gst_object_unref(e);
  }
}

TEST(ElementGuard, NothingThrowsWhenNothingFails) {
  GstElement* e = make_toy();
  GstHarness* h = gst_harness_new_with_element(e, "sink", "src");
  gst_harness_set_src_caps_str(h, "application/x-test");
  for (int i = 0; i < 3; ++i) EXPECT_EQ(gst_harness_push(h, gst_buffer_new()), GST_FLOW_OK);
  guint64 pushed = 0;
  g_object_get(e, "pushed", &pushed, nullptr);
  EXPECT_EQ(pushed, 3u);
  gst_harness_teardown(h);
  gst_object_unref(e);
}

TEST(ElementLifecycle, StateLivesFromStartToStopAndAFailedStartFails) {
  GstElement* e = make_toy();
  Toy* t = self_of(e);
  EXPECT_EQ(t->state, nullptr);
  ASSERT_EQ(gst_element_set_state(e, GST_STATE_PAUSED), GST_STATE_CHANGE_SUCCESS);
  EXPECT_NE(t->state, nullptr);
  ASSERT_EQ(gst_element_set_state(e, GST_STATE_READY), GST_STATE_CHANGE_SUCCESS);
  EXPECT_EQ(t->state, nullptr);
  g_object_set(e, "n", 10, nullptr);
  EXPECT_EQ(gst_element_set_state(e, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  EXPECT_EQ(t->state, nullptr);
  gst_element_set_state(e, GST_STATE_NULL);
  gst_object_unref(e);
}

TEST(ElementEnums, RegisteredOnceWithTheDeclaredNicks) {
  gst_object_unref(make_toy());
  const GType a = throw_type();
  const GType b = gst::register_enum("GstToyThrow", nullptr);  // found, not registered again
  EXPECT_EQ(a, b);
  GEnumClass* k = G_ENUM_CLASS(g_type_class_ref(a));
  EXPECT_EQ(k->n_values, 6u);
  EXPECT_STREQ(g_enum_get_value(k, int(Throw::in_property))->value_nick, "in-property");
  EXPECT_STREQ(g_enum_get_value(k, int(Throw::bad_alloc))->value_name, "std::bad_alloc");
  g_type_class_unref(k);
  EXPECT_TRUE(gst_type_is_plugin_api(a, nullptr));
}

TEST(ElementMessages, TimedStructureHasLevelsFourTimes) {
  mimic_test::init_gst();
  GstSegment seg;
  gst_segment_init(&seg, GST_FORMAT_TIME);
  seg.start = 10 * GST_SECOND;
  seg.time = 100 * GST_SECOND;
  seg.base = 2 * GST_SECOND;
  GstStructure* s = gst::timed_structure("x", seg, 12 * GST_SECOND, GST_SECOND / 2);
  guint64 ts = 0, stream = 0, running = 0, dur = 0;
  ASSERT_TRUE(gst_structure_get_uint64(s, "timestamp", &ts));
  ASSERT_TRUE(gst_structure_get_uint64(s, "stream-time", &stream));
  ASSERT_TRUE(gst_structure_get_uint64(s, "running-time", &running));
  ASSERT_TRUE(gst_structure_get_uint64(s, "duration", &dur));
  EXPECT_EQ(ts, 12 * GST_SECOND);
  EXPECT_EQ(stream, 102 * GST_SECOND);  // time + (ts - start)
  EXPECT_EQ(running, 4 * GST_SECOND);   // base + (ts - start)
  EXPECT_EQ(dur, GST_SECOND / 2);
  gst_structure_free(s);
  s = gst::timed_structure("x", seg, GST_CLOCK_TIME_NONE, GST_CLOCK_TIME_NONE);
  gst_structure_get_uint64(s, "running-time", &running);
  EXPECT_EQ(running, GST_CLOCK_TIME_NONE);
  gst_structure_free(s);
}

// The path properties of every mimic element are marked, with what they name, and no other
// string property is; elements that do not use the skeleton (filesrc) declare nothing.
TEST(ElementPaths, EveryPathPropertyOfThePluginIsMarked) {
  mimic_test::init_gst();
  const std::map<std::string, gst::PathKind> paths = {
      {"markertrack.profile", gst::PathKind::input},
      {"seqbuffer.ranges-location", gst::PathKind::input},
      {"ipca.model-location", gst::PathKind::both},
      {"ipca.initial-location", gst::PathKind::input},
      {"ipca.initial-ranges-location", gst::PathKind::input},
      {"lda-synth.model-location", gst::PathKind::both},
      {"lda-synth.state-location", gst::PathKind::both},  // the deprecated alias
      {"servosink.profile", gst::PathKind::input},
      {"servosink.log-location", gst::PathKind::output},
  };
  std::size_t found = 0;
  for (const char* name : {"humanoidsrc", "markertrack", "seqbuffer", "ipca", "lda-synth",
                           "skeletonrender", "markerenc", "markerparse", "servosink"}) {
    GstElement* e = gst_element_factory_make(name, nullptr);
    ASSERT_NE(e, nullptr) << name;
    guint n = 0;
    GParamSpec** specs = g_object_class_list_properties(G_OBJECT_GET_CLASS(e), &n);
    for (guint i = 0; i < n; ++i) {
      GParamSpec* ps = specs[i];
      if (ps->owner_type != G_OBJECT_TYPE(e)) continue;  // GstObject's name, basesink's sync...
      EXPECT_TRUE(gst::paths_declared(ps)) << name << "." << ps->name;
      const auto it = paths.find(std::string(name) + "." + ps->name);
      EXPECT_EQ(gst::path_kind(ps), it == paths.end() ? gst::PathKind::none : it->second)
          << name << "." << ps->name;
      found += it != paths.end();
    }
    g_free(specs);
    gst_object_unref(e);
  }
  EXPECT_EQ(found, paths.size());
  GstElement* f = gst_element_factory_make("filesrc", nullptr);
  ASSERT_NE(f, nullptr);
  EXPECT_FALSE(gst::paths_declared(spec(f, "location")));
  gst_object_unref(f);
}

// The renamed properties keep their old names for one release: markertrack's `meta` (whether to
// attach MimicMarkersMeta; `meta` means which meta to read on seqbuffer and markerenc) and
// lda-synth's `state-location` (its file is a model, as ipca's is).
TEST(ElementPaths, OldPropertyNamesAreDeprecatedAliases) {
  mimic_test::init_gst();
  GstElement* track = gst_element_factory_make("markertrack", nullptr);
  GstElement* synth = gst_element_factory_make("lda-synth", nullptr);
  ASSERT_NE(track, nullptr);
  ASSERT_NE(synth, nullptr);
  EXPECT_NE(spec(track, "meta")->flags & G_PARAM_DEPRECATED, 0u);
  EXPECT_NE(spec(synth, "state-location")->flags & G_PARAM_DEPRECATED, 0u);
  g_object_set(track, "meta", FALSE, nullptr);
  g_object_set(synth, "state-location", "/m/take.lda", nullptr);
  gboolean attach = TRUE;
  gchar* model = nullptr;
  g_object_get(track, "attach-meta", &attach, nullptr);
  g_object_get(synth, "model-location", &model, nullptr);
  EXPECT_FALSE(attach);
  EXPECT_STREQ(model, "/m/take.lda");
  g_free(model);
  gst_object_unref(track);
  gst_object_unref(synth);
}
