name: track-video
description: >
  Track the markers of a video (mimic studio's "track" step): markertrack with a marker profile
  records every frame's markers as a marker CSV, and seqbuffer's motion segmentation (the cuts
  classify-video.yaml and a camera stream get) posts one message per segment, which the studio
  shows as suggested cut points.
params:
  video:
    description: The video file to read (any format decodebin knows).
    path: true
  markers-profile:
    default: ../profiles/humanoid-markers.yaml
    path: true
  out:
    path: true
    description: The tracked marker CSV.
pipeline:
  - element: filesrc
    properties: {location: "${video}"}
  - element: decodebin
  - element: videoconvert
  - element: markertrack
    properties: {profile: "${markers-profile}"}
  - element: tee
    name: t
  - element: queue
  - element: markerenc
  - element: filesink
    properties: {location: "${out}"}
  - from: t
  - element: queue
  - element: seqbuffer
    properties: {mode: motion, post-messages: true}
  - element: fakesink
    properties: {async: false}
