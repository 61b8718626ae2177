name: classify-video
description: >
  Classify the behaviours in a video file with a learned model (train one with
  train-video.yaml): markertrack tracks the markers in the video, seqbuffer cuts it into behaviour
  sequences by motion (a sequence starts when the figure leaves its rest pose and ends when it is
  back, as for a camera), and ipca decides which learned behaviour each one is. The decisions go
  to a CSV as they are made (decisionenc: start,end,label,distance,margin,unknown, and true_label
  when a ranges file gives the video's labels), and to an MP4 of the video with the tracked stick
  figure and the decided behaviour drawn over the frames it covers (behaviouroverlay). `mimic run`
  ends with how many were decided and unknown, and the accuracy and confusion matrix when the
  labels are known.
params:
  video:
    description: The video file to classify (anything decodebin reads).
    path: true
  model:
    description: The ipca model to classify with (train-video.yaml writes one); it must exist.
    path: true
  markers-profile:
    default: profiles/humanoid-markers.yaml
    path: true
    description: markertrack's marker profile (the colours of the figure's markers and its bones).
  decisions:
    default: ../out/classify-video.csv
    path: true
    description: The decisions CSV, one line per sequence, written as the stream goes ("" = none).
  overlay:
    default: ../out/classify-video.mp4
    path: true
    description: The video with the stick figure and the decisions drawn on it ("" = none).
  ranges:
    default: ""
    path: true
    description: >
      Optional labelled time ranges of the video (docs/formats.md): the true labels, only to
      score the decisions (true_label, accuracy); never used to decide.
  segment:
    default: motion
    choices: [motion, labels]
    description: >
      How seqbuffer cuts the video: motion (as from a camera) or labels (at the boundaries of the
      ranges file: an oracle, to tell cutting errors from classification errors).
  mode:
    default: classify
    choices: [classify, self-train]
    description: classify (the model is only read) or self-train (learns the confident ones).
  q:
    default: 32
    description: Frames per sequence (seqbuffer frames); must be the model's (checked before start).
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
    properties: {mode: "${segment}", frames: "${q}", ranges-location: "${ranges}"}
  - element: ipca
    properties: {mode: "${mode}", model-location: "${model}", post-messages: true}
  - element: tee
    name: d
  - element: queue
  - element: fakesink
    properties: {sync: false, async: false}
branches:
  - from: d
    when: "${decisions} != "
    chain:
      - element: queue
      - element: decisionenc
      - element: filesink
        properties: {location: "${decisions}", buffer-mode: unbuffered, async: false}
  # The overlay waits for each decision before it draws the frames the decision covers, so the
  # video branch holds the frames of the sequence in progress (a queue without limits).
  - from: d
    when: "${overlay} != "
    chain:
      - element: queue
    to: overlay.decisions
  - from: t
    when: "${overlay} != "
    chain:
      - element: queue
        properties: {max-size-buffers: 0, max-size-bytes: 0, max-size-time: 0}
      - element: behaviouroverlay
        name: overlay
      - element: videoconvert
      - element: x264enc
        properties: {speed-preset: ultrafast, tune: zerolatency}
      - element: mp4mux
      - element: filesink
        properties: {location: "${overlay}"}
