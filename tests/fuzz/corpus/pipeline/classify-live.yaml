name: classify-live
description: >
  Classify what a camera sees, live: v4l2src, markertrack, seqbuffer cutting performances by motion
  (a sequence starts when the figure leaves its rest pose and ends when it is back; a pose held
  longer than hold-time ends it too and becomes the rest pose), and ipca classifying each with a
  learned model (self-train keeps learning from the confident ones). segment=labels cuts at the
  label meta instead, for a source that labels its frames. The results are ipca-classification
  messages on the bus, printed by `mimic run`. Stop with Ctrl-C.
params:
  device:
    default: /dev/video0
    description: The V4L2 camera.
  markers-profile:
    default: profiles/humanoid-markers.yaml
    path: true
  model:
    default: ../out/model.mimic
    path: true
  mode:
    default: classify
    choices: [classify, self-train]
  segment:
    default: motion
    choices: [motion, labels]
    description: >
      How seqbuffer cuts the performances; labels only cuts anything when the frames carry label
      metadata, which a plain camera does not give.
  q: 32
restart: {policy: on-error, max: 5, backoff: 1s}
pipeline:
  - element: v4l2src
    properties: {device: "${device}"}
  - element: videoconvert
  - element: markertrack
    properties: {profile: "${markers-profile}"}
  - element: seqbuffer
    properties: {mode: "${segment}", frames: "${q}"}
  - element: ipca
    properties: {mode: "${mode}", model-location: "${model}", post-messages: true}
  # seqbuffer reports its latency (max-duration + a frame, ~10 s): a synchronising sink would hold
  # each sequence that long in the streaming thread, stalling the camera. The results are the bus
  # messages, so the sink need not wait.
  - element: fakesink
    properties: {sync: false}
