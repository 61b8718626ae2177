// Registration from a short clip (`mimic markers suggest CLIP --layout FILE`): which colour blobs
// are the figure's markers, what each is called, and a marker profile markertrack uses as it is.
//
// The clip's idea: the figure moves, the clutter does not. Round colour blobs (saturated ones, and
// pale bright ones) are found in every frame and followed through the clip, with the camera's
// own motion (bumps, shake) taken out: the offset that puts the most lasting blobs of a frame on
// like blobs of the first frame, more than the figure has markers (the room's still things), or,
// in a plain room, a jump that moves the figure's markers alike (marker_register.cpp); in a room
// of many lasting tracks (at least 8, and more than twice the markers) what is left of the
// camera's motion is taken out again per frame, the median offset of those tracks (then of the
// ones that are still), so that still things stay still under shake. Each followed blob (a track)
// has a presence, a motion, a colour and a size; every two tracks have the spread of the distance
// between them. Then:
//  - with a layout (names and bones), the markers are named by the figure's geometry: the layout's
//    bones are matched to pairs of tracks whose distance stays nearly constant and short (a bone
//    is a rigid link between neighbours), one track per marker, by a branch-and-bound (the 6
//    best-fitting tracks per marker) over the layout's tree of bones; a still blob, a blob present
//    only part of the time, a layout marker left without a blob, a bone whose mirror twin (the
//    other thigh) is more than 1.5 times longer or shorter, and two named markers within 8 degrees
//    of hue that are not twins (a suit's markers are told apart by colour; l_knee and r_knee may
//    share one) cost extra. Left and right are
//    told apart by the figure facing the camera: a marker named l_*/left* lies at larger image x
//    than its r_*/right* twin (as humanoidsrc and MSR Action3D draw the performer), unless
//    `facing_camera` is false. With the layout's rest pose (core/layout_file.hpp: where each
//    marker sits on the figure standing at rest), each bone also costs the angle between its
//    rest direction and its mean direction in the clip, and the naming is then held against the
//    rest pose itself: a similarity (scale, position, at most 20 degrees of tilt) is fitted to
//    the named tracks, each marker's miss of it (capped: a raised arm) becomes a cost of where
//    the marker is, the search runs again, and the naming whose own fit misses least, with the
//    bones' costs, is kept. So up and down, and one chain from another, come from the pose when
//    the figure hardly moves.
//  - with a marker count, the count's most present moving tracks nearest the figure are kept and
//    named marker1..N from top to bottom (no bones);
//  - with neither, every moving track present most of the clip is kept.
// Colour windows are made from the kept markers only (not from the clutter): markers whose hues
// lie within a few degrees share one window (told apart by markertrack's geometry), every other
// window reaches at most halfway to the nearest other marker's hue, so markers 10 degrees apart get
// two windows. A pale marker's window is bounded in saturation below the saturated ones'.
#pragma once

#include <cstddef>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/layout_file.hpp"
#include "core/marker_profile.hpp"
#include "core/markers.hpp"

namespace mimic {

struct RegisterOptions {
  double min_saturation = 0.45;   // a saturated marker pixel is at least this saturated ...
  double min_value = 0.3;         // ... and this bright
  double pale_saturation = 0.14;  // a pale marker pixel: saturation in [pale, min_saturation) ...
  double pale_value = 0.7;        // ... and at least this bright (0 or >= 1 turns pale markers off)
  int min_area = 12;              // blob area limits, pixels
  int max_area = 20000;
  double min_roundness = 0.45;  // area / area of the bounding circle
  double min_presence = 0.4;    // a track seen in fewer of the clip's frames is dropped
  double still_motion = 2.0;    // px: a track that never moves farther from its median is still
  bool facing_camera = true;    // l_* markers at larger image x than r_* (see above)
  std::size_t max_search = 4000000;  // branch-and-bound nodes before the best so far is taken
};

// One followed blob: what registration knows about a candidate.
struct ClipTrack {
  std::size_t first = 0;  // first frame seen
  double x0 = 0, y0 = 0;  // its position there (continuous pixel coordinates)
  double presence = 0;    // fraction of the clip's frames it was seen in
  double motion = 0;      // px (camera motion taken out): 90th percentile distance from its median
  double hue = 0;         // degrees, chroma-weighted circular mean
  double saturation = 0, value = 0;  // medians
  double radius = 0;                 // median radius, px
  bool pale = false;
  std::string name;  // the marker's name when kept, else empty
};

struct Registration {
  MarkerProfile profile;          // the kept markers (named, with windows, sizes, positions, bones)
  std::vector<ClipTrack> tracks;  // every track considered, kept ones named
  std::vector<std::size_t> kept;  // profile.markers[i] came from tracks[kept[i]]
  std::vector<std::string> missing;  // layout markers no track was found for (not in the profile)
  std::size_t frames = 0;            // frames of the clip used
  // Per frame, the camera's shift against the first frame (what a still point moved by), px.
  std::vector<cv::Point2d> camera;
  int colours = 0;                // distinct colour windows in the profile
  double cost = 0;                // the naming's cost (layout mode)
  bool search_exhausted = false;  // the naming search hit max_search (best so far taken)
};

// `frames`: the clip, 8-bit BGR, all of one size (two frames at least; one frame works, without
// motion). `layout`: names and bones (dims ignored), or nullptr. `count`: markers wanted when no
// layout is given (0 = every moving track). Throws mimic::Error naming what is wrong (no frame,
// frames of different sizes, nothing found, fewer tracks than `count`).
// `rest`: the layout's rest pose (core/layout_file.hpp; empty: none, the naming then goes by the
// bones alone), one point per layout marker.
Registration register_markers(const std::vector<cv::Mat>& frames, const Layout* layout,
                              std::size_t count, const RegisterOptions& options = {},
                              const RestPose& rest = {});

}  // namespace mimic
