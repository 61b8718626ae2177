#!/usr/bin/python3
"""How well seqbuffer mode=motion cuts a humanoidsrc stream into its performances.

Runs   SOURCE ! CAPS ! markertrack ! tee
         ! seqbuffer mode=motion [MOTION PROPERTIES]   (the cut under test)
         ! seqbuffer mode=labels                        (the truth: the performer's label runs)
and compares the two sets of segments from their "seqbuffer" bus messages: one-to-one matches,
performances with no segment or several, segments that overlap no performance, and the overlap
(intersection over union) of each segment with the performance it overlaps most. The label ranges
include the still frames at both ends of a performance (humanoidsrc: 10% of it each side), so a
perfect motion cut has an IoU of about 0.8, less for small movements (leg raises).

Needs Debian's python3-gi and the built plugin on GST_PLUGIN_PATH (docs/elements.md, seqbuffer).
"""
import argparse
import sys

import gi

gi.require_version("Gst", "1.0")
from gi.repository import Gst  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--source", default="humanoidsrc behaviours=random repetitions=10 seed=2 noise=2")
    ap.add_argument("--caps", default="video/x-raw,format=BGR,width=320,height=240,framerate=30/1")
    ap.add_argument("--meta", default="tracked", choices=["tracked", "truth"])
    ap.add_argument("--motion", default="", help="extra seqbuffer properties, e.g. 'hold-time=1'")
    ap.add_argument("-v", "--verbose", action="store_true", help="list every mismatch")
    a = ap.parse_args()
    Gst.init(None)
    sink = "fakesink sync=false async=false"
    desc = (f"{a.source} ! {a.caps} ! markertrack ! tee name=t "
            f"t. ! queue ! seqbuffer name=motion mode=motion meta={a.meta} post-messages=true "
            f"{a.motion} ! {sink} "
            f"t. ! queue ! seqbuffer name=labels mode=labels meta={a.meta} post-messages=true ! {sink}")
    p = Gst.parse_launch(desc)
    bus = p.get_bus()
    p.set_state(Gst.State.PLAYING)
    segs = {"motion": [], "labels": []}
    types = Gst.MessageType.ERROR | Gst.MessageType.EOS | Gst.MessageType.ELEMENT
    while True:
        m = bus.timed_pop_filtered(3600 * Gst.SECOND, types)
        if m is None or m.type == Gst.MessageType.EOS:
            break
        if m.type == Gst.MessageType.ERROR:
            print("error:", m.parse_error()[0].message, file=sys.stderr)
            p.set_state(Gst.State.NULL)
            return 1
        s = m.get_structure()
        if s.get_name() == "seqbuffer":
            t0 = s.get_value("timestamp") / 1e9
            t1 = t0 + s.get_value("duration") / 1e9
            segs[m.src.get_name()].append((t0, t1, s.get_value("label"), s.get_value("kept"),
                                           s.get_value("reason")))
    p.set_state(Gst.State.NULL)

    # Every label run is a performance, kept or not (an occluded one is dropped for missing data
    # by the labels seqbuffer too, but it happened).
    truth = segs["labels"]
    cut = segs["motion"]
    kept = [x for x in cut if x[3]]
    hits = [[] for _ in truth]
    ious, unmatched = [], 0
    for x in kept:
        ov = [max(0.0, min(x[1], t[1]) - max(x[0], t[0])) for t in truth]
        j = max(range(len(truth)), key=lambda i: ov[i]) if truth else -1
        if j < 0 or ov[j] <= 0:
            unmatched += 1
            if a.verbose:
                print(f"  segment {x[0]:.2f}-{x[1]:.2f} s overlaps no performance")
            continue
        hits[j].append(x)
        ious.append(ov[j] / (max(x[1], truth[j][1]) - min(x[0], truth[j][0])))
    if a.verbose:
        for x in cut:
            if not x[3]:
                print(f"  dropped {x[0]:.2f}-{x[1]:.2f} s: {x[4]}")
        for t, h in zip(truth, hits):
            if len(h) != 1:
                print(f"  performance {t[2]} {t[0]:.2f}-{t[1]:.2f} s: {len(h)} segments")
    one = sum(1 for h in hits if len(h) == 1)
    print(f"performances {len(truth)}; motion segments {len(cut)} ({len(kept)} kept, "
          f"{len(cut) - len(kept)} dropped)")
    print(f"one-to-one {one}; performances with no segment {sum(1 for h in hits if not h)}, "
          f"with several {sum(1 for h in hits if len(h) > 1)}; segments over no performance "
          f"{unmatched}")
    if ious:
        ious.sort()
        print(f"IoU with the performance: min {ious[0]:.3f} median {ious[len(ious) // 2]:.3f} "
              f"mean {sum(ious) / len(ious):.3f}")
    return 0 if one == len(truth) and unmatched == 0 and len(kept) == len(truth) else 2


if __name__ == "__main__":
    sys.exit(main())
