name: train-camera
description: >
  Train from a camera (v4l2src): markertrack tracks the markers, seqbuffer cuts labelled behaviour
  sequences by the time ranges of a ranges file — the script you perform to, in seconds from the
  start of the run (docs/formats.md, "Labelled time ranges") — and ipca learns the eigen
  behaviours (mode=train) into a model file, saved at the end. A tee also records the tracked
  markers as a marker CSV. Stop with Ctrl-C: the model is saved and the CSV finalised.
params:
  device:
    default: /dev/video0
    description: The V4L2 camera.
  ranges:
    description: What is performed when, seconds from the start of the run (docs/formats.md).
    path: true
  markers-profile:
    default: profiles/humanoid-markers.yaml
    path: true
  q: 32
  model:
    default: ../out/model.mimic
    path: true
    description: The ipca model (loaded first when it exists, so sessions add up; saved at the end).
  out:
    default: ../out/camera.csv
    path: true
    description: The tracked marker CSV.
# No restart policy (unlike classify-live.yaml): the ranges are times from the start of one run, so
# a restarted run would no longer match the script.
pipeline:
  - element: v4l2src
    properties: {device: "${device}"}
  - element: videoconvert
  - element: markertrack
    properties: {profile: "${markers-profile}", post-messages: false}
  - element: tee
    name: t
  - element: queue
  - element: seqbuffer
    properties: {mode: labels, frames: "${q}", ranges-location: "${ranges}", post-messages: true}
  - element: ipca
    properties: {mode: train, model-location: "${model}", post-messages: true}
  - element: fakesink
    # No clock wait: seqbuffer reports its latency (max-duration + a frame, ~10 s); a synchronised
    # sink here would give the whole pipeline that latency, and the model is the result, not the
    # timing of the sequences.
    properties: {sync: false}
  - from: t
  - element: queue
  - element: markerenc
  - element: filesink
    properties: {location: "${out}"}
