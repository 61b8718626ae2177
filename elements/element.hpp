// The element skeleton: what every mimic element is built from (docs/architecture.md, "How an
// element is built").
//
//   Properties<Settings>  a declared property table (name, nick, blurb, field, range, default,
//                         when it may change, is it a path); install, set, get, the deprecated
//                         aliases and the log of every change are made from it. The default is
//                         the Settings field's initialiser, as in gst-plugins-rs.
//   enum_type<E>()        one GEnum registration (once per process, marked as plugin API).
//   timed_structure()     an element message's time fields, as gst-plugins-good's `level` posts.
//   guard<F, "name">      the exception boundary: a vfunc or callback whose C++ exceptions become
//                         an element error naming the element, the property and the file
//                         (pad_guard for pad functions; sink_event_guard for a plain element's
//                         sink event function, which runs only while the element has a State).
//   reading()/writing()   name the property and the file a piece of work concerns, for that error.
//   change_state()        start()/stop() for elements that have no such vfuncs (plain GstElement).
//   Lifecycle<GstFoo>     the instance's Settings* and State*: made, dropped, finalized; the
//                         default start/stop vfuncs and change_state; the class's debug
//                         category, metadata and pad templates (ElementInfo), a plain
//                         element's "sink" and "src" pads.
//   Instance<Parent, ...> the instance struct's common part, and MIMIC_ELEMENT the GObject type,
//                         its registration and `Life` (docs/architecture.md, step 2).
//
// The locking rule: Settings are guarded by the object lock (GST_OBJECT_LOCK; ObjectLock, copy());
// State belongs to the streaming thread: made in start(), dropped in stop(), never touched by
// set_property. A property that must reach a running element is picked up by the streaming thread
// from the Settings (or from a hand-over slot under the object lock), never written into its State.
#pragma once

#include <gst/gst.h>

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <functional>
#include <initializer_list>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "elements/path_mark.hpp"

namespace mimic::gst {

// ---- locking -----------------------------------------------------------------------------------

// The object lock for a scope (exception safe).
class ObjectLock {
 public:
  explicit ObjectLock(gpointer object) : object_(GST_OBJECT(object)) { GST_OBJECT_LOCK(object_); }
  ~ObjectLock() { GST_OBJECT_UNLOCK(object_); }
  ObjectLock(const ObjectLock&) = delete;
  ObjectLock& operator=(const ObjectLock&) = delete;

 private:
  GstObject* object_;
};

// A pad's stream lock for a scope (exception safe).
class StreamLock {
 public:
  explicit StreamLock(GstPad* pad) : pad_(pad) { GST_PAD_STREAM_LOCK(pad_); }
  ~StreamLock() { GST_PAD_STREAM_UNLOCK(pad_); }
  StreamLock(const StreamLock&) = delete;
  StreamLock& operator=(const StreamLock&) = delete;

