// GST_ELEMENT_REGISTER_DECLARE for every element of the plugin (each defined in its own file).
#pragma once

#include <gst/gst.h>

G_BEGIN_DECLS
GST_ELEMENT_REGISTER_DECLARE(seqbuffer);
GST_ELEMENT_REGISTER_DECLARE(lda_synth);
GST_ELEMENT_REGISTER_DECLARE(servosink);
GST_ELEMENT_REGISTER_DECLARE(humanoidsrc);
GST_ELEMENT_REGISTER_DECLARE(skeletonrender);
GST_ELEMENT_REGISTER_DECLARE(markerenc);
GST_ELEMENT_REGISTER_DECLARE(markerparse);
GST_ELEMENT_REGISTER_DECLARE(markertrack);
G_END_DECLS
