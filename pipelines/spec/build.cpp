#include "pipelines/spec/build.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <mutex>
#include <set>
#include <sstream>

#include "elements/path_mark.hpp"
#include "pipelines/spec/suggest.hpp"

namespace mimic::pipelines {

namespace {

std::string quoted(const std::string& s) { return "'" + s + "'"; }

std::string trim(const std::string& s) {
  const std::size_t b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  const std::size_t e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

// Integers: decimal or 0x hexadecimal, with an optional sign.
bool parse_signed(const std::string& s, long long& v) {
  std::string t = s;
  bool neg = false;
  if (!t.empty() && (t[0] == '-' || t[0] == '+')) {
    neg = t[0] == '-';
    t = t.substr(1);
  }
  int base = 10;
  if (t.size() > 2 && t[0] == '0' && (t[1] == 'x' || t[1] == 'X')) {
    base = 16;
    t = t.substr(2);
  }
  if (t.empty()) return false;
  unsigned long long u = 0;
  auto r = std::from_chars(t.data(), t.data() + t.size(), u, base);
  if (r.ec != std::errc() || r.ptr != t.data() + t.size()) return false;
  if (neg) {
    if (u > static_cast<unsigned long long>(std::numeric_limits<long long>::max()) + 1ULL)
      return false;
    v = u == static_cast<unsigned long long>(std::numeric_limits<long long>::max()) + 1ULL
            ? std::numeric_limits<long long>::min()
            : -static_cast<long long>(u);
  } else {
    if (u > static_cast<unsigned long long>(std::numeric_limits<long long>::max())) return false;
    v = static_cast<long long>(u);
  }
  return true;
}

bool parse_unsigned(const std::string& s, unsigned long long& v, bool& negative) {
  negative = false;
  std::string t = s;
  if (!t.empty() && t[0] == '+') t = t.substr(1);
  if (!t.empty() && t[0] == '-') {
    long long x;
    negative = parse_signed(s, x) && x < 0;
    return false;
  }
  int base = 10;
  if (t.size() > 2 && t[0] == '0' && (t[1] == 'x' || t[1] == 'X')) {
    base = 16;
    t = t.substr(2);
  }
  if (t.empty()) return false;
  auto r = std::from_chars(t.data(), t.data() + t.size(), v, base);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

bool looks_like_integer(const std::string& s) {
  std::string t = s;
  if (!t.empty() && (t[0] == '-' || t[0] == '+')) t = t.substr(1);
  return !t.empty() && std::all_of(t.begin(), t.end(), [](char c) { return c >= '0' && c <= '9'; });
}

bool parse_real(const std::string& s, double& v) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  v = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(v);
}

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

template <typename T>
std::string range_msg(const std::string& s, T lo, T hi) {
  std::ostringstream o;
  o << s << " is out of range [";
  if constexpr (std::is_floating_point_v<T>)
    o << num(lo) << ", " << num(hi);
  else
    o << +lo << ", " << +hi;
  o << "]";
  return o.str();
}

bool signed_int(GParamSpec* ps, const std::string& s, long long lo, long long hi, long long& v,
                std::string& why) {
  (void)ps;
  if (!parse_signed(s, v)) {
    why = looks_like_integer(s) ? range_msg(s, lo, hi) : quoted(s) + " is not an integer";
    return false;
  }
  if (v < lo || v > hi) {
    why = range_msg(s, lo, hi);
    return false;
  }
  return true;
}

bool unsigned_int(const std::string& s, unsigned long long lo, unsigned long long hi,
                  unsigned long long& v, std::string& why) {
  bool negative = false;
  if (!parse_unsigned(s, v, negative)) {
    why =
        negative || looks_like_integer(s) ? range_msg(s, lo, hi) : quoted(s) + " is not an integer";
    return false;
  }
  if (v < lo || v > hi) {
    why = range_msg(s, lo, hi);
    return false;
  }
  return true;
}

bool real(const std::string& s, double lo, double hi, double& v, std::string& why) {
  if (!parse_real(s, v)) {
    why = quoted(s) + " is not a number";
    return false;
  }
  if (v < lo || v > hi) {
    why = range_msg(s, lo, hi);
    return false;
  }
  return true;
}

std::string one_of(const std::string& s, const std::vector<std::string>& names) {
  std::string hint = did_you_mean(s, names);
  if (hint.empty()) {
    hint = " (one of:";
    for (std::size_t i = 0; i < names.size(); ++i) hint += (i ? ", " : " ") + names[i];
    hint += ")";
  }
  return quoted(s) + " is not a valid value" + hint;
}

const std::vector<std::string>& factory_names() {
  static std::vector<std::string> names;
  static std::once_flag once;
  std::call_once(once, [] {
    GList* list = gst_registry_get_feature_list(gst_registry_get(), GST_TYPE_ELEMENT_FACTORY);
    for (GList* l = list; l; l = l->next)
      names.emplace_back(gst_plugin_feature_get_name(GST_PLUGIN_FEATURE(l->data)));
    gst_plugin_feature_list_free(list);
    std::sort(names.begin(), names.end());
  });
  return names;
}

std::vector<std::string> writable_properties(GObjectClass* klass) {
  guint n = 0;
  GParamSpec** specs = g_object_class_list_properties(klass, &n);
  std::vector<std::string> out;
  for (guint i = 0; i < n; ++i) {
    const std::string name = specs[i]->name;
    if ((specs[i]->flags & G_PARAM_WRITABLE) && name != "parent") out.push_back(name);
  }
  g_free(specs);
  return out;
}

std::string caps_summary(GstCaps* caps) {
  if (!caps) return "(none)";
  if (gst_caps_is_any(caps)) return "ANY";
  if (gst_caps_is_empty(caps)) return "EMPTY";
  gchar* str = gst_caps_to_string(caps);
  std::string s = str;
  g_free(str);
  if (s.size() <= 160) return s;
  std::vector<std::string> names;
  for (guint i = 0; i < gst_caps_get_size(caps); ++i) {
    std::string n = gst_structure_get_name(gst_caps_get_structure(caps, i));
    GstCapsFeatures* f = gst_caps_get_features(caps, i);
    if (f && !gst_caps_features_is_equal(f, GST_CAPS_FEATURES_MEMORY_SYSTEM_MEMORY)) {
      gchar* fs = gst_caps_features_to_string(f);
      n += std::string("(") + fs + ")";
      g_free(fs);
    }
    if (std::find(names.begin(), names.end(), n) == names.end()) names.push_back(n);
  }
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) out += (i ? "; " : "") + names[i];
  return out;
}

bool has_template(GstElement* e, GstPadDirection dir) {
  for (const GList* l = gst_element_class_get_pad_template_list(GST_ELEMENT_GET_CLASS(e)); l;
       l = l->next)
    if (GST_PAD_TEMPLATE_DIRECTION(l->data) == dir) return true;
  return false;
}

// What an element could offer (or accept) on its free pads and on pads still to come.
GstCaps* side_caps(GstElement* e, GstPadDirection dir, const std::string& pad_name) {
  GstCaps* all = gst_caps_new_empty();
  if (!pad_name.empty()) {
    if (GstPad* p = gst_element_get_static_pad(e, pad_name.c_str())) {
      gst_caps_unref(all);
      all = gst_pad_query_caps(p, nullptr);
      gst_object_unref(p);
      return all;
    }
  }
  GstIterator* it = gst_element_iterate_pads(e);
  GValue v = G_VALUE_INIT;
  while (gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
    GstPad* p = GST_PAD(g_value_get_object(&v));
    if (GST_PAD_DIRECTION(p) == dir && !gst_pad_is_linked(p))
      all = gst_caps_merge(all, gst_pad_query_caps(p, nullptr));
    g_value_reset(&v);
  }
  g_value_unset(&v);
  gst_iterator_free(it);
  for (const GList* l = gst_element_class_get_pad_template_list(GST_ELEMENT_GET_CLASS(e)); l;
       l = l->next) {
    GstPadTemplate* t = GST_PAD_TEMPLATE(l->data);
    if (GST_PAD_TEMPLATE_DIRECTION(t) == dir && GST_PAD_TEMPLATE_PRESENCE(t) != GST_PAD_ALWAYS)
      all = gst_caps_merge(all, gst_pad_template_get_caps(t));
  }
  return all;
}

bool has_sometimes_src(GstElement* e) {
  for (const GList* l = gst_element_class_get_pad_template_list(GST_ELEMENT_GET_CLASS(e)); l;
       l = l->next) {
    GstPadTemplate* t = GST_PAD_TEMPLATE(l->data);
    if (GST_PAD_TEMPLATE_DIRECTION(t) == GST_PAD_SRC &&
        GST_PAD_TEMPLATE_PRESENCE(t) == GST_PAD_SOMETIMES)
      return true;
  }
  return false;
}

bool has_free_src(GstElement* e) {
  bool free_pad = false;
  GstIterator* it = gst_element_iterate_src_pads(e);
  GValue v = G_VALUE_INIT;
  while (gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
    if (!gst_pad_is_linked(GST_PAD(g_value_get_object(&v)))) free_pad = true;
    g_value_reset(&v);
  }
  g_value_unset(&v);
  gst_iterator_free(it);
  for (const GList* l = gst_element_class_get_pad_template_list(GST_ELEMENT_GET_CLASS(e)); l;
       l = l->next) {
    GstPadTemplate* t = GST_PAD_TEMPLATE(l->data);
    if (GST_PAD_TEMPLATE_DIRECTION(t) == GST_PAD_SRC &&
        GST_PAD_TEMPLATE_PRESENCE(t) != GST_PAD_ALWAYS)
      free_pad = true;
  }
  return free_pad;
}

std::string factory_of(GstElement* e) {
  GstElementFactory* f = gst_element_get_factory(e);
  return f ? gst_plugin_feature_get_name(GST_PLUGIN_FEATURE(f)) : G_OBJECT_TYPE_NAME(e);
}

// Completes a link when a "sometimes" pad appears (decodebin, demuxers).
struct DelayedLink {
  GstElement* sink;
  std::string src_pad;
  std::string sink_pad;
};

void delayed_link_free(gpointer data, GClosure*) {
  auto* d = static_cast<DelayedLink*>(data);
  gst_object_unref(d->sink);
  delete d;
}

// Says on the bus, as a warning from `src`, why a new pad found no place downstream.
void warn_unlinkable(GstElement* src, GstPad* pad, GstElement* sink) {
  GstCaps* caps = gst_pad_query_caps(pad, nullptr);
  const std::string text = "cannot link its new pad " + quoted(GST_PAD_NAME(pad)) + " (" +
                           caps_summary(caps) + ") to " + quoted(GST_ELEMENT_NAME(sink));
  gst_caps_unref(caps);
  GError* err = g_error_new_literal(GST_CORE_ERROR, GST_CORE_ERROR_NEGOTIATION, text.c_str());
  gst_element_post_message(src, gst_message_new_warning(GST_OBJECT(src), err, nullptr));
  g_error_free(err);
}

void on_pad_added(GstElement* src, GstPad* pad, gpointer data) {
  auto* d = static_cast<DelayedLink*>(data);
  if (GST_PAD_DIRECTION(pad) != GST_PAD_SRC || gst_pad_is_linked(pad)) return;
  if (!d->src_pad.empty()) {
    const gchar* name = GST_PAD_NAME(pad);
    GstPadTemplate* t = GST_PAD_PAD_TEMPLATE(pad);
    if (d->src_pad != name && !(t && d->src_pad == GST_PAD_TEMPLATE_NAME_TEMPLATE(t))) return;
  }
  GstPad* sinkpad = nullptr;
  if (d->sink_pad.empty()) {
    sinkpad = gst_element_get_compatible_pad(d->sink, pad, nullptr);
  } else {
    sinkpad = gst_element_get_static_pad(d->sink, d->sink_pad.c_str());
    if (!sinkpad) sinkpad = gst_element_request_pad_simple(d->sink, d->sink_pad.c_str());
  }
  if (!sinkpad) {
    warn_unlinkable(src, pad, d->sink);
    return;
  }
  if (!gst_pad_is_linked(sinkpad) && GST_PAD_LINK_FAILED(gst_pad_link(pad, sinkpad)))
    warn_unlinkable(src, pad, d->sink);
  gst_object_unref(sinkpad);
}

// Explains why a could not link to b.
std::string link_problem(GstElement* a, const std::string& apad, GstElement* b,
                         const std::string& bpad) {
  const std::string an = quoted(GST_ELEMENT_NAME(a)), bn = quoted(GST_ELEMENT_NAME(b));
  const std::string head = "cannot link " + an + " to " + bn + ": ";
  if (!has_template(a, GST_PAD_SRC)) return head + an + " (" + factory_of(a) + ") has no output";
  if (!has_template(b, GST_PAD_SINK)) return head + bn + " (" + factory_of(b) + ") takes no input";
  auto pad_exists = [](GstElement* e, const std::string& name) {
    if (GstPad* p = gst_element_get_static_pad(e, name.c_str())) {
      gst_object_unref(p);
      return true;
    }
    return gst_element_class_get_pad_template(GST_ELEMENT_GET_CLASS(e), name.c_str()) != nullptr;
  };
  if (!apad.empty() && !pad_exists(a, apad)) return head + an + " has no pad " + quoted(apad);
  if (!bpad.empty() && !pad_exists(b, bpad)) return head + bn + " has no pad " + quoted(bpad);
  GstCaps* ac = side_caps(a, GST_PAD_SRC, apad);
  GstCaps* bc = side_caps(b, GST_PAD_SINK, bpad);
  // A capsfilter is best described by the caps written in the file.
  auto describe = [](GstElement* e, GstCaps* c) {
    if (factory_of(e) == "capsfilter") {
      GstCaps* filter = nullptr;
      g_object_get(e, "caps", &filter, nullptr);
      if (filter) {
        std::string s = caps_summary(filter);
        gst_caps_unref(filter);
        return s;
      }
    }
    return caps_summary(c);
  };
  std::string msg;
  if (!gst_caps_can_intersect(ac, bc)) {
    msg = head + "caps " + describe(a, ac) + " and " + describe(b, bc) + " do not intersect";
  } else if (!has_free_src(a)) {
    msg = head + "the output of " + an + " is already linked (branch with a tee)";
  } else {
    msg = head + "no compatible pads";
  }
  gst_caps_unref(ac);
  gst_caps_unref(bc);
  return msg;
}

std::size_t offset_of(const std::string& text, Pos pos) {
  std::size_t line = 1, i = 0;
  while (i < text.size() && line < pos.line) {
    if (text[i] == '\n') ++line;
    ++i;
  }
  return i + (pos.column > 0 ? pos.column - 1 : 0);
}

// Unlinked "always" pads: GStreamer would stop with not-negotiated/not-linked at run time.
void check_unlinked(GstElement* e, Pos pos, Diagnostics& diag, bool inputs = true) {
  GstIterator* it = gst_element_iterate_pads(e);
  GValue v = G_VALUE_INIT;
  while (gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
    GstPad* p = GST_PAD(g_value_get_object(&v));
    GstPadTemplate* t = GST_PAD_PAD_TEMPLATE(p);
    if (!gst_pad_is_linked(p) && (!t || GST_PAD_TEMPLATE_PRESENCE(t) == GST_PAD_ALWAYS) &&
        (inputs || GST_PAD_DIRECTION(p) == GST_PAD_SRC)) {
      const bool src = GST_PAD_DIRECTION(p) == GST_PAD_SRC;
      diag.add(pos, std::string(src ? "the output" : "the input") + " of " +
                        quoted(GST_ELEMENT_NAME(e)) + " (pad " + quoted(GST_PAD_NAME(p)) +
                        ") is not linked" + (src ? "" : ": nothing feeds it"));
    }
    g_value_reset(&v);
  }
  g_value_unset(&v);
  gst_iterator_free(it);
}

// A tee with several branches needs a queue at the start of each: without one, the first branch's
// sink waits for preroll in the tee's thread and the others never get a buffer (a hang).
void check_tee_queues(GstElement* pipe, const std::map<std::string, Pos>& positions, Pos fallback,
                      Diagnostics& diag) {
  GstIterator* it = gst_bin_iterate_recurse(GST_BIN(pipe));
  GValue v = G_VALUE_INIT;
  while (gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
    GstElement* e = GST_ELEMENT(g_value_get_object(&v));
    g_value_reset(&v);
    if (factory_of(e) != "tee") continue;
    std::vector<GstElement*> peers;
    GstIterator* pads = gst_element_iterate_src_pads(e);
    GValue pv = G_VALUE_INIT;
    while (gst_iterator_next(pads, &pv) == GST_ITERATOR_OK) {
      if (GstPad* peer = gst_pad_get_peer(GST_PAD(g_value_get_object(&pv)))) {
        if (GstElement* pe = gst_pad_get_parent_element(peer)) peers.push_back(pe);
        gst_object_unref(peer);
      }
      g_value_reset(&pv);
    }
    g_value_unset(&pv);
    gst_iterator_free(pads);
    for (GstElement* pe : peers) {
      const std::string f = factory_of(pe);
      if (peers.size() >= 2 && f != "queue" && f != "queue2" && f != "multiqueue") {
        auto p = positions.find(GST_ELEMENT_NAME(pe));
        diag.add(p == positions.end() ? fallback : p->second,
                 "the branch of tee " + quoted(GST_ELEMENT_NAME(e)) + " into " +
                     quoted(GST_ELEMENT_NAME(pe)) +
                     " needs a queue first: without one the branches block each other");
      }
      gst_object_unref(pe);
    }
  }
  g_value_unset(&v);
  gst_iterator_free(it);
}

// Relative paths in string properties that look like files, relative to `dir`.
void resolve_launch_paths(GstElement* bin, const std::string& dir) {
  GstIterator* it = gst_bin_iterate_recurse(GST_BIN(bin));
  GValue v = G_VALUE_INIT;
  while (gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
    GObject* o = G_OBJECT(g_value_get_object(&v));
    guint n = 0;
    GParamSpec** specs = g_object_class_list_properties(G_OBJECT_GET_CLASS(o), &n);
    for (guint i = 0; i < n; ++i) {
      GParamSpec* ps = specs[i];
      // A deprecated alias is the same value as its new property: resolved once, through that.
      if (G_PARAM_SPEC_VALUE_TYPE(ps) != G_TYPE_STRING || !is_path_property(ps) ||
          (ps->flags & G_PARAM_READWRITE) != G_PARAM_READWRITE ||
          (ps->flags & (G_PARAM_CONSTRUCT_ONLY | G_PARAM_DEPRECATED)))
        continue;
      gchar* val = nullptr;
      g_object_get(o, ps->name, &val, nullptr);
      const gchar* def = G_PARAM_SPEC_STRING(ps)->default_value;
      if (val && (!def || std::string(def) != val)) {
        const std::string resolved = resolve_path(dir, val);
        if (resolved != val) g_object_set(o, ps->name, resolved.c_str(), nullptr);
      }
      g_free(val);
    }
    g_free(specs);
    g_value_reset(&v);
  }
  g_value_unset(&v);
  gst_iterator_free(it);
}

std::vector<std::string> quoted_words(const std::string& msg) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while ((i = msg.find('"', i)) != std::string::npos) {
    const std::size_t j = msg.find('"', i + 1);
    if (j == std::string::npos) break;
    out.push_back(msg.substr(i + 1, j - i - 1));
    i = j + 1;
  }
  return out;
}

GstElement* build_launch(const Spec& spec, Diagnostics& diag, BuildInfo* info) {
  const Text& l = *spec.launch;
  const std::size_t off = offset_of(spec.source, l.pos);
  GstParseContext* ctx = gst_parse_context_new();
  GError* err = nullptr;
  // Without FATAL_ERRORS the parser goes on after a problem, so every unknown element is listed;
  // any error still means the pipeline is refused.
  GstElement* el = gst_parse_launch_full(l.value.c_str(), ctx, GST_PARSE_FLAG_NONE, &err);
  if (err) {
    const std::vector<std::string> words = quoted_words(err->message);
    auto factory_class = [&](const std::string& name) -> GstElementFactory* {
      if (GstElementFactory* f = gst_element_factory_find(name.c_str())) return f;
      if (el && GST_IS_BIN(el)) {
        if (GstElement* e = gst_bin_get_by_name(GST_BIN(el), name.c_str())) {
          GstElementFactory* f = gst_element_get_factory(e);
          if (f) gst_object_ref(f);
          gst_object_unref(e);
          return f;
        }
      }
      return nullptr;
    };
    if (g_error_matches(err, GST_PARSE_ERROR, GST_PARSE_ERROR_NO_SUCH_ELEMENT)) {
      gchar** missing = gst_parse_context_get_missing_elements(ctx);
      std::set<std::string> done;
      for (gchar** m = missing; m && *m; ++m) {
        const std::string name = *m;
        if (GstElementFactory* f = gst_element_factory_find(name.c_str())) {
          gst_object_unref(f);
          continue;
        }
        if (!done.insert(name).second) continue;
        diag.add(find_pos(spec.source, off, name, l.pos),
                 "unknown element " + quoted(name) + did_you_mean(name, factory_names()));
      }
      g_strfreev(missing);
      if (done.empty()) diag.add(l.pos, std::string("launch: ") + err->message);
    } else if (g_error_matches(err, GST_PARSE_ERROR, GST_PARSE_ERROR_NO_SUCH_PROPERTY) &&
               words.size() >= 2) {
      std::string hint;
      if (GstElementFactory* f = factory_class(words[1])) {
        GstPluginFeature* loaded = gst_plugin_feature_load(GST_PLUGIN_FEATURE(f));
        if (loaded) {
          auto* klass = static_cast<GObjectClass*>(
              g_type_class_ref(gst_element_factory_get_element_type(GST_ELEMENT_FACTORY(loaded))));
          hint = did_you_mean(words[0], writable_properties(klass));
          g_type_class_unref(klass);
          gst_object_unref(loaded);
        }
        gst_object_unref(f);
      }
      diag.add(find_pos(spec.source, off, words[0] + "=", l.pos),
               "element " + quoted(words[1]) + " has no property " + quoted(words[0]) + hint);
    } else if (g_error_matches(err, GST_PARSE_ERROR, GST_PARSE_ERROR_COULD_NOT_SET_PROPERTY) &&
               words.size() >= 3) {
      std::string why = quoted(words[2]) + " is not a valid value";
      if (GstElementFactory* f = factory_class(words[1])) {
        GstPluginFeature* loaded = gst_plugin_feature_load(GST_PLUGIN_FEATURE(f));
        if (loaded) {
          auto* klass = static_cast<GObjectClass*>(
              g_type_class_ref(gst_element_factory_get_element_type(GST_ELEMENT_FACTORY(loaded))));
          if (GParamSpec* ps = g_object_class_find_property(klass, words[0].c_str())) {
            GValue v = G_VALUE_INIT;
            std::string w;
            if (!convert_value(ps, {words[2]}, false, &v, w)) why = w;
            if (G_IS_VALUE(&v)) g_value_unset(&v);
          }
          g_type_class_unref(klass);
          gst_object_unref(loaded);
        }
        gst_object_unref(f);
      }
      diag.add(find_pos(spec.source, off, words[0] + "=", l.pos),
               "property " + quoted(words[0]) + " of " + quoted(words[1]) + ": " + why);
    } else if (g_error_matches(err, GST_PARSE_ERROR, GST_PARSE_ERROR_LINK) && el &&
               GST_IS_BIN(el)) {
      // "could not link a to b"
      const std::string msg = err->message;
      const std::string pre = "could not link ";
      std::string detail = msg;
      const std::size_t to = msg.find(" to ");
      if (msg.rfind(pre, 0) == 0 && to != std::string::npos) {
        const std::string an = msg.substr(pre.size(), to - pre.size());
        const std::string bn = msg.substr(to + 4);
        GstElement* a = gst_bin_get_by_name(GST_BIN(el), an.c_str());
        GstElement* b = gst_bin_get_by_name(GST_BIN(el), bn.c_str());
        if (a && b) detail = link_problem(a, "", b, "");
        if (a) gst_object_unref(a);
        if (b) gst_object_unref(b);
      }
      diag.add(l.pos, detail);
    } else {
      diag.add(l.pos, std::string("launch: ") + err->message);
    }
    g_error_free(err);
    gst_parse_context_free(ctx);
    if (el) gst_object_unref(el);
    return nullptr;
  }
  gst_parse_context_free(ctx);
  if (!el) {
    diag.add(l.pos, "launch: the description gave no pipeline");
    return nullptr;
  }
  const bool clean_before = diag.empty();
  GstElement* pipe = el;
  if (!GST_IS_PIPELINE(el)) {
    pipe = gst_pipeline_new(spec.name.c_str());
    gst_bin_add(GST_BIN(pipe), el);
  } else {
    gst_object_set_name(GST_OBJECT(pipe), spec.name.c_str());
  }
  resolve_launch_paths(pipe, spec.dir);
  // The parser links "sometimes" pads when they appear, and does not say which: with any such
  // element, unlinked inputs are not looked for.
  bool dynamic = false;
  GstIterator* it = gst_bin_iterate_elements(GST_BIN(pipe));
  GValue v = G_VALUE_INIT;
  while (gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
    if (has_sometimes_src(GST_ELEMENT(g_value_get_object(&v)))) dynamic = true;
    g_value_reset(&v);
  }
  gst_iterator_free(it);
  it = gst_bin_iterate_elements(GST_BIN(pipe));
  std::size_t count = 0;
  while (gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
    GstElement* e = GST_ELEMENT(g_value_get_object(&v));
    ++count;
    if (clean_before && !has_sometimes_src(e)) check_unlinked(e, l.pos, diag, !dynamic);
    if (info) info->positions[GST_ELEMENT_NAME(e)] = l.pos;
    g_value_reset(&v);
  }
  g_value_unset(&v);
  gst_iterator_free(it);
  if (info) info->elements = count;
  check_tee_queues(pipe, {}, l.pos, diag);
  if (!diag.empty()) {
    gst_object_unref(pipe);
    return nullptr;
  }
  return pipe;
}

}  // namespace

