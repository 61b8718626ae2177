#include "pipelines/spec/messages.hpp"

#include <cstdio>
#include <set>
#include <vector>

namespace mimic::pipelines {

std::string format_clock(GstClockTime t) {
  if (!GST_CLOCK_TIME_IS_VALID(t)) return "-:--:--.---";
  const guint64 ms = t / GST_MSECOND;
  char buf[48];
  std::snprintf(buf, sizeof buf, "%u:%02u:%02u.%03u", static_cast<unsigned>(ms / 3600000),
                static_cast<unsigned>(ms / 60000 % 60), static_cast<unsigned>(ms / 1000 % 60),
                static_cast<unsigned>(ms % 1000));
  return buf;
}

namespace {

const std::set<std::string>& time_fields() {
  static const std::set<std::string> f{"timestamp", "stream-time", "running-time", "duration",
                                       "endtime"};
  return f;
}

std::string value_text(const GValue* v) {
  const GType t = G_VALUE_TYPE(v);
  std::string s;
  if (t == G_TYPE_STRING) {
    const char* c = g_value_get_string(v);
    s = c ? c : "";
    if (s.empty() || s.find_first_of(" \t\n,=\"") != std::string::npos) {
      gchar* q = g_strescape(s.c_str(), nullptr);
      s = std::string("\"") + q + "\"";
      g_free(q);
    }
  } else if (t == G_TYPE_DOUBLE || t == G_TYPE_FLOAT) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g",
                  t == G_TYPE_DOUBLE ? g_value_get_double(v) : g_value_get_float(v));
    s = buf;
  } else if (t == G_TYPE_BOOLEAN) {
    s = g_value_get_boolean(v) ? "true" : "false";
  } else if (t == GST_TYPE_STRUCTURE) {
    const GstStructure* inner = gst_value_get_structure(v);
    s = inner ? "{" + format_structure(inner) + "}" : "{}";
  } else {
    gchar* c = gst_value_serialize(v);
    s = c ? c : std::string("<") + g_type_name(t) + ">";
    g_free(c);
  }
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

}  // namespace

std::string format_structure(const GstStructure* s) {
  std::string out = gst_structure_get_name(s);
  const gint n = gst_structure_n_fields(s);
  for (gint i = 0; i < n; ++i) {
    const gchar* name = gst_structure_nth_field_name(s, static_cast<guint>(i));
    if (time_fields().count(name)) continue;
    out += " ";
    out += name;
    out += "=";
    out += value_text(gst_structure_get_value(s, name));
  }
  return out;
}

GstClockTime message_time(const GstStructure* s) {
  for (const char* f : {"running-time", "timestamp"}) {
    guint64 t = 0;
    if (gst_structure_get_uint64(s, f, &t)) return t;
    GstClockTime c = 0;
    if (gst_structure_get_clock_time(s, f, &c)) return c;
  }
  return GST_CLOCK_TIME_NONE;
}

std::string object_path(GstObject* o) {
  std::vector<std::string> parts;
  for (GstObject* cur = o; cur; cur = GST_OBJECT_PARENT(cur)) {
    if (!GST_OBJECT_PARENT(cur) && GST_IS_PIPELINE(cur)) break;
    const gchar* n = GST_OBJECT_NAME(cur);
    parts.emplace_back(n ? n : "?");
    if (GST_IS_PAD(cur)) parts.back() = ":" + parts.back();
  }
  std::string out;
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
    if (!out.empty() && (*it)[0] != ':') out += "/";
    out += *it;
  }
  return out.empty() && o && GST_OBJECT_NAME(o) ? GST_OBJECT_NAME(o) : out;
}

std::string clean_debug(const char* debug) {
  if (!debug) return {};
  std::string d = debug;
  const std::size_t nl = d.find(":\n");
  if (nl != std::string::npos && d.find("): ") < nl) d = d.substr(nl + 2);
  // Only "file.c(123): function (): /GstPipeline:p/GstX:x", a place in GStreamer's code: nothing.
  else if (d.find("): ") != std::string::npos && d.find(" (): /") != std::string::npos &&
           d.find('\n') == std::string::npos)
    return {};
  while (!d.empty() && (d.back() == '\n' || d.back() == ' ')) d.pop_back();
  for (char& c : d)
    if (c == '\n') c = ' ';
  return d;
}

}  // namespace mimic::pipelines
