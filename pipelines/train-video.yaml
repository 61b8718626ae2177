name: train-video
description: >
  Train from a video file: markertrack tracks the markers in the video, seqbuffer cuts labelled
  behaviour sequences by the time ranges of a ranges file (a video has no labels of its own;
  `mimic ranges from-markers` writes one from a labelled marker CSV, docs/formats.md, "Making a
  ranges file", says how else), and ipca learns the eigen behaviours (mode=train) into the model
  file, saved at the end. An existing model is added to (`mimic run` says so at the start, with
  what it holds); the run ends with the sequences learned per class. With `markers`, a tee also
  records the tracked markers as a marker CSV (without labels: with the same ranges file it is
  the input of synthesise.yaml).
params:
  video:
    description: The video file to read (any format decodebin knows).
    path: true
  ranges:
    description: Labelled time ranges of the video, seconds from its start (docs/formats.md).
    path: true
  model:
    description: >
      The ipca model to learn into (required: name it, so that no other run's model is added to
      by mistake); loaded first when it exists, so takes add up; saved at the end.
    path: true
  markers-profile:
    default: profiles/humanoid-markers.yaml
    path: true
  q:
    default: 32
    description: Frames per sequence (seqbuffer frames); classify with the same.
  markers:
    default: ""
    path: true
    description: Also record the tracked markers to this marker CSV ("" = not recorded).
pipeline:
  - element: filesrc
    properties: {location: "${video}"}
  - element: decodebin
  - element: videoconvert
  - element: markertrack
    properties: {profile: "${markers-profile}", post-messages: false}
  - element: tee
    name: t
  - element: queue
  - element: seqbuffer
    properties: {mode: labels, frames: "${q}", ranges-location: "${ranges}"}
  - element: ipca
    properties: {mode: train, model-location: "${model}", post-messages: true}
  - element: fakesink
    properties: {sync: false, async: false}
branches:
  - from: t
    when: "${markers} != "
    chain:
      - element: queue
      - element: markerenc
      - element: filesink
        properties: {location: "${markers}"}
