name: train-video
description: >
  Track the markers in a video file and record the labelled marker stream (markerenc) and the
  behaviour sequences seen; the CSV is the training input of synthesise.yaml. Labels come from a
  ranges file (docs/formats.md), since a video file has none.
params:
  video:
    description: The video file to read (any format decodebin knows).
    path: true
  ranges:
    description: Labelled time ranges of the video (docs/formats.md).
    path: true
  markers-profile:
    default: profiles/humanoid-markers.yaml
    path: true
  q: 32
  out:
    default: ../out/train.csv
    path: true
pipeline:
  - element: filesrc
    properties: {location: "${video}"}
  - element: decodebin
  - element: videoconvert
  - element: markertrack
    properties: {profile: "${markers-profile}"}
  - element: tee
    name: t
  - element: queue
  - element: seqbuffer
    properties: {mode: labels, frames: "${q}", ranges-location: "${ranges}"}
  - element: fakesink
  - from: t
  - element: queue
  - element: markerenc
  - element: filesink
    properties: {location: "${out}"}
