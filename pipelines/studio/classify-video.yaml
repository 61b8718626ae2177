name: classify-video
description: >
  Classify the behaviours of a video (mimic studio's "classify" view): markertrack tracks the
  markers, seqbuffer cuts the performances by motion (as from a camera: a video has no labels),
  and ipca classifies each sequence with a trained model, posting one ipca-classification message
  per sequence (its label, margin and times). The model is not changed (mode=classify).
params:
  video:
    description: The video file to read (any format decodebin knows).
    path: true
  markers-profile:
    default: ../profiles/humanoid-markers.yaml
    path: true
  model:
    path: true
    description: The ipca model to classify with (train-video.yaml writes one).
  q: 32
pipeline:
  - element: filesrc
    properties: {location: "${video}"}
  - element: decodebin
  - element: videoconvert
  - element: markertrack
    properties: {profile: "${markers-profile}"}
  - element: seqbuffer
    properties: {mode: motion, frames: "${q}"}
  - element: ipca
    properties: {mode: classify, model-location: "${model}", post-messages: true}
  - element: fakesink
    properties: {async: false}
