// Labelled time ranges (docs/formats.md, "Labelled time ranges") made from a labelled frame
// stream, and written as the ranges file that seqbuffer's ranges-location and
// read_label_ranges() read (core/segment.hpp). `mimic ranges from-markers` is the command.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "core/markers.hpp"
#include "core/segment.hpp"

namespace mimic {

// One range per run of consecutive frames with the same non-empty label; unlabelled frames
// belong to no range. A boundary lies halfway between the last frame of one run and the first
// frame of the next (half a frame interval before the first frame, at 0 at the earliest, and
// after the last), so every frame is inside its range by half a frame interval and the ranges
// label the same frames again if the times come back slightly changed (a video's timestamps
// rounded to its time base). The frame interval is 1/fps when fps > 0, else the median
// interval between frames (0 for a single frame: its range is [t, t + 1e-3)).
// Frames must be in time order (as read_marker_file gives them).
std::vector<LabelRange> label_ranges_from_frames(std::span<const Frame> frames, double fps = 0.0);

// The ranges as a ranges file: optional comment lines ("# " + each line of `comment`), the
// header line start,end,label, then one line per range, times written so they read back
// exactly. Throws mimic::Error for a range parse_label_ranges would refuse.
std::string label_ranges_text(std::span<const LabelRange> ranges, const std::string& comment = {});

}  // namespace mimic
