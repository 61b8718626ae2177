// Pre-start checks of the files a pipeline reads and writes (preflight.hpp).
#include "pipelines/spec/preflight.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>

#include "base/error.hpp"
#include "core/ipca.hpp"
#include "core/ipca_stream.hpp"
#include "elements/path_mark.hpp"

namespace mimic::pipelines {

namespace {

namespace fs = std::filesystem;

std::string quoted(const std::string& s) { return "'" + s + "'"; }

std::string factory_of(GstElement* e) {
  GstElementFactory* f = gst_element_get_factory(e);
  return f ? GST_OBJECT_NAME(f) : "";
}

std::optional<std::string> string_property(GstElement* e, const char* name) {
  GParamSpec* ps = g_object_class_find_property(G_OBJECT_GET_CLASS(e), name);
  if (!ps || G_PARAM_SPEC_VALUE_TYPE(ps) != G_TYPE_STRING) return std::nullopt;
  gchar* v = nullptr;
  g_object_get(e, name, &v, nullptr);
  std::optional<std::string> out;
  if (v && *v) out = v;
  g_free(v);
  return out;
}

// The nick of an enum property ("classify"), empty when there is no such property.
std::string enum_property(GstElement* e, const char* name) {
  GParamSpec* ps = g_object_class_find_property(G_OBJECT_GET_CLASS(e), name);
  if (!ps || !G_IS_PARAM_SPEC_ENUM(ps)) return {};
  gint v = 0;
  g_object_get(e, name, &v, nullptr);
  GEnumValue* ev = g_enum_get_value(G_PARAM_SPEC_ENUM(ps)->enum_class, v);
  return ev ? ev->value_nick : "";
}

std::optional<guint> uint_property(GstElement* e, const char* name) {
  GParamSpec* ps = g_object_class_find_property(G_OBJECT_GET_CLASS(e), name);
  if (!ps || G_PARAM_SPEC_VALUE_TYPE(ps) != G_TYPE_UINT) return std::nullopt;
  guint v = 0;
  g_object_get(e, name, &v, nullptr);
  return v;
}

// GStreamer's elements whose property names a file they write (its folder must exist before
// they start). mimic's elements say it themselves: path marks (elements/path_mark.hpp).
struct Output {
  const char* factory;
  const char* property;
};
constexpr Output kOutputs[] = {
    {"filesink", "location"},
    {"multifilesink", "location"},
    {"splitmuxsink", "location"},
};

class Checker {
 public:
  Checker(const Spec& spec, Diagnostics& diag) : spec_(spec), diag_(diag) {}

  void element(GstElement* e) {
    const std::string f = factory_of(e);
    for (const Output& out : kOutputs)
      if (f == out.factory) output_folder(e, out.property);
    guint n = 0;
    GParamSpec** specs = g_object_class_list_properties(G_OBJECT_GET_CLASS(e), &n);
    for (guint i = 0; i < n; ++i) {
      GParamSpec* ps = specs[i];
      if (!mimic::gst::paths_declared(ps) || (ps->flags & G_PARAM_DEPRECATED)) continue;
      const mimic::gst::PathKind kind = mimic::gst::path_kind(ps);
      if (kind == mimic::gst::PathKind::output || kind == mimic::gst::PathKind::both)
        output_folder(e, ps->name);
      if (kind == mimic::gst::PathKind::input) input_file(e, ps->name);
    }
    g_free(specs);
    if (f == "ipca") ipca(e);
  }

  Preflight result;

 private:
  const Element* spec_element(GstElement* e) const {
    for (const Element& el : spec_.elements)
      if (el.name == GST_ELEMENT_NAME(e)) return &el;
    return nullptr;
  }

  // The place of a property's value in the file, else of the element, else of `launch:`.
  Pos where(GstElement* e, const std::string& property) const {
    if (const Element* el = spec_element(e)) {
      for (const Property& p : el->properties)
        if (p.name == property) return p.value_pos;
      return el->pos;
    }
    return spec_.launch ? spec_.launch->pos : Pos{};
  }

  // The text written in the file for a property ("${q}"), empty when it is not in the file.
  std::string written(GstElement* e, const std::string& property) const {
    const Element* el = spec_element(e);
    if (!el) return {};
    for (const Property& p : el->properties) {
      if (p.name != property || p.value_pos.line == 0) continue;
      std::istringstream in(spec_.source);
      std::string line;
      for (std::size_t i = 0; i < p.value_pos.line && std::getline(in, line);) ++i;
      std::size_t c = p.value_pos.column ? p.value_pos.column - 1 : 0;
      if (c >= line.size()) return {};
      std::string v = line.substr(c);
      if (!v.empty() && (v[0] == '"' || v[0] == '\'')) {
        const std::size_t end = v.find(v[0], 1);
        return v.substr(1, end == std::string::npos ? std::string::npos : end - 1);
      }
      const std::size_t end = v.find_first_of(",}#\n");
      v = v.substr(0, end);
      while (!v.empty() && v.back() == ' ') v.pop_back();
      return v;
    }
    return {};
  }