void init_gstreamer(const std::string& plugin_dir) {
  static std::once_flag once;
  std::call_once(once, [&] {
    gst_init(nullptr, nullptr);
    GstPlugin* p = gst_registry_find_plugin(gst_registry_get(), "mimic");
    if (p) {
      gst_object_unref(p);
    } else if (!plugin_dir.empty() && std::filesystem::is_directory(plugin_dir)) {
      gst_registry_scan_path(gst_registry_get(), plugin_dir.c_str());
    }
  });
}

bool is_path_property(GParamSpec* pspec) {
  if (mimic::gst::paths_declared(pspec))
    return mimic::gst::path_kind(pspec) != mimic::gst::PathKind::none;
  return is_path_property(std::string(pspec->name));
}

bool is_path_property(const std::string& name) {
  static const std::set<std::string> exact{"location", "model", "profile", "layout",
                                           "filename", "file",  "path"};
  if (exact.count(name)) return true;
  for (const char* suffix : {"-location", "-file", "-path", "-dir", "-filename"}) {
    const std::string s = suffix;
    if (name.size() > s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0)
      return true;
  }
  return false;
}

bool convert_value(GParamSpec* ps, const std::vector<std::string>& items, bool is_list, GValue* out,
                   std::string& why) {
  const GType vt = G_PARAM_SPEC_VALUE_TYPE(ps);
  const GType ft = G_TYPE_FUNDAMENTAL(vt);
  g_value_init(out, vt);
  if (is_list && ft != G_TYPE_FLAGS) {
    why = "expects a single value, not a list";
    return false;
  }
  const std::string s = items.empty() ? std::string() : trim(items[0]);
  switch (ft) {
    case G_TYPE_BOOLEAN: {
      static const std::set<std::string> yes{"true", "yes", "on", "1", "True", "TRUE"};
      static const std::set<std::string> no{"false", "no", "off", "0", "False", "FALSE"};
      if (yes.count(s))
        g_value_set_boolean(out, TRUE);
      else if (no.count(s))
        g_value_set_boolean(out, FALSE);
      else {
        why = quoted(s) + " is not true or false";
        return false;
      }
      return true;
    }
    case G_TYPE_INT: {
      long long v;
      auto* p = G_PARAM_SPEC_INT(ps);
      if (!signed_int(ps, s, p->minimum, p->maximum, v, why)) return false;
      g_value_set_int(out, static_cast<gint>(v));
      return true;
    }
    case G_TYPE_LONG: {
      long long v;
      auto* p = G_PARAM_SPEC_LONG(ps);
      if (!signed_int(ps, s, p->minimum, p->maximum, v, why)) return false;
      g_value_set_long(out, static_cast<glong>(v));
      return true;
    }
    case G_TYPE_INT64: {
      long long v;
      auto* p = G_PARAM_SPEC_INT64(ps);
      if (!signed_int(ps, s, p->minimum, p->maximum, v, why)) return false;
      g_value_set_int64(out, v);
      return true;
    }
    case G_TYPE_CHAR: {
      long long v;
      auto* p = G_PARAM_SPEC_CHAR(ps);
      if (!signed_int(ps, s, p->minimum, p->maximum, v, why)) return false;
      g_value_set_schar(out, static_cast<gint8>(v));
      return true;
    }
    case G_TYPE_UINT: {
      unsigned long long v;
      auto* p = G_PARAM_SPEC_UINT(ps);
      if (!unsigned_int(s, p->minimum, p->maximum, v, why)) return false;
      g_value_set_uint(out, static_cast<guint>(v));
      return true;
    }
    case G_TYPE_ULONG: {
      unsigned long long v;
      auto* p = G_PARAM_SPEC_ULONG(ps);
      if (!unsigned_int(s, p->minimum, p->maximum, v, why)) return false;
      g_value_set_ulong(out, static_cast<gulong>(v));
      return true;
    }
    case G_TYPE_UINT64: {
      unsigned long long v;
      auto* p = G_PARAM_SPEC_UINT64(ps);
      if (!unsigned_int(s, p->minimum, p->maximum, v, why)) return false;
      g_value_set_uint64(out, v);
      return true;
    }
    case G_TYPE_UCHAR: {
      unsigned long long v;
      auto* p = G_PARAM_SPEC_UCHAR(ps);
      if (!unsigned_int(s, p->minimum, p->maximum, v, why)) return false;
      g_value_set_uchar(out, static_cast<guchar>(v));
      return true;
    }
    case G_TYPE_DOUBLE: {
      double v;
      auto* p = G_PARAM_SPEC_DOUBLE(ps);
      if (!real(s, p->minimum, p->maximum, v, why)) return false;
      g_value_set_double(out, v);
      return true;
    }
    case G_TYPE_FLOAT: {
      double v;
      auto* p = G_PARAM_SPEC_FLOAT(ps);
      if (!real(s, p->minimum, p->maximum, v, why)) return false;
      g_value_set_float(out, static_cast<float>(v));
      return true;
    }
    case G_TYPE_ENUM: {
      auto* ec = static_cast<GEnumClass*>(g_type_class_ref(vt));
      const GEnumValue* ev = g_enum_get_value_by_nick(ec, s.c_str());
      if (!ev) ev = g_enum_get_value_by_name(ec, s.c_str());
      long long iv;
      if (!ev && parse_signed(s, iv) && iv >= G_MININT && iv <= G_MAXINT)
        ev = g_enum_get_value(ec, static_cast<gint>(iv));
      if (ev)
        g_value_set_enum(out, ev->value);
      else {
        std::vector<std::string> nicks;
        for (guint i = 0; i < ec->n_values; ++i) nicks.emplace_back(ec->values[i].value_nick);
        why = one_of(s, nicks);
      }
      g_type_class_unref(ec);
      return ev != nullptr;
    }
    case G_TYPE_FLAGS: {
      auto* fc = static_cast<GFlagsClass*>(g_type_class_ref(vt));
      std::vector<std::string> parts;
      if (is_list) {
        for (const std::string& i : items) parts.push_back(trim(i));
      } else {
        std::string cur;
        for (char c : s) {
          if (c == '+' || c == '|') {
            parts.push_back(trim(cur));
            cur.clear();
          } else {
            cur += c;
          }
        }
        if (!trim(cur).empty() || !parts.empty()) parts.push_back(trim(cur));
      }
      guint flags = 0;
      bool ok = true;
      for (const std::string& part : parts) {
        const GFlagsValue* fv = g_flags_get_value_by_nick(fc, part.c_str());
        if (!fv) fv = g_flags_get_value_by_name(fc, part.c_str());
        unsigned long long uv;
        bool neg;
        if (fv) {
          flags |= fv->value;
        } else if (parse_unsigned(part, uv, neg) && uv <= G_MAXUINT) {
          flags |= static_cast<guint>(uv);
        } else {
          std::vector<std::string> nicks;
          for (guint i = 0; i < fc->n_values; ++i) nicks.emplace_back(fc->values[i].value_nick);
          why = one_of(part, nicks);
          ok = false;
          break;
        }
      }
      if (ok) g_value_set_flags(out, flags);
      g_type_class_unref(fc);
      return ok;
    }
    case G_TYPE_STRING:
      g_value_set_string(out, items.empty() ? "" : items[0].c_str());
      return true;
    default:
      break;
  }
  if (vt == GST_TYPE_CAPS) {
    GstCaps* caps = gst_caps_from_string(s.c_str());
    if (!caps) {
      why = quoted(s) + " is not valid caps (like video/x-raw,width=320,height=240)";
      return false;
    }
    g_value_take_boxed(out, caps);
    return true;
  }
  if (!gst_value_deserialize_with_pspec(out, s.c_str(), ps)) {
    why = quoted(s) + " cannot be read as " + g_type_name(vt);
    return false;
  }
  GValue copy = G_VALUE_INIT;
  g_value_init(&copy, vt);
  g_value_copy(out, &copy);
  const bool changed = g_param_value_validate(ps, &copy);
  g_value_unset(&copy);
  if (changed) {
    why = quoted(s) + " is out of range";
    return false;
  }
  return true;
}

