name: demo
description: >
  make demo, step 2 of 2 (no camera, no robot), after demo-train.yaml: classify a stream of new
  performances while learning from them, then synthesise from what was learned. humanoidsrc
  performs the six behaviours in random order; markertrack finds the markers; seqbuffer cuts one
  sequence per performance by motion, as it would a camera's stream (a sequence starts when the
  figure leaves its rest pose and ends when it is back; the performer's labels only score the
  result: ipca never learns them in self-train mode); ipca classifies each with the model of step 1 and learns the ones that pass
  its gate as the class it found (model file updated at the end); lda-synth
  (learn-from=classification) adds exactly those decisions to the class statistics of step 1,
  never the true label. At the end of the stream lda-synth synthesises the M2+M5 blend and the
  4 most dissimilar behaviours (relative trace, eq. (12)) from the statistics after
  self-training, to the virtual robot (MP4), a marker CSV and the KHR-1 servo log, all at once.
params:
  repetitions:
    default: 10
    description: Rounds of the six behaviours in random order (10 = 60 new performances).
  seed: 2
  noise: 2.0
  width: 320
  height: 240
  q:
    default: 32
    description: Frames per behaviour sequence (as in demo-train.yaml).
  segment:
    default: motion
    choices: [motion, labels]
    description: How seqbuffer cuts the performances (motion = as from a camera; labels = oracle).
  gate:
    default: 0.5
    description: >
      Self-training gate (ipca gate-min-relative-margin): a decision is learned only when its
      margin over the runner-up class is at least this fraction of the runner-up's distance.
  blend: M2+M5
  select-count: 4
  frames-per-behaviour:
    default: 60
    description: Frames played per synthesised behaviour (0 = the mean learned duration).
  out:
    default: ../out
    path: true
    description: >
      Folder of step 1's model.mimic and model.lda (both updated here) and of the outputs
      demo.mp4, synth.csv, servo-log.csv.
  profile:
    default: profiles/khr1-rcb1.yaml
    path: true
pipeline:
  - element: humanoidsrc
    properties: {behaviours: random, repetitions: "${repetitions}", seed: "${seed}",
                 noise: "${noise}"}
  - caps: video/x-raw,format=BGR,width=${width},height=${height},framerate=30/1
  - element: markertrack
  - element: seqbuffer
    properties: {mode: "${segment}", frames: "${q}", post-messages: true}
  - element: ipca
    properties: {mode: self-train, model-location: "${out}/model.mimic", post-messages: true,
                 gate-min-relative-margin: "${gate}"}
  - element: lda-synth
    name: synth
    properties:
      learn-from: classification
      blend: "${blend}"
      select: auto
      select-count: "${select-count}"
      frames-per-behaviour: "${frames-per-behaviour}"
      state-location: "${out}/model.lda"
      post-messages: true
  - element: tee
    name: t
branches:
  - from: t
    chain:
      - element: queue
      - element: skeletonrender
        properties: {width: "${width}", height: "${height}"}
      - element: videoconvert
      - element: x264enc
        properties: {speed-preset: ultrafast, tune: zerolatency}
      - element: mp4mux
      - element: filesink
        properties: {location: "${out}/demo.mp4"}
  - from: t
    chain:
      - element: queue
      - element: markerenc
      - element: filesink
        properties: {location: "${out}/synth.csv"}
  - from: t
    chain:
      - element: queue
      - element: servosink
        properties:
          device: log
          profile: "${profile}"
          log-location: "${out}/servo-log.csv"
          sync: false
          gap-timeout: 0   # nothing arrives while lda-synth learns (it plays at end of stream)