  // "--set q=32" when the property is written as "${q}" in the file.
  std::string param_hint(GstElement* e, const std::string& property, const std::string& value) {
    const std::string w = written(e, property);
    if (w.size() > 3 && w.rfind("${", 0) == 0 && w.back() == '}' &&
        w.find("${", 2) == std::string::npos)
      return " (--set " + w.substr(2, w.size() - 3) + "=" + value + ")";
    return {};
  }

  std::string show(const std::string& path) const { return display_path(path, spec_.cwd); }

  std::string who(GstElement* e, const std::string& property) const {
    return "property " + quoted(property) + " of " + quoted(GST_ELEMENT_NAME(e));
  }

  // A file an element reads must be there (a missing ranges file or marker profile would stop the
  // element at start; here the place in the pipeline file is named).
  void input_file(GstElement* e, const char* property) {
    const std::optional<std::string> loc = string_property(e, property);
    if (!loc || loc->find("://") != std::string::npos) return;
    std::error_code ec;
    if (fs::exists(*loc, ec)) return;
    diag_.add(where(e, property), who(e, property) + ": " + quoted(show(*loc)) + " does not exist");
  }

  void output_folder(GstElement* e, const char* property) {
    if (factory_of(e) == "servosink") {
      // The log is written only by the log backend.
      const std::optional<std::string> dev = string_property(e, "device");
      if (dev && *dev != "log") return;
    }
    if (factory_of(e) == "ipca" && enum_property(e, "mode") == "classify") return;  // read only
    const std::optional<std::string> loc = string_property(e, property);
    if (!loc || loc->find("://") != std::string::npos) return;
    fs::path folder = fs::path(*loc).parent_path();
    if (folder.empty()) folder = ".";
    std::error_code ec;
    if (fs::is_directory(folder, ec)) return;
    if (fs::exists(folder, ec)) {
      diag_.add(where(e, property), who(e, property) + ": " + quoted(show(folder.string())) +
                                        " is not a folder, so " + quoted(show(*loc)) +
                                        " cannot be written");
      return;
    }
    const fs::path parent = folder.parent_path();
    if (!parent.empty() && !fs::is_directory(parent, ec)) {
      diag_.add(where(e, property),
                who(e, property) + ": the folder " + quoted(show(folder.string())) +
                    " does not exist, nor does " + quoted(show(parent.string())) + ", so " +
                    quoted(show(*loc)) +
                    " could not be written (create the folder, or fix the path)");
      return;
    }
    for (const Preflight::Folder& f : result.folders)
      if (f.path == folder.string()) return;
    result.folders.push_back({folder.string(), who(e, property)});
  }

  // The seqbuffer that cuts the sequences reaching `e`: upstream through elements with one sink
  // pad (queue, tee, capsfilter...). nullptr when there is none or the graph branches.
  static GstElement* upstream_seqbuffer(GstElement* e) {
    GstElement* cur = GST_ELEMENT(gst_object_ref(e));
    for (int hops = 0; hops < 32; ++hops) {
      if (cur->numsinkpads != 1) break;
      GstPad* sink = GST_PAD(cur->sinkpads->data);
      GstPad* peer = gst_pad_get_peer(sink);
      if (!peer) break;
      GstElement* up = gst_pad_get_parent_element(peer);
      gst_object_unref(peer);
      if (!up) break;
      gst_object_unref(cur);
      cur = up;
      if (factory_of(cur) == "seqbuffer") return cur;
    }
    gst_object_unref(cur);
    return nullptr;
  }

