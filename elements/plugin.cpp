// The mimic GStreamer plugin: registers every element (one GST_ELEMENT_REGISTER per element).
#include <gst/gst.h>

#include "elements/elements.hpp"
#include "elements/streams.hpp"

static gboolean plugin_init(GstPlugin* plugin) {
  mimic::gst::register_metas();
  // One line per element, in the order of the pipeline; the plugin loads if any registers.
  gboolean ok = FALSE;
  ok |= GST_ELEMENT_REGISTER(humanoidsrc, plugin);
  ok |= GST_ELEMENT_REGISTER(markertrack, plugin);
  ok |= GST_ELEMENT_REGISTER(seqbuffer, plugin);
  ok |= GST_ELEMENT_REGISTER(ipca, plugin);
  ok |= GST_ELEMENT_REGISTER(decisionenc, plugin);
  ok |= GST_ELEMENT_REGISTER(behaviouroverlay, plugin);
  ok |= GST_ELEMENT_REGISTER(lda_synth, plugin);
  ok |= GST_ELEMENT_REGISTER(skeletonrender, plugin);
  ok |= GST_ELEMENT_REGISTER(markerenc, plugin);
  ok |= GST_ELEMENT_REGISTER(markerparse, plugin);
  ok |= GST_ELEMENT_REGISTER(servosink, plugin);
  return ok;
}

GST_PLUGIN_DEFINE(
    GST_VERSION_MAJOR, GST_VERSION_MINOR, mimic,
    "mimic: learn behaviours from coloured markers with on-line PCA, synthesise and play "
    "them on a virtual or real robot",
    plugin_init, VERSION, "LGPL", "mimic", "mimic")
