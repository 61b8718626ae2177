name: train-video
description: >
  Train from a video file: markertrack tracks the markers in the video, seqbuffer cuts labelled
  behaviour sequences by the time ranges of a ranges file (a video has no labels of its own;
  docs/formats.md, "Labelled time ranges", says how to write one), and ipca learns the eigen
  behaviours (mode=train) into a model file, saved at the end. A tee also records the tracked
  markers as a marker CSV (without labels: with the same ranges file it is the input of
  synthesise.yaml).
params:
  video:
    description: The video file to read (any format decodebin knows).
    path: true
  ranges:
    description: Labelled time ranges of the video, seconds from its start (docs/formats.md).
    path: true
  markers-profile:
    default: profiles/humanoid-markers.yaml
    path: true
  q: 32
  model:
    default: ../out/model.mimic
    path: true
    description: The ipca model (loaded first when it exists, so takes add up; saved at the end).
  out:
    default: ../out/train.csv
    path: true
    description: The tracked marker CSV.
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
  - element: ipca
    properties: {mode: train, model-location: "${model}", post-messages: true}
  - element: fakesink
  - from: t
  - element: queue
  - element: markerenc
  - element: filesink
    properties: {location: "${out}"}
