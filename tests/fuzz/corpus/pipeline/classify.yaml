name: classify
description: >
  No camera, no robot. The built-in performer performs a stream of new performances of M1-M6 in
  random order, with rest between them; markertrack finds the markers, seqbuffer cuts the stream
  into behaviours and ipca classifies each with the model learned by demo.yaml (or any training
  run) and, in self-train mode, keeps learning from the ones it is sure of (the gate). With
  segment=motion (the default) a sequence starts when the figure leaves its rest pose and ends when
  it is back, as for a camera; segment=labels cuts at the performer's label boundaries instead (an
  oracle, to tell segmentation errors from classification errors). The performer's labels never
  reach ipca's decisions: they only score the result (the "true-label" field of each
  ipca-classification message, the majority label of the sequence's frames).
params:
  model:
    default: ../out/model.mimic
    path: true
    description: The model to classify with (updated at the end in self-train mode).
  mode:
    default: self-train
    choices: [classify, self-train]
  segment:
    default: motion
    choices: [motion, labels]
    description: How seqbuffer cuts the performances (motion = as from a camera; labels = oracle).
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
    properties: {mode: "${segment}", frames: "${q}"}
  - element: ipca
    properties: {mode: "${mode}", model-location: "${model}", post-messages: true}
  - element: fakesink
