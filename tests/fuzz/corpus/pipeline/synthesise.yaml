name: synthesise
description: >
  Learn from labelled marker files (a marker CSV from markerenc, mimic import or a tracked take)
  and synthesise a blend and the most dissimilar behaviours; --set sink=file (default) writes the
  virtual robot's video and the synthesised markers, --set sink=robot plays them on a robot.
params:
  input:
    default: ../out/train.csv
    path: true
    description: Labelled marker CSV to learn from.
  ranges:
    default: ""
    path: true
    description: >
      Labelled time ranges of the input (docs/formats.md), for a CSV without labels (the tracked
      markers recorded by train-video.yaml or train-camera.yaml); empty: the CSV's label column.
  q: 32
  blend: M2+M5
  select-count: 4
  frames-per-behaviour: 0
  max-speed:
    default: 300.0
    description: Marker speed limit (px/s) of the transitions from and back to rest.
  sink:
    default: file
    choices: [file, robot]
    description: "file: MP4 + marker CSV; robot: servosink."
  video:
    default: ../out/synth.mp4
    path: true
  markers:
    default: ../out/synth.csv
    path: true
  device:
    default: auto
    description: servosink device (auto, log, maestro, rcb1, ...).
  profile:
    default: profiles/khr1-rcb1.yaml
    path: true
  gap-timeout:
    default: 0
    description: >
      servosink gap-timeout (ms). 0 by default: lda-synth sends nothing while it learns (it plays
      at end of stream), which a gap watch would take for a stalled stream.
  log:
    default: ../out/servo-log.csv
    path: true
    description: servosink log-location (device=log).
pipeline:
  - element: filesrc
    properties: {location: "${input}"}
  - element: markerparse
  - element: seqbuffer
    properties: {mode: labels, frames: "${q}", ranges-location: "${ranges}"}
  - element: lda-synth
    properties:
      blend: "${blend}"
      select: auto
      select-count: "${select-count}"
      frames-per-behaviour: "${frames-per-behaviour}"
      max-speed: "${max-speed}"
  - element: tee
    name: t
branches:
  - from: t
    when: "${sink} == file"
    chain:
      - element: queue
      - element: skeletonrender
      - element: videoconvert
      - element: x264enc
        properties: {speed-preset: ultrafast}
      - element: mp4mux
      - element: filesink
        properties: {location: "${video}"}
  - from: t
    when: "${sink} == file"
    chain:
      - element: queue
      - element: markerenc
      - element: filesink
        properties: {location: "${markers}"}
  - from: t
    when: "${sink} == robot"
    chain:
      - element: queue
      - element: servosink
        properties:
          device: "${device}"
          profile: "${profile}"
          log-location: "${log}"
          gap-timeout: "${gap-timeout}"
