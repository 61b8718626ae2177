// GST_ELEMENT_REGISTER_DECLARE for every element of the plugin (each defined in its own file).
#pragma once

#include <gst/gst.h>

// The author of every element (gst-inspect-1.0 "Author").
#define MIMIC_AUTHOR "The mimic project"

G_BEGIN_DECLS
GST_ELEMENT_REGISTER_DECLARE(seqbuffer);
GST_ELEMENT_REGISTER_DECLARE(lda_synth);
GST_ELEMENT_REGISTER_DECLARE(servosink);
GST_ELEMENT_REGISTER_DECLARE(humanoidsrc);
GST_ELEMENT_REGISTER_DECLARE(skeletonrender);
GST_ELEMENT_REGISTER_DECLARE(markerenc);
GST_ELEMENT_REGISTER_DECLARE(markerparse);
GST_ELEMENT_REGISTER_DECLARE(markertrack);
GST_ELEMENT_REGISTER_DECLARE(ipca);
GST_ELEMENT_REGISTER_DECLARE(decisionenc);
GST_ELEMENT_REGISTER_DECLARE(behaviouroverlay);
G_END_DECLS
