name: demo
description: >
  No camera, no robot. The built-in performer (humanoidsrc) performs the six behaviours M1-M6;
  markertrack finds its markers in the video, seqbuffer cuts the labelled performances into
  behaviour sequences, ipca learns the eigen behaviours (model saved at the end), lda-synth learns
  the class statistics and at the end of the stream synthesises the M2+M5
  blend and the 4 most dissimilar behaviours (relative trace, eq. (12)). The synthesis goes to the
  virtual robot (MP4), a marker CSV and the KHR-1 servo log, all at once.
params:
  repetitions:
    default: 5
    description: Rounds of M1..M6 performed (training data).
  seed: 1
  noise: 2.0
  width: 320
  height: 240
  q:
    default: 32
    description: Frames per behaviour sequence (seqbuffer frames).
  blend: M2+M5
  select-count: 4
  frames-per-behaviour:
    default: 60
    description: Frames played per synthesised behaviour (0 = the mean learned duration).
  out:
    default: ../out
    path: true
    description: Folder of the outputs (must exist).
  profile:
    default: profiles/khr1-rcb1.yaml
    path: true
pipeline:
  - element: humanoidsrc
    properties: {repetitions: "${repetitions}", seed: "${seed}", noise: "${noise}"}
  - caps: video/x-raw,format=BGR,width=${width},height=${height},framerate=30/1
  - element: markertrack
  - element: seqbuffer
    properties: {mode: labels, frames: "${q}"}
  - element: ipca
    properties: {mode: train, model-location: "${out}/model.mimic", post-messages: true}
  - element: lda-synth
    name: synth
    properties:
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
