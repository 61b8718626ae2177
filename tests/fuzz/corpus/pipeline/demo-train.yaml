name: demo-train
description: >
  make demo, step 1 of 2 (no camera, no robot): learn from labelled performances. The built-in
  performer (humanoidsrc) performs the six behaviours M1-M6 in order, `repetitions` times;
  markertrack finds its markers in the video, seqbuffer cuts the performances by their labels,
  ipca learns the eigen behaviours (model file) and lda-synth the class statistics of the
  labelled sequences (state file, learn-from=labels). Nothing is synthesised here: step 2
  (demo.yaml) classifies new performances while learning from them, then synthesises.
params:
  repetitions:
    default: 5
    description: Rounds of M1..M6 performed (the labelled training data).
  seed: 1
  noise: 2.0
  width: 320
  height: 240
  q:
    default: 32
    description: Frames per behaviour sequence (seqbuffer frames); the same in step 2.
  out:
    default: ../out
    path: true
    description: Folder of the outputs model.mimic and model.lda (must exist).
pipeline:
  - element: humanoidsrc
    properties: {repetitions: "${repetitions}", seed: "${seed}", noise: "${noise}"}
  - caps: video/x-raw,format=BGR,width=${width},height=${height},framerate=30/1
  - element: markertrack
  - element: seqbuffer
    properties: {mode: labels, frames: "${q}", post-messages: true}
  - element: ipca
    properties: {mode: train, model-location: "${out}/model.mimic", post-messages: true}
  - element: lda-synth
    properties:
      learn-from: labels
      trigger: action          # learns only: no synthesis at end of stream, the state is saved
      state-location: "${out}/model.lda"
  - element: fakesink
