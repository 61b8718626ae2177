# A pipeline of stock GStreamer elements: a test pattern, split in two branches, one counted by a
# fakesink and one written to a raw file beside this one (out/testsrc.raw unless --set out=...).
#   mimic validate pipelines/examples/testsrc.yaml
#   mimic run pipelines/examples/testsrc.yaml --set frames=60 --set out=/tmp/x.raw
name: testsrc
description: Test pattern at 320x240, 30 fps, shown to a fakesink and recorded raw.
params:
  frames: 90              # buffers the source makes, then end-of-stream
  pattern: ball
  out:                    # relative to this file; relative to your directory when given by --set
    default: ../../out/testsrc.raw
    path: true
pipeline:
  - element: videotestsrc
    name: src
    properties: {num-buffers: "${frames}", pattern: "${pattern}"}
  - caps: video/x-raw,format=I420,width=320,height=240,framerate=30/1
  - element: tee
    name: t
  - element: queue
  - element: fakesink
    name: counter
branches:
  - from: t
    chain:
      - element: queue
      - element: filesink
        properties: {location: "${out}"}
restart: never
