name: train-camera
description: >
  Track the markers seen by a camera (v4l2src) and record the marker stream and the behaviour
  sequences cut by motion (seqbuffer mode=motion). Stop with Ctrl-C: the file is finalised.
params:
  device:
    default: /dev/video0
    description: The V4L2 camera.
  markers-profile:
    default: profiles/humanoid-markers.yaml
    path: true
  q: 32
  out:
    default: ../out/camera.csv
    path: true
restart: {policy: on-error, max: 5, backoff: 1s}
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
    properties: {mode: motion, frames: "${q}", post-messages: true}
  - element: fakesink
  - from: t
  - element: queue
  - element: markerenc
  - element: filesink
    properties: {location: "${out}"}
