// Readable one-line forms of what a running pipeline says on its bus.
#pragma once

#include <gst/gst.h>

#include <string>

namespace mimic::pipelines {

// "0:00:01.234"; "-:--:--.---" for GST_CLOCK_TIME_NONE.
std::string format_clock(GstClockTime t);

// A structure in one compact line: "ipca-classification label=wave distance=0.42". Timestamp
// fields (timestamp, stream-time, running-time, duration, endtime) are left out (the caller
// prints the time first); strings without spaces are unquoted, numbers are short, long values
// are cut to 60 characters with "...".
std::string format_structure(const GstStructure* s);

// The field "running-time" (or "timestamp") of an element message, else GST_CLOCK_TIME_NONE.
GstClockTime message_time(const GstStructure* s);

// "filesrc0", or "decodebin0/qtdemux0" inside bins (the top-level pipeline left out).
std::string object_path(GstObject* o);

// The useful part of an error's debug string: GStreamer's "file.c(123): function (): /path:\n"
// prefix removed.
std::string clean_debug(const char* debug);

}  // namespace mimic::pipelines
