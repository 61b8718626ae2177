// Which string properties name files: a mark on the GParamSpec, set by the element's property
// table (elements/element.hpp) and read by pipelines/spec/build.cpp to resolve relative paths
// against the pipeline file, instead of guessing from property names. Header-only and
// GObject-only, so that code which does not link the elements (the pipeline library) can read it:
// the marks live in GLib's qdata under fixed quark names, so they are seen whichever copy of the
// element code registered the type.
#pragma once

#include <glib-object.h>

namespace mimic::gst {

// What a path property names.
enum class PathKind {
  none = 0,
  input = 1,   // a file the element reads (a model, a profile, a ranges file)
  output = 2,  // a file the element writes (a log)
  both = 3,    // read at start when it exists, written at the end (a model being trained)
};

inline GQuark path_quark() { return g_quark_from_static_string("mimic-path-kind"); }
// Set on an element type whose properties were declared with a table: every path property of it
// carries a mark, so an unmarked string property of it is not a path.
inline GQuark paths_declared_quark() { return g_quark_from_static_string("mimic-paths-declared"); }

inline void mark_path(GParamSpec* pspec, PathKind kind) {
  g_param_spec_set_qdata(pspec, path_quark(), GINT_TO_POINTER(int(kind)));
}

inline PathKind path_kind(GParamSpec* pspec) {
  return PathKind(GPOINTER_TO_INT(g_param_spec_get_qdata(pspec, path_quark())));
}

inline void mark_paths_declared(GType type) {
  g_type_set_qdata(type, paths_declared_quark(), GINT_TO_POINTER(1));
}

// True when `pspec` belongs to a type whose path properties are all marked (mimic's elements).
inline bool paths_declared(GParamSpec* pspec) {
  return pspec->owner_type && g_type_get_qdata(pspec->owner_type, paths_declared_quark());
}

}  // namespace mimic::gst