namespace {

// The order the spec's links are made in. Linking checks caps (GST_PAD_LINK_CHECK_CAPS), and a
// caps query travels through every element already linked on either side that passes queries on
// (identity, queue, capsfilter, ...): linking a chain of n elements front to back costs 1 + 2 +
// ... + n queries, quadratic (2,000 elements took over a minute to validate). Joining small groups
// first, in rounds that double the largest group a link may join, costs O(n log n): each element
// takes part in O(log n) queries.
std::vector<std::size_t> link_order(const Spec& spec) {
  const std::size_t n = spec.elements.size();
  std::vector<std::size_t> parent(n), size(n, 1);
  for (std::size_t i = 0; i < n; ++i) parent[i] = i;
  auto find = [&](std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<std::size_t> order, pending;
  for (std::size_t i = 0; i < spec.links.size(); ++i) pending.push_back(i);
  for (std::size_t limit = 2; !pending.empty(); limit *= 2) {
    std::vector<std::size_t> later;
    for (std::size_t i : pending) {
      const Link& l = spec.links[i];
      if (l.src >= n || l.sink >= n) {
        order.push_back(i);
        continue;
      }
      const std::size_t a = find(l.src), b = find(l.sink);
      const std::size_t joined = a == b ? size[a] : size[a] + size[b];
      if (joined > limit && limit < 2 * n) {
        later.push_back(i);
        continue;
      }
      order.push_back(i);
      if (a != b) {
        parent[b] = a;
        size[a] += size[b];
      }
    }
    pending.swap(later);
  }
  return order;
}

}  // namespace

GstElement* build_pipeline(const Spec& spec, Diagnostics& diag, BuildInfo* info) {
  if (spec.launch) return build_launch(spec, diag, info);
  // Unlinked pads are mostly the echo of another problem: looked for only when all else is right.
  const bool clean_before = diag.empty();
  GstElement* pipe = gst_pipeline_new(spec.name.c_str());
  std::vector<GstElement*> els(spec.elements.size(), nullptr);
  std::set<std::string> made;
  for (std::size_t i = 0; i < spec.elements.size(); ++i) {
    const Element& e = spec.elements[i];
    if (!made.insert(e.name).second) {  // a duplicate name, already reported
      continue;
    }
    if (info) info->positions[e.name] = e.pos;
    GstElementFactory* f = gst_element_factory_find(e.factory.c_str());
    if (!f) {
      diag.add(e.factory_pos,
               "unknown element " + quoted(e.factory) + did_you_mean(e.factory, factory_names()));
      continue;
    }
    GstPluginFeature* loaded = gst_plugin_feature_load(GST_PLUGIN_FEATURE(f));
    gst_object_unref(f);
    if (!loaded) {
      diag.add(e.factory_pos, "element " + quoted(e.factory) + " could not be loaded");
      continue;
    }
    f = GST_ELEMENT_FACTORY(loaded);
    auto* klass =
        static_cast<GObjectClass*>(g_type_class_ref(gst_element_factory_get_element_type(f)));
    std::vector<std::string> names{"name"};
    std::vector<GValue> values(1 + e.properties.size());
    for (GValue& v : values) v = G_VALUE_INIT;
    g_value_init(&values[0], G_TYPE_STRING);
    g_value_set_string(&values[0], e.name.c_str());
    bool ok = true;
    const bool caps_item = e.factory == "capsfilter" && !e.properties.empty() &&
                           e.properties[0].name == "caps" &&
                           e.properties[0].name_pos.line == e.factory_pos.line &&
                           e.properties[0].name_pos.column == e.factory_pos.column;
    for (const Property& p : e.properties) {
      if (p.name == "name") {
        diag.add(p.name_pos,
                 "give the element's name with 'name:' beside 'element:', not as a property");
        ok = false;
        continue;
      }
      GParamSpec* ps = g_object_class_find_property(klass, p.name.c_str());
      if (!ps) {
        diag.add(p.name_pos, "element " + quoted(e.factory) + " has no property " + quoted(p.name) +
                                 did_you_mean(p.name, writable_properties(klass)));
        ok = false;
        continue;
      }
      if (!(ps->flags & G_PARAM_WRITABLE)) {
        diag.add(p.name_pos,
                 "property " + quoted(p.name) + " of " + quoted(e.factory) + " is read-only");
        ok = false;
        continue;
      }
      if (std::any_of(p.items.begin(), p.items.end(), [](const Text& t) { return t.broken; })) {
        ok = false;
        continue;
      }
      std::vector<std::string> items;
      for (const Text& t : p.items) items.push_back(t.value);
      if (G_PARAM_SPEC_VALUE_TYPE(ps) == G_TYPE_STRING && is_path_property(ps) &&
          items.size() == 1 && !p.is_list)
        items[0] = resolve_path(p.items[0].from_cli ? spec.cwd : spec.dir, items[0]);
      GValue& v = values[names.size()];
      std::string why;
      if (!convert_value(ps, items, p.is_list, &v, why)) {
        if (caps_item)
          diag.add(p.value_pos, "invalid caps " + quoted(items.empty() ? "" : items[0]));
        else
          diag.add(p.value_pos,
                   "property " + quoted(p.name) + " of " + quoted(e.factory) + ": " + why);
        g_value_unset(&v);
        ok = false;
        continue;
      }
      names.push_back(ps->name);
    }
    if (ok) {
      std::vector<const gchar*> cnames;
      for (const std::string& n : names) cnames.push_back(n.c_str());
      GstElement* el = gst_element_factory_create_with_properties(
          f, static_cast<guint>(names.size()), cnames.data(), values.data());
      if (!el) {
        diag.add(e.factory_pos, "element " + quoted(e.factory) + " could not be created");
      } else if (!gst_bin_add(GST_BIN(pipe), el)) {
        diag.add(e.pos, "element " + quoted(e.name) + " could not be added to the pipeline");
      } else {
        els[i] = el;
      }
    } else {
    }
    for (GValue& v : values)
      if (G_IS_VALUE(&v)) g_value_unset(&v);
    g_type_class_unref(klass);
    gst_object_unref(f);
  }
  std::vector<bool> dynamic(spec.elements.size(), false);
  std::size_t links = 0, delayed = 0;
  for (std::size_t li : link_order(spec)) {
    const Link& l = spec.links[li];
    GstElement* a = els[l.src];
    GstElement* b = els[l.sink];
    if (!a || !b) continue;
    const char* ap = l.src_pad.empty() ? nullptr : l.src_pad.c_str();
    const char* bp = l.sink_pad.empty() ? nullptr : l.sink_pad.c_str();
    if (gst_element_link_pads_full(a, ap, b, bp, GST_PAD_LINK_CHECK_DEFAULT)) {
      ++links;
      continue;
    }
    // A pad that appears later (decodebin, demuxers): link it then, if its caps could fit.
    if (has_sometimes_src(a)) {
      GstCaps* ac = side_caps(a, GST_PAD_SRC, l.src_pad);
      GstCaps* bc = side_caps(b, GST_PAD_SINK, l.sink_pad);
      const bool fits = gst_caps_can_intersect(ac, bc);
      gst_caps_unref(ac);
      gst_caps_unref(bc);
      if (fits) {
        auto* d = new DelayedLink{GST_ELEMENT(gst_object_ref(b)), l.src_pad, l.sink_pad};
        g_signal_connect_data(a, "pad-added", G_CALLBACK(on_pad_added), d, delayed_link_free,
                              GConnectFlags(0));
        dynamic[l.src] = dynamic[l.sink] = true;
        ++delayed;
        continue;
      }
    }
    diag.add(l.pos, link_problem(a, l.src_pad, b, l.sink_pad));
  }
  std::map<std::string, Pos> positions;
  for (const Element& e : spec.elements) positions[e.name] = e.pos;
  check_tee_queues(pipe, positions, Pos{}, diag);
  if (clean_before && diag.empty())
    for (std::size_t i = 0; i < els.size(); ++i)
      if (els[i] && !dynamic[i]) check_unlinked(els[i], spec.elements[i].pos, diag);
  if (info) {
    info->elements = spec.elements.size();
    info->links = links;
    info->dynamic_links = delayed;
  }
  if (!diag.empty()) {
    gst_object_unref(pipe);
    return nullptr;
  }
  return pipe;
}

}  // namespace mimic::pipelines