 private:
  GstPad* pad_;
};

// A copy of `value` taken under the object lock of `object`.
template <class T>
T copy(gpointer object, const T& value) {
  ObjectLock lock(object);
  return value;
}

// ---- pads --------------------------------------------------------------------------------------

// An always pad template with caps from a caps string (elements/streams.hpp has them).
void add_pad_template(GstElementClass* klass, const char* name, GstPadDirection direction,
                      const char* caps);

// The pad functions of add_pad() (nullptr: GStreamer's default), each through pad_guard<>.
struct PadFunctions {
  GstPadChainFunction chain = nullptr;
  GstPadEventFunction event = nullptr;
  GstPadQueryFunction query = nullptr;
};
// The pad `name` of a plain GstElement, made from its class's pad template of that name, with
// these functions, and added to it; a src pad has fixed caps (the element sets them).
//   self->sinkpad = add_pad(GST_ELEMENT(self), "sink", {.chain = pad_guard<chain, "chain">});
GstPad* add_pad(GstElement* element, const char* name, const PadFunctions& functions = {});

// ---- the element type --------------------------------------------------------------------------

// The common part of every element's instance struct: the parent instance first (GObject's
// layout), the Settings (the object lock; an element without properties leaves them out) and the
// State (the streaming thread: made in start(), dropped in stop()). An element adds its own
// fields (a plain GstElement its `GstPad* sinkpad; GstPad* srcpad;`):
//   struct _GstFoo : mimic::gst::Instance<GstBaseTransform, State, Settings> {};
// GObject allocates it zeroed and never runs a constructor: fields are plain data, set in init.
template <class Parent, class State, class Settings = void>
struct Instance {
  Parent parent;
  Settings* settings;
  State* state;
};
template <class Parent, class State>
struct Instance<Parent, State, void> {
  Parent parent;
  State* state;
};

// What gst-inspect-1.0 shows of an element class, and its debug category (named as the element),
// in this order (the metadata's as gst_element_class_set_static_metadata() takes it):
//   Life::class_init(klass, {&foo_debug, "mimic foo", "Foo", "Filter/Analyzer/Metadata",
//                            "What foo does", MIMIC_SEQUENCE_CAPS, MIMIC_MARKERS_CAPS});
struct ElementInfo {
  GstDebugCategory** category;  // the file's GST_DEBUG_CATEGORY_STATIC, made by class_init
  const char* debug;            // the debug category's description
  const char* longname;         // "Long-name", "Klass" and "Description" (the author is
  const char* classification;   // MIMIC_AUTHOR)
  const char* description;
  const char* sink = nullptr;  // the caps of the always pad "sink" (elements/streams.hpp), if any
  const char* src = nullptr;   // the same for "src"
};
// Class init's common part: the debug category `name`, the metadata, the pad templates.
void describe_element(gpointer klass, const char* name, const ElementInfo& info);

void register_metas();  // elements/streams.hpp

// The element type `Type` (G_DECLARE_FINAL_TYPE's `type_prefix` and `UPPER`: GST_UPPER() casts),
// a final subclass of `Parent` (its GType `PARENT_GTYPE`), registered as the element `name` by
// gst_element_register_<reg>() (elements/elements.hpp), and `Life`, its Lifecycle. It follows the
// instance struct (`struct _Type : Instance<...>`); the file then defines type_prefix_class_init
// (Life::class_init) and type_prefix_init (Life::init).
#define MIMIC_ELEMENT(Type, type_prefix, UPPER, Parent, PARENT_GTYPE, reg, name)                \
  G_DECLARE_FINAL_TYPE(Type, type_prefix, GST, UPPER, Parent)                                   \
  G_DEFINE_TYPE(Type, type_prefix, PARENT_GTYPE)                                                \
  namespace {                                                                                   \
  constexpr char type_prefix##_element_name[] = name;                                           \
  }                                                                                             \
  GST_ELEMENT_REGISTER_DEFINE_WITH_CODE(reg, type_prefix##_element_name, GST_RANK_NONE,         \
                                        type_prefix##_get_type(), mimic::gst::register_metas()) \
  using Life = mimic::gst::Lifecycle<Type, type_prefix##_element_name>;

// ---- the lifecycle -----------------------------------------------------------------------------

// What an element's instance owns, made and dropped in one place. The instance struct holds
//   Settings* settings;  // the object lock (an element without properties may leave it out)
//   State* state;        // the streaming thread: made in start(), dropped in stop()
// (Instance<Parent, State, Settings>) and Lifecycle<GstFoo, name> does the rest:
//   class_init(klass, info[, also])
//                              the debug category, metadata and pad templates of `info`;
//                              finalize drops the State and the Settings (and calls `also` for
//                              whatever else the element owns), then chains up;
//   install(klass, properties[, accept, changed])
//                              Properties<Settings>::install() with the element's category;
//   init(self)                 in instance_init: default Settings, no State;
//   init(self, sink, src)      the same, and a plain element's pads "sink" and "src" (add_pad);
//   state_for(self, buffer)    a chain function's State (nullptr when stopped: flushing);
//   make(self), adopt(self, st), drop(self)
//                              start's and stop's work: a default State, a prepared one, none
//                              (an element whose State is shared with another thread takes its
//                              lock around them: lda-synth the stream lock, servosink its mutex);
//   start<Base>, stop<Base>    default vfuncs of a base class (GstBaseTransform, GstBaseSrc,
//                              GstBaseSink, GstAggregator, ...): make(), drop();
//   change_state<start, stop>  for a plain GstElement: mimic::gst::change_state() with
//                              start_element/stop_element (make/drop) unless the element passes
//                              its own;
//   settings_of(object)        the Settings, for Properties<Settings>::install().
template <class Instance, const char* name = nullptr>
class Lifecycle {
  template <class I>
  struct SettingsOf {
    using type = void;
  };
  template <class I>
  requires requires(I* i) { i->settings; }
  struct SettingsOf<I> {
    using type = std::remove_pointer_t<decltype(I::settings)>;
  };

 public:
  using State = std::remove_pointer_t<decltype(Instance::state)>;
  using Settings = typename SettingsOf<Instance>::type;
  static constexpr bool has_settings = !std::is_void_v<Settings>;

  static Instance* self(gpointer object) { return reinterpret_cast<Instance*>(object); }

  static void class_init(gpointer klass, const ElementInfo& info,
                         void (*also)(Instance*) = nullptr) {
    static_assert(name != nullptr, "Lifecycle<Type, name> (MIMIC_ELEMENT)");
    describe_element(klass, name, info);
    category_ = *info.category;
    parent_ = g_type_class_peek_parent(klass);
    also_ = also;
    G_OBJECT_CLASS(klass)->finalize = finalize;
  }
  template <class Table>
  static void install(gpointer klass, const Table& properties,
                      typename Table::Accept accept = nullptr,
                      typename Table::Changed changed = nullptr) requires has_settings {
    properties.install(G_OBJECT_CLASS(klass), category_, settings_of, accept, changed);
  }
  static void init(Instance* self) {
    if constexpr (has_settings) self->settings = new Settings();
    self->state = nullptr;
  }
  static void init(Instance* self, const PadFunctions& sink, const PadFunctions& src = {}) {
    init(self);
    self->sinkpad = add_pad(GST_ELEMENT(self), "sink", sink);
    self->srcpad = add_pad(GST_ELEMENT(self), "src", src);
  }

  static State& make(Instance* self) {
    drop(self);
    self->state = new State();
    return *self->state;
  }
  // The State a chain function works on; nullptr when the element is stopped (no State), and then
  // the buffer is dropped and the chain returns GST_FLOW_FLUSHING:
  //   State* st = Life::state_for(self, buf);
  //   if (!st) return GST_FLOW_FLUSHING;
  static State* state_for(Instance* self, GstBuffer* buffer) {
    if (!self->state) gst_buffer_unref(buffer);
    return self->state;
  }
  static void adopt(Instance* self, std::unique_ptr<State> state) {
    drop(self);
    self->state = state.release();
  }
  static void drop(Instance* self) {
    delete self->state;
    self->state = nullptr;
  }

  template <class Base>
  static gboolean start(Base* base) {
    make(self(base));
    return TRUE;
  }
  template <class Base>
  static gboolean stop(Base* base) {
    drop(self(base));
    return TRUE;
  }
  static bool start_element(GstElement* element) {
    make(self(element));
    return true;
  }
  static void stop_element(GstElement* element) { drop(self(element)); }

  // Defined after this class (it needs mimic::gst::change_state).
  template <bool (*Start)(GstElement*) = start_element, void (*Stop)(GstElement*) = stop_element>
  static GstStateChangeReturn change_state(GstElement* element, GstStateChange transition);

  static auto& settings_of(GObject* object) requires has_settings {
    return *self(object)->settings;
  }

  // The parent class (G_DEFINE_TYPE's parent_class), for chaining up.
  static gpointer parent_class() { return parent_; }

 private:
  static void finalize(GObject* object) {
    Instance* s = self(object);
    drop(s);
    if (also_) also_(s);
    if constexpr (has_settings) {
      delete s->settings;
      s->settings = nullptr;
    }
    G_OBJECT_CLASS(parent_)->finalize(object);
  }

  static inline gpointer parent_ = nullptr;
  static inline void (*also_)(Instance*) = nullptr;
  static inline GstDebugCategory* category_ = nullptr;
};

// ---- the exception boundary --------------------------------------------------------------------

// A failure that concerns a property and the file it names; see reading() and writing().
class PropertyError : public std::runtime_error {
 public:
  enum class Doing { reading, writing };
  PropertyError(std::string property, std::string path, Doing doing, const std::string& message);
  const std::string& property() const { return property_; }
  const std::string& path() const { return path_; }
  Doing doing() const { return doing_; }
  const std::string& message() const { return message_; }

 private:
  std::string property_, path_;
  Doing doing_;
  std::string message_;
};

// One readable line for the exception being handled (call inside a catch block): what() of a
// mimic::Error, "out of memory (std::bad_alloc)", the system's words for a filesystem_error, ...
std::string describe_current_exception() noexcept;

// Runs `work`; whatever it throws comes out as a PropertyError naming `property` and `path`.
template <class F>
decltype(auto) with_file(const char* property, const std::string& path, PropertyError::Doing doing,
                         F&& work) {
  try {
    return std::forward<F>(work)();
  } catch (const PropertyError&) {
    throw;
  } catch (...) {
    throw PropertyError(property, path, doing, describe_current_exception());
  }
}
template <class F>
decltype(auto) reading(const char* property, const std::string& path, F&& work) {
  return with_file(property, path, PropertyError::Doing::reading, std::forward<F>(work));
}
template <class F>
decltype(auto) writing(const char* property, const std::string& path, F&& work) {
  return with_file(property, path, PropertyError::Doing::writing, std::forward<F>(work));
}

// Inside a catch block: throws the exception being handled again as a PropertyError naming
// `property` and `path` (for code that reports mimic::Error itself and leaves the rest, a
// filesystem_error or std::bad_alloc, to the exception boundary).
[[noreturn]] void rethrow_for(const char* property, const std::string& path,
                              PropertyError::Doing doing);

// Posts the exception being handled as an element error of `element` (call inside a catch
// block): the text names the property and the file when the exception is a PropertyError, the
// debug part names the element and `where` (the vfunc). Never throws.
void post_current_exception(GstElement* element, const char* where) noexcept;

// A string literal as a template argument (the vfunc's name in guard<>).
template <std::size_t N>
struct Name {
  char text[N];
  constexpr Name(const char (&s)[N]) { std::copy_n(s, N, text); }  // NOLINT: implicit on purpose
};

template <class R>
constexpr R failure_value() {
  if constexpr (std::is_same_v<R, GstFlowReturn>)
    return GST_FLOW_ERROR;
  else if constexpr (std::is_same_v<R, GstStateChangeReturn>)
    return GST_STATE_CHANGE_FAILURE;
  else if constexpr (std::is_pointer_v<R>)
    return nullptr;
  else
    return R(FALSE);  // gboolean
}

template <auto F, Name where, int element_arg>
struct Guard;
template <class R, class... A, R (*F)(A...), Name where, int element_arg>
struct Guard<F, where, element_arg> {
  static R call(A... a) noexcept {
    try {
      return F(a...);
    } catch (...) {
      auto args = std::forward_as_tuple(a...);
      post_current_exception(GST_ELEMENT(std::get<element_arg>(args)), where.text);
      if constexpr (!std::is_void_v<R>) return failure_value<R>();
    }
  }
};

// The exception boundary for a vfunc or callback whose first argument is the element:
//   bc->start = guard<start, "start">;
// Any exception becomes an element error and the vfunc's failure value (FALSE, GST_FLOW_ERROR,
// GST_STATE_CHANGE_FAILURE, NULL).
template <auto F, Name where>
inline constexpr auto guard = &Guard<F, where, 0>::call;
// The same for pad functions (pad, parent, ...): the element is the parent.
template <auto F, Name where>
inline constexpr auto pad_guard = &Guard<F, where, 1>::call;

// A plain element's sink event function over its State (elements with pads of their own: a
// chain takes its State with Life::state_for): while the element is stopped (no State: before
// start, after stop) the event gets GStreamer's default handling; else the element's
//   gboolean sink_event(GstFoo* self, State& st, GstPad* pad, GstEvent* event);
// runs inside the exception boundary (pad_guard):
//   Life::init(self, {.chain = ..., .event = sink_event_guard<sink_event, "sink event">});
template <auto F, Name where>
struct SinkEvent;
template <class Instance, class State, gboolean (*F)(Instance*, State&, GstPad*, GstEvent*),
          Name where>
struct SinkEvent<F, where> {
  static gboolean call(GstPad* pad, GstObject* parent, GstEvent* event) {
    auto* self = reinterpret_cast<Instance*>(parent);
    if (!self->state) return gst_pad_event_default(pad, parent, event);
    return F(self, *self->state, pad, event);
  }
};
template <auto F, Name where>
inline constexpr auto sink_event_guard = pad_guard<&SinkEvent<F, where>::call, where>;

// ---- properties --------------------------------------------------------------------------------

// When a property may change (GST_PARAM_MUTABLE_*: what gst-inspect-1.0 shows).
enum class Mutable { ready, paused, playing };

struct Fraction {
  gint n = 0, d = 1;
  bool operator==(const Fraction&) const = default;
};

// The property table of an element whose properties are the fields of `S` (its Settings).
//
//   static const Properties<Settings>& properties() {
//     static const auto p = Properties<Settings>()
//         .number("k", "k", "Eigen behaviours used", &Settings::k, 1u, 4096u, Mutable::ready)
//         .path("model-location", "Model location", "...", &Settings::model, PathKind::both,
//               Mutable::ready);
//     return p;
//   }
//   ... in class_init: properties().install(gobject_class, debug_category, settings_of);
//
// Writable properties are set under the object lock and logged (GST_INFO: "name: old -> new");
// a change beyond what `Mutable` allows is kept and logged as taking effect at the next start,
// unless the element applies it while running (live()). An alias is a deprecated old name that
// reads and writes its new property, with a warning.
template <class S>
class Properties {
 public:
  using SettingsOf = S& (*)(GObject*);
  // Called outside the lock with the settings as they would be; false refuses the change (the
  // hook says why, e.g. with a warning).
  using Accept = bool (*)(GObject*, const S& next, const char* name);
  // Called outside the lock after a change.
  using Changed = void (*)(GObject*, const S& now, const char* name);
  using Reader = void (*)(GObject*, GValue*);

  Properties& boolean(const char* name, const char* nick, const char* blurb, bool S::*f,
                      Mutable when) {
    return add([=](const char* n, const char* b,
                   GParamFlags fl) { return g_param_spec_boolean(n, nick, b, S{}.*f, fl); },
               name, blurb, when, [f](S& s, const GValue* v) { s.*f = g_value_get_boolean(v); },
               [f](const S& s, GValue* v) { g_value_set_boolean(v, s.*f); });
  }

  // int, guint, gint64, guint64 or double; the default is the field's initialiser.
  template <class T>
  Properties& number(const char* name, const char* nick, const char* blurb, T S::*f,
                     std::type_identity_t<T> min, std::type_identity_t<T> max, Mutable when) {
    return add([=](const char* n, const char* b,
                   GParamFlags fl) { return number_spec<T>(n, nick, b, min, max, S{}.*f, fl); },
               name, blurb, when, [f](S& s, const GValue* v) { s.*f = number_get<T>(v); },
               [f](const S& s, GValue* v) { number_set<T>(v, s.*f); });
  }

  // A read-only number the element keeps in the Settings (a counter, written by the streaming
  // thread under the object lock): 0 up to the type's maximum.
  template <class T>
  Properties& readonly(const char* name, const char* nick, const char* blurb, T S::*f) {
    return add(
        [=](const char* n, const char* b, GParamFlags fl) {
          return number_spec<T>(n, nick, b, T(0), std::numeric_limits<T>::max(), S{}.*f, fl);
        },
        name, blurb, std::nullopt, nullptr, [f](const S& s, GValue* v) { number_set<T>(v, s.*f); });
  }

  // A read-only property read by `reader` without the object lock held (it takes what it needs).
  Properties& readonly(GParamSpec* pspec, Reader reader) {
    Entry e;
    e.pspec = g_param_spec_ref_sink(pspec);
    e.read = reader;
    entries_.push_back(std::move(e));
    return *this;
  }

  // A string; an empty field reads as NULL when the default is empty, and NULL sets the default.
  Properties& string(const char* name, const char* nick, const char* blurb, std::string S::*f,
                     Mutable when) {
    return string_entry(name, nick, blurb, f, when, PathKind::none);
  }
  // A string that names a file (marked for pipelines/spec, which resolves it against the
  // pipeline file's folder).
  Properties& path(const char* name, const char* nick, const char* blurb, std::string S::*f,
                   PathKind kind, Mutable when) {
    return string_entry(name, nick, blurb, f, when, kind);
  }

  template <class E>
  Properties& enumeration(const char* name, const char* nick, const char* blurb, E S::*f,
                          GType type, Mutable when) {
    return add([=](const char* n, const char* b,
                   GParamFlags fl) { return g_param_spec_enum(n, nick, b, type, int(S{}.*f), fl); },
               name, blurb, when, [f](S& s, const GValue* v) { s.*f = E(g_value_get_enum(v)); },
               [f](const S& s, GValue* v) { g_value_set_enum(v, int(s.*f)); });
  }

  Properties& fraction(const char* name, const char* nick, const char* blurb, Fraction S::*f,
                       Fraction min, Fraction max, Mutable when) {
    return add(
        [=](const char* n, const char* b, GParamFlags fl) {
          const Fraction d = S{}.*f;
          return gst_param_spec_fraction(n, nick, b, min.n, min.d, max.n, max.d, d.n, d.d, fl);
        },
        name, blurb, when,
        [f](S& s, const GValue* v) {
          s.*f = {gst_value_get_fraction_numerator(v), gst_value_get_fraction_denominator(v)};
        },
        [f](const S& s, GValue* v) { gst_value_set_fraction(v, (s.*f).n, (s.*f).d); });
  }

  // The last property added is applied by the element while running (its Accept or Changed
  // hook, or the streaming thread reading it): no "takes effect at the next start" log.
  Properties& live() {
    entries_.back().live = true;
    return *this;
  }

  // `old_name` is a deprecated name of `name` (already added): it reads and writes `name`, with a
  // warning when it is set, for one release (G_PARAM_DEPRECATED: pipelines/spec leaves it alone).
  Properties& alias(const char* old_name, const char* name) {
    for (std::size_t i = 0; i < entries_.size(); ++i) {
      const Entry& target = entries_[i];
      if (g_strcmp0(target.pspec->name, name) != 0) continue;
      Entry e;
      const std::string blurb = std::string("Deprecated: the old name of '") + name +
                                "', which it reads and writes (removed in the next release)";
      e.pspec = g_param_spec_ref_sink(target.make(
          old_name, blurb.c_str(),
          GParamFlags((target.pspec->flags & ~G_PARAM_STATIC_STRINGS) | G_PARAM_DEPRECATED)));
      e.target = guint(i + 1);
      e.warned = std::make_shared<std::atomic<bool>>(false);
      entries_.push_back(std::move(e));
      return *this;
    }
    g_error("alias %s: no property %s", old_name, name);
  }

  // Installs the properties into the class and makes them its set_property/get_property. The
  // changes are logged in `category`; `settings_of` finds an instance's Settings.
  void install(GObjectClass* klass, GstDebugCategory* category, SettingsOf settings_of,
               Accept accept = nullptr, Changed changed = nullptr) const {
    auto* self = const_cast<Properties*>(this);
    self->category_ = category;
    self->settings_of_ = settings_of;
    self->accept_ = accept;
    self->changed_ = changed;
    const GType type = G_OBJECT_CLASS_TYPE(klass);
    g_type_set_qdata(type, table_quark(), self);
    mark_paths_declared(type);
    klass->set_property = set_property;
    klass->get_property = get_property;
    for (std::size_t i = 0; i < entries_.size(); ++i)
      g_object_class_install_property(klass, guint(i + 1), entries_[i].pspec);
  }

 private:
  struct Entry {
    GParamSpec* pspec = nullptr;
    std::function<GParamSpec*(const char* name, const char* blurb, GParamFlags)> make;
    std::function<void(S&, const GValue*)> set;
    std::function<void(const S&, GValue*)> get;
    Reader read = nullptr;
    std::optional<Mutable> when;
    bool live = false;
    guint target = 0;  // an alias: the id of its property
    std::shared_ptr<std::atomic<bool>> warned;
  };

  static GParamFlags flags_of(std::optional<Mutable> when) {
    if (!when) return GParamFlags(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS);
    const int m = *when == Mutable::ready    ? GST_PARAM_MUTABLE_READY
                  : *when == Mutable::paused ? GST_PARAM_MUTABLE_PAUSED
                                             : GST_PARAM_MUTABLE_PLAYING;
    return GParamFlags(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | m);
  }

  template <class Make, class Set, class Get>
  Properties& add(Make make, const char* name, const char* blurb, std::optional<Mutable> when,
                  Set set, Get get) {
    Entry e;
    e.make = make;
    e.pspec = g_param_spec_ref_sink(make(name, blurb, flags_of(when)));
    if constexpr (!std::is_null_pointer_v<Set>) e.set = set;
    e.get = get;
    e.when = when;
    entries_.push_back(std::move(e));
    return *this;
  }

  Properties& string_entry(const char* name, const char* nick, const char* blurb, std::string S::*f,
                           Mutable when, PathKind kind) {
    add(
        [=](const char* n, const char* b, GParamFlags fl) {
          const std::string d = S{}.*f;
          GParamSpec* ps = g_param_spec_string(n, nick, b, d.empty() ? nullptr : d.c_str(), fl);
          if (kind != PathKind::none) mark_path(ps, kind);
          return ps;
        },
        name, blurb, when,
        [f](S& s, const GValue* v) {
          const gchar* t = g_value_get_string(v);
          s.*f = t ? std::string(t) : S{}.*f;
        },
        [f](const S& s, GValue* v) {
          const std::string& t = s.*f;
          g_value_set_string(v, t.empty() && (S{}.*f).empty() ? nullptr : t.c_str());
        });
    return *this;
  }

  template <class T>
  static GParamSpec* number_spec(const char* n, const char* nick, const char* b, T min, T max,
                                 T def, GParamFlags fl) {
    if constexpr (std::is_same_v<T, double>)
      return g_param_spec_double(n, nick, b, min, max, def, fl);
    else if constexpr (std::is_same_v<T, gint>)
      return g_param_spec_int(n, nick, b, min, max, def, fl);
    else if constexpr (std::is_same_v<T, guint>)
      return g_param_spec_uint(n, nick, b, min, max, def, fl);
    else if constexpr (std::is_same_v<T, gint64>)
      return g_param_spec_int64(n, nick, b, min, max, def, fl);
    else {
      static_assert(std::is_same_v<T, guint64>, "int, guint, gint64, guint64 or double");
      return g_param_spec_uint64(n, nick, b, min, max, def, fl);
    }
  }
  template <class T>
  static T number_get(const GValue* v) {
    if constexpr (std::is_same_v<T, double>)
      return g_value_get_double(v);
    else if constexpr (std::is_same_v<T, gint>)
      return g_value_get_int(v);
    else if constexpr (std::is_same_v<T, guint>)
      return g_value_get_uint(v);
    else if constexpr (std::is_same_v<T, gint64>)
      return g_value_get_int64(v);
    else
      return g_value_get_uint64(v);
  }
  template <class T>
  static void number_set(GValue* v, T x) {
    if constexpr (std::is_same_v<T, double>)
      g_value_set_double(v, x);
    else if constexpr (std::is_same_v<T, gint>)
      g_value_set_int(v, x);
    else if constexpr (std::is_same_v<T, guint>)
      g_value_set_uint(v, x);
    else if constexpr (std::is_same_v<T, gint64>)
      g_value_set_int64(v, x);
    else
      g_value_set_uint64(v, x);
  }

  static GQuark table_quark() { return g_quark_from_static_string("mimic-property-table"); }
  static const Properties* table_of(GParamSpec* pspec) {
    return static_cast<const Properties*>(g_type_get_qdata(pspec->owner_type, table_quark()));
  }

  static void set_property(GObject* o, guint id, const GValue* v, GParamSpec* pspec) {
    const Properties* t = table_of(pspec);
    if (!t || id == 0 || id > t->entries_.size()) {
      G_OBJECT_WARN_INVALID_PROPERTY_ID(o, id, pspec);
      return;
    }
    t->set(o, id, v, pspec);
  }
  static void get_property(GObject* o, guint id, GValue* v, GParamSpec* pspec) {
    const Properties* t = table_of(pspec);
    if (!t || id == 0 || id > t->entries_.size()) {
      G_OBJECT_WARN_INVALID_PROPERTY_ID(o, id, pspec);
      return;
    }
    t->get(o, id, v);
  }

  // The entry of `id`, or the one its alias stands for; setting through an alias warns (once per
  // process), reading does not (gst-inspect-1.0 reads every property).
  const Entry& resolve(GObject* o, guint id, bool setting) const {
    const Entry& e = entries_[id - 1];
    if (!e.target) return e;
    const Entry& t = entries_[e.target - 1];
    if (setting && !e.warned->exchange(true))
      g_warning("%s: property '%s' is deprecated, use '%s' (the old name goes in the next release)",
                GST_OBJECT_NAME(o), e.pspec->name, t.pspec->name);
    return t;
  }

  void get(GObject* o, guint id, GValue* v) const noexcept {
    try {
      const Entry& e = resolve(o, id, false);
      if (e.read) {
        e.read(o, v);
        return;
      }
      ObjectLock lock(o);
      e.get(settings_of_(o), v);
    } catch (...) {
      g_warning("%s: cannot read property '%s': %s", GST_OBJECT_NAME(o),
                entries_[id - 1].pspec->name, describe_current_exception().c_str());
    }
  }

  void set(GObject* o, guint id, const GValue* v, GParamSpec* asked) const noexcept {
    try {
      const Entry& e = resolve(o, id, true);
      if (!e.set) return;
      const char* name = e.pspec->name;
      S& s = settings_of_(o);
      S next;
      GValue old = G_VALUE_INIT;
      g_value_init(&old, G_PARAM_SPEC_VALUE_TYPE(e.pspec));
      GstState state;
      {
        ObjectLock lock(o);
        e.get(s, &old);
        next = s;
        state = GST_STATE(o);
      }
      e.set(next, v);
      if (accept_ && !accept_(o, next, name)) {
        g_value_unset(&old);
        return;
      }
      {
        ObjectLock lock(o);
        e.set(s, v);
      }
      gchar* before = g_strdup_value_contents(&old);
      gchar* after = g_strdup_value_contents(v);
      const bool same = g_param_values_cmp(e.pspec, &old, v) == 0;
      g_value_unset(&old);
      const GstState limit = *e.when == Mutable::ready    ? GST_STATE_READY
                             : *e.when == Mutable::paused ? GST_STATE_PAUSED
                                                          : GST_STATE_PLAYING;
      if (same)
        GST_CAT_DEBUG_OBJECT(category_, o, "%s: %s (unchanged)", name, after);
      else if (state > limit && !e.live)
        GST_CAT_WARNING_OBJECT(category_, o,
                               "%s: %s -> %s while %s: it takes effect at the next start", name,
                               before, after, gst_element_state_get_name(state));
      else
        GST_CAT_INFO_OBJECT(category_, o, "%s: %s -> %s", name, before, after);
      g_free(before);
      g_free(after);
      if (changed_) changed_(o, next, name);
    } catch (...) {
      g_warning("%s: property '%s' refused: %s", GST_OBJECT_NAME(o), asked->name,
                describe_current_exception().c_str());
    }
  }

  std::vector<Entry> entries_;
  GstDebugCategory* category_ = nullptr;
  SettingsOf settings_of_ = nullptr;
  Accept accept_ = nullptr;
  Changed changed_ = nullptr;
};

// ---- enums -------------------------------------------------------------------------------------

template <class E>
struct EnumValue {
  E value;
  const char* nick;         // what gst-launch-1.0 and pipeline files accept
  const char* description;  // what gst-inspect-1.0 shows
};

// Registers the GEnum `name` once (a second copy of this code in the process, as in the tests,
// finds it registered) and marks it as plugin API, so gst-inspect-1.0 documents it.
GType register_enum(const char* name, const GEnumValue* values);

// The GType of enum E under `name`, registered by the first call (later calls, from a second
// property table or a second copy of this code, find it). The values are data, declared one per
// line beside the property table that uses them, and the table names the type:
//   constexpr EnumValue<IpcaMode> mode_values[] = {
//       {IpcaMode::train, "train", "Learn labelled sequences"}, ...};
//   .enumeration("mode", "Mode", "...", &S::mode, enum_type("GstIpcaMode", mode_values), ...)
// (a list made at run time, as servosink's devices: enum_type<E>(name, vector)).
template <class E, class List = std::initializer_list<EnumValue<E>>>
GType enum_type(const char* name, const List& values) {
  if (const GType known = g_type_from_name(name)) return known;
  // GLib keeps the array: it lives as long as the process.
  auto* v = new GEnumValue[std::size(values) + 1];
  std::size_t i = 0;
  for (const EnumValue<E>& e : values) v[i++] = {int(e.value), e.description, e.nick};
  v[i] = {0, nullptr, nullptr};
  return register_enum(name, v);
}
template <class E, std::size_t N>
GType enum_type(const char* name, const EnumValue<E> (&values)[N]) {
  return enum_type<E, EnumValue<E>[N]>(name, values);
}

// ---- messages ----------------------------------------------------------------------------------

// A structure `name` with the time fields of gst-plugins-good's `level` messages: timestamp,
// stream-time, running-time and duration (guint64 nanoseconds; GST_CLOCK_TIME_NONE when unknown),
// for the time `ts` of `segment`. Add the element's own fields, then post_element_message().
GstStructure* timed_structure(const char* name, const GstSegment& segment, GstClockTime ts,
                              GstClockTime duration);
void post_element_message(GstElement* element, GstStructure* s);

// A field `name` of `s` holding an array (GstValueArray) of strings or doubles.
void set_array(GstStructure* s, const char* name, const std::vector<std::string>& values);
void set_array(GstStructure* s, const char* name, const std::vector<double>& values);

// The running time of `ts` in `segment`, in seconds (NaN when it has none).
double running_seconds(const GstSegment& segment, GstClockTime ts);
// How late `element` is with `ts` now: its clock's running time minus the running time of `ts`,
// in seconds; nullopt without a clock or a running time.
std::optional<double> lateness_seconds(GstElement* element, const GstSegment& segment,
                                       GstClockTime ts);

// ---- caps and states ---------------------------------------------------------------------------

// change_state for a plain GstElement: `start` before READY -> PAUSED activates the pads (false
// after an element error fails the change), `stop` after PAUSED -> READY deactivated them (no
// streaming thread runs any more), and after a failed READY -> PAUSED.
GstStateChangeReturn change_state(GstElement* element, GstStateChange transition,
                                  GstElementClass* parent_class, bool (*start)(GstElement*),
                                  void (*stop)(GstElement*));

template <class Instance, const char* name>
template <bool (*Start)(GstElement*), void (*Stop)(GstElement*)>
GstStateChangeReturn Lifecycle<Instance, name>::change_state(GstElement* element,
                                                             GstStateChange transition) {
  return mimic::gst::change_state(element, transition, GST_ELEMENT_CLASS(parent_), Start, Stop);
}

// The caps of a CAPS event (owned by the event).
inline GstCaps* caps_of(GstEvent* caps_event) {
  GstCaps* caps = nullptr;
  gst_event_parse_caps(caps_event, &caps);
  return caps;
}

// Pushes a stream-start on `srcpad` when none was sent (the element's own stream id), then
// `caps`; false when downstream refused the caps.
bool push_stream_start_and_caps(GstPad* srcpad, GstCaps* caps);
// Pushes a TIME segment from 0 on `srcpad`; true (the segment is sent, whatever downstream said).
bool push_time_segment(GstPad* srcpad);

// Lets the sinks downstream of `srcpad` preroll (a TIME segment when none was sent, then a GAP
// at 0), for an element about to post an error before it has pushed anything. Without it an
// error at the first data races the application's state handling: GstBin refuses to finish an
// asynchronous state change after an error, so nothing else reaches the application, and
// gst-launch-1.0 (1.22), which quits on an error from a bus sync handler, hangs when that error
// comes before its main loop runs. With downstream prerolled the pipeline reaches PAUSED, and the
// error arrives while the application runs. Blocks, like a buffer, until the sink plays or flushes.
void preroll_downstream(GstPad* srcpad);

}  // namespace mimic::gst
