name: classify
description: >
  No camera, no robot. The built-in performer performs a stream of new performances of M1-M6 in
  random order; markertrack finds the markers, seqbuffer cuts one sequence per performance, and
  ipca classifies each with the model learned by demo.yaml (or any training run) and, in
  self-train mode, keeps learning from the ones it is sure of (the gate). The performer's labels
  only cut the performances and score the result (the "true-label" field of each
  ipca-classification message): ipca never reads them in classify or self-train mode.
params:
  model:
    default: ../out/model.mimic
    path: true
    description: The model to classify with (updated at the end in self-train mode).
  mode:
    default: self-train
    choices: [classify, self-train]
  repetitions:
    default: 10
    description: Rounds of the six behaviours in random order (10 = 60 performances).
  seed: 2
  noise: 2.0
  width: 320
  height: 240
  q: 32
pipeline:
  - element: humanoidsrc
    properties: {behaviours: random, repetitions: "${repetitions}", seed: "${seed}",
                 noise: "${noise}"}
  - caps: video/x-raw,format=BGR,width=${width},height=${height},framerate=30/1
  - element: markertrack
  - element: seqbuffer
    properties: {mode: labels, frames: "${q}"}
  - element: ipca
    properties: {mode: "${mode}", model-location: "${model}", post-messages: true}
  - element: fakesink
