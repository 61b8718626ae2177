#include "elements/element.hpp"

#include <filesystem>
#include <limits>
#include <mutex>
#include <new>
#include <system_error>

#include "base/error.hpp"
#include "elements/elements.hpp"

GST_DEBUG_CATEGORY_STATIC(mimic_element_debug);
#define GST_CAT_DEFAULT mimic_element_debug

namespace mimic::gst {

namespace {

void init_debug() {
  static std::once_flag once;
  std::call_once(once, [] {
    GST_DEBUG_CATEGORY_INIT(mimic_element_debug, "mimic-element", 0,
                            "mimic: the element skeleton (exception boundary, messages)");
  });
}

// "property \"path\": message", or "property: message" when the message names the path already
// (as mimic's file errors do: "path:line:column: ...").
std::string property_text(const std::string& property, const std::string& path,
                          const std::string& message) {
  if (!path.empty() && message.find(path) != std::string::npos) return property + ": " + message;
  return property + " \"" + path + "\": " + message;
}

}  // namespace

PropertyError::PropertyError(std::string property, std::string path, Doing doing,
                             const std::string& message)
    : std::runtime_error(property_text(property, path, message)),
      property_(std::move(property)),
      path_(std::move(path)),
      doing_(doing),
      message_(message) {}

std::string describe_current_exception() noexcept {
  try {
    try {
      throw;
    } catch (const std::bad_alloc&) {
      return "out of memory (std::bad_alloc)";
    } catch (const std::filesystem::filesystem_error& e) {
      // The system's words; the path is named by whoever reports it.
      std::string m = e.code().message();
      if (!e.path1().empty()) m += " (" + e.path1().string() + ")";
      return m;
    } catch (const mimic::Error& e) {
      return e.what();
    } catch (const std::system_error& e) {
      return e.code().message();
    } catch (const std::exception& e) {
      return e.what();
    } catch (...) {
      return "an unknown C++ exception";
    }
  } catch (...) {
    return "an exception (and no memory to describe it)";
  }
}

void rethrow_for(const char* property, const std::string& path, PropertyError::Doing doing) {
  throw PropertyError(property, path, doing, describe_current_exception());
}

void post_current_exception(GstElement* element, const char* where) noexcept {
  init_debug();
  try {
    std::string text, debug;
    GQuark domain = GST_LIBRARY_ERROR;
    gint code = GST_LIBRARY_ERROR_FAILED;
    try {
      throw;
    } catch (const PropertyError& e) {
      text = e.what();
      domain = GST_RESOURCE_ERROR;
      code = e.doing() == PropertyError::Doing::reading ? GST_RESOURCE_ERROR_READ
                                                        : GST_RESOURCE_ERROR_WRITE;
    } catch (...) {
      text = std::string(where) + ": " + describe_current_exception();
    }
    debug = std::string(GST_ELEMENT_NAME(element)) + " (" + G_OBJECT_TYPE_NAME(element) +
            "): a C++ exception in " + where + ", turned into this error";
    GST_WARNING_OBJECT(element, "%s | %s", text.c_str(), debug.c_str());
    gst_element_message_full(element, GST_MESSAGE_ERROR, domain, code, g_strdup(text.c_str()),
                             g_strdup(debug.c_str()), __FILE__, GST_FUNCTION, __LINE__);
  } catch (...) {
    // No memory even for the message: the fixed text.
    gst_element_message_full(element, GST_MESSAGE_ERROR, GST_LIBRARY_ERROR,
                             GST_LIBRARY_ERROR_FAILED, g_strdup("out of memory"), nullptr, __FILE__,
                             GST_FUNCTION, __LINE__);
  }
}

GType register_enum(const char* name, const GEnumValue* values) {
  static std::mutex mu;
  std::lock_guard<std::mutex> lock(mu);
  GType t = g_type_from_name(name);
  if (!t) t = g_enum_register_static(name, values);
  gst_type_mark_as_plugin_api(t, GstPluginAPIFlags(0));
  return t;
}

GstStructure* timed_structure(const char* name, const GstSegment& segment, GstClockTime ts,
                              GstClockTime duration) {
  GstClockTime stream = GST_CLOCK_TIME_NONE, running = GST_CLOCK_TIME_NONE;
  if (GST_CLOCK_TIME_IS_VALID(ts) && segment.format == GST_FORMAT_TIME) {
    stream = gst_segment_to_stream_time(&segment, GST_FORMAT_TIME, ts);
    running = gst_segment_to_running_time(&segment, GST_FORMAT_TIME, ts);
  }
  return gst_structure_new(name, "timestamp", G_TYPE_UINT64, guint64(ts), "stream-time",
                           G_TYPE_UINT64, guint64(stream), "running-time", G_TYPE_UINT64,
                           guint64(running), "duration", G_TYPE_UINT64, guint64(duration), nullptr);
}

void post_element_message(GstElement* element, GstStructure* s) {
  gst_element_post_message(element, gst_message_new_element(GST_OBJECT(element), s));
}

void set_array(GstStructure* s, const char* name, const std::vector<std::string>& values) {
  GValue array = G_VALUE_INIT, v = G_VALUE_INIT;
  gst_value_array_init(&array, guint(values.size()));
  for (const std::string& x : values) {
    g_value_init(&v, G_TYPE_STRING);
    g_value_set_string(&v, x.c_str());
    gst_value_array_append_and_take_value(&array, &v);
  }
  gst_structure_take_value(s, name, &array);
}

void set_array(GstStructure* s, const char* name, const std::vector<double>& values) {
  GValue array = G_VALUE_INIT, v = G_VALUE_INIT;
  gst_value_array_init(&array, guint(values.size()));
  for (double x : values) {
    g_value_init(&v, G_TYPE_DOUBLE);
    g_value_set_double(&v, x);
    gst_value_array_append_and_take_value(&array, &v);
  }
  gst_structure_take_value(s, name, &array);
}

double running_seconds(const GstSegment& segment, GstClockTime ts) {
  if (!GST_CLOCK_TIME_IS_VALID(ts)) return std::numeric_limits<double>::quiet_NaN();
  const GstClockTime rt = gst_segment_to_running_time(&segment, GST_FORMAT_TIME, ts);
  return GST_CLOCK_TIME_IS_VALID(rt) ? double(rt) / GST_SECOND
                                     : std::numeric_limits<double>::quiet_NaN();
}

std::optional<double> lateness_seconds(GstElement* element, const GstSegment& segment,
                                       GstClockTime ts) {
  GstClock* clock = gst_element_get_clock(element);
  if (!clock) return std::nullopt;
  const GstClockTime now = gst_clock_get_time(clock);
  gst_object_unref(clock);
  const GstClockTime base = gst_element_get_base_time(element);
  const GstClockTime rt = gst_segment_to_running_time(&segment, GST_FORMAT_TIME, ts);
  if (!GST_CLOCK_TIME_IS_VALID(rt) || now < base) return std::nullopt;
  return (double(now - base) - double(rt)) / GST_SECOND;
}

void describe_element(gpointer klass, const char* name, const ElementInfo& info) {
  GST_DEBUG_CATEGORY_INIT(*info.category, name, 0, info.debug);
  auto* element_class = GST_ELEMENT_CLASS(klass);
  gst_element_class_set_static_metadata(element_class, info.longname, info.classification,
                                        info.description, MIMIC_AUTHOR);
  if (info.sink) add_pad_template(element_class, "sink", GST_PAD_SINK, info.sink);
  if (info.src) add_pad_template(element_class, "src", GST_PAD_SRC, info.src);
}

void add_pad_template(GstElementClass* klass, const char* name, GstPadDirection direction,
                      const char* caps) {
  GstCaps* c = gst_caps_from_string(caps);
  gst_element_class_add_pad_template(klass,
                                     gst_pad_template_new(name, direction, GST_PAD_ALWAYS, c));
  gst_caps_unref(c);
}

GstPad* add_pad(GstElement* element, const char* name, const PadFunctions& f) {
  GstPadTemplate* templ = gst_element_class_get_pad_template(GST_ELEMENT_GET_CLASS(element), name);
  g_return_val_if_fail(templ != nullptr, nullptr);
  GstPad* pad = gst_pad_new_from_template(templ, name);
  if (f.chain) gst_pad_set_chain_function(pad, f.chain);
  if (f.event) gst_pad_set_event_function(pad, f.event);
  if (f.query) gst_pad_set_query_function(pad, f.query);
  if (GST_PAD_TEMPLATE_DIRECTION(templ) == GST_PAD_SRC) gst_pad_use_fixed_caps(pad);
  gst_element_add_pad(element, pad);
  return pad;
}

GstStateChangeReturn change_state(GstElement* element, GstStateChange transition,
                                  GstElementClass* parent_class, bool (*start)(GstElement*),
                                  void (*stop)(GstElement*)) {
  if (transition == GST_STATE_CHANGE_READY_TO_PAUSED && !start(element)) {
    stop(element);
    return GST_STATE_CHANGE_FAILURE;
  }
  const GstStateChangeReturn ret = parent_class->change_state(element, transition);
  if (transition == GST_STATE_CHANGE_PAUSED_TO_READY ||
      (transition == GST_STATE_CHANGE_READY_TO_PAUSED && ret == GST_STATE_CHANGE_FAILURE))
    stop(element);
  return ret;
}

namespace {
void push_stream_start(GstPad* srcpad) {
  if (GstEvent* ss = gst_pad_get_sticky_event(srcpad, GST_EVENT_STREAM_START, 0)) {
    gst_event_unref(ss);
  } else {
    gchar* id = gst_pad_create_stream_id(srcpad, GST_ELEMENT(GST_PAD_PARENT(srcpad)), nullptr);
    gst_pad_push_event(srcpad, gst_event_new_stream_start(id));
    g_free(id);
  }
}
}  // namespace

bool push_stream_start_and_caps(GstPad* srcpad, GstCaps* caps) {
  push_stream_start(srcpad);
  return gst_pad_push_event(srcpad, gst_event_new_caps(caps));
}

bool push_time_segment(GstPad* srcpad) {
  GstSegment s;
  gst_segment_init(&s, GST_FORMAT_TIME);
  gst_pad_push_event(srcpad, gst_event_new_segment(&s));
  return true;
}

void preroll_downstream(GstPad* srcpad) {
  push_stream_start(srcpad);
  if (GstEvent* seg = gst_pad_get_sticky_event(srcpad, GST_EVENT_SEGMENT, 0))
    gst_event_unref(seg);
  else
    push_time_segment(srcpad);
  gst_pad_push_event(srcpad, gst_event_new_gap(0, 0));
}

}  // namespace mimic::gst