  void ipca(GstElement* e) {
    const std::string mode = enum_property(e, "mode");
    const std::optional<std::string> loc = string_property(e, "model-location");
    // As the element asks (a folder there is a model that does not load, not a missing one).
    std::error_code ec;
    const bool exists = loc && fs::exists(*loc, ec);
    const std::string name = GST_ELEMENT_NAME(e);
    const std::optional<std::string> initial = string_property(e, "initial-location");
    IpcaStart start;  // what the element starts from, for core's refusals (core/ipca_stream.hpp)
    for (IpcaMode m : {IpcaMode::train, IpcaMode::classify, IpcaMode::self_train})
      if (mode == to_string(m)) start.mode = m;
    start.model_location = loc.value_or("");
    start.initial_location = initial.value_or("");
    const auto refuse = [&](const IpcaRefusal& r) {
      diag_.add(where(e, r.property), who(e, r.property) + ": " + r.reason);
    };
    if (!exists && initial) {  // the off-line start begins the model (docs/elements.md)
      result.notes.push_back(name + ": the off-line start from " + quoted(show(*initial)) +
                             (loc ? ", a new model " + quoted(show(*loc)) : std::string()));
      return;
    }
    if (!exists) {
      // The element's own refusals (core/ipca_stream.hpp), here before anything starts.
      if (const auto refused =
              refuse_without_model(start, false, loc ? quoted(show(*loc)) : std::string())) {
        refuse(*refused);
      } else if (loc) {
        result.notes.push_back(name + ": a new model " + quoted(show(*loc)) + " (mode=" + mode +
                               ", saved at the end)");
      }
      return;
    }
    std::optional<IncrementalPca> model;
    try {
      model.emplace(IncrementalPca::load(*loc));
    } catch (const std::exception& ex) {
      refuse(refuse_unreadable_model(ex.what()));
      return;
    }
    if (const auto refused = refuse_initial_location(start, model->updates(), quoted(show(*loc)))) {
      refuse(*refused);
      return;
    }
    if (mode == "train" || mode == "self-train") {
      std::vector<ClassSummary> classes = model->classes();
      std::sort(classes.begin(), classes.end(),
                [](const ClassSummary& a, const ClassSummary& b) { return a.label < b.label; });
      std::ostringstream s;
      s << name << ": adding to " << quoted(show(*loc)) << ": " << model->updates()
        << (model->updates() == 1 ? " sequence" : " sequences") << " of " << classes.size()
        << (classes.size() == 1 ? " class" : " classes");
      if (!classes.empty()) {
        s << " (";
        for (std::size_t i = 0; i < classes.size(); ++i) {
          char n[32];
          std::snprintf(n, sizeof n, "%g", classes[i].n);
          s << (i ? ", " : "") << classes[i].label << " " << n;
        }
        s << ")";
      }
      s << "; mode=" << mode << " learns more into it";
      result.notes.push_back(s.str());
    }
    GstElement* sb = upstream_seqbuffer(e);
    if (!sb) return;
    const std::optional<guint> frames = uint_property(sb, "frames");
    if (frames)
      if (const auto why =
              frames_mismatch(*frames, model->frames(), quoted(show(*loc)) + " (" + name + ")"))
        diag_.add(where(sb, "frames"),
                  quoted(GST_ELEMENT_NAME(sb)) + " cuts " + *why +
                      param_hint(sb, "frames", std::to_string(model->frames())));
    gst_object_unref(sb);
  }

  const Spec& spec_;
  Diagnostics& diag_;
};

}  // namespace

std::string display_path(const std::string& path, const std::string& cwd) {
  if (cwd.empty() || path.empty() || fs::path(path).is_relative()) return path;
  const fs::path rel = fs::path(path).lexically_normal().lexically_relative(fs::path(cwd));
  if (rel.empty() || *rel.begin() == "..") return path;
  return rel.string();
}

Preflight preflight(const Spec& spec, GstElement* pipeline, Diagnostics& diag) {
  Checker c(spec, diag);
  GstIterator* it = gst_bin_iterate_recurse(GST_BIN(pipeline));
  GValue v = G_VALUE_INIT;
  std::vector<GstElement*> elements;
  while (gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
    elements.push_back(GST_ELEMENT(gst_object_ref(g_value_get_object(&v))));
    g_value_reset(&v);
  }
  g_value_unset(&v);
  gst_iterator_free(it);
  // In the file's order (the iterator gives the bin's order, newest first).
  std::reverse(elements.begin(), elements.end());
  for (GstElement* e : elements) {
    c.element(e);
    gst_object_unref(e);
  }
  return c.result;
}

std::vector<std::string> create_folders(const Preflight& p, const std::string& cwd) {
  std::vector<std::string> out;
  for (const Preflight::Folder& f : p.folders) {
    std::error_code ec;
    fs::create_directory(f.path, ec);
    if (ec && !fs::is_directory(f.path))
      throw Error("cannot create the folder " + quoted(display_path(f.path, cwd)) + " for " +
                  f.reason + ": " + ec.message());
    out.push_back("created the folder " + quoted(display_path(f.path, cwd)) + " for " + f.reason);
  }
  return out;
}

}  // namespace mimic::pipelines
