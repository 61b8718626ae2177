# Kondo KHR-1 on its RCB-1 board, driven from the paper's 11 markers (the built-in humanoid:
# head, neck, r_elbow, r_hand, l_elbow, l_hand, waist, r_knee, r_foot, l_knee, l_foot).
# RCB-1 positions are degrees 0..180 with 90 the servo centre, so scale 1 and offset 90.
# Board ID 0 carries channels 0..11 (head and arms), board ID 1 channels 12..23 (legs).
# Joint angles: `bone` = the image-plane angle of a bone from a reference direction (clockwise
# on screen positive); `angle` = the angle at a marker between two bones (0..180), minus `zero`.
# Check each direction and offset on your own robot with `device=log` before the first run.
robot: khr1
controller: rcb1
channels: 24
units: {min: 0, max: 180}
safety:
  max_step_interval: 0.05   # s: longest time one command step may cover
  jump_threshold: 60        # degrees: larger target changes need confirming
  jump_confirm: 3           # consecutive frames
  home_velocity: 30         # degrees/s when going home
joints:
  - name: head
    channel: 0
    bone: {from: neck, to: head, reference: up}
    calibration: {scale: 1, offset: 90, direction: 1}
    limits: {min: -30, max: 30, velocity: 90, acceleration: 400}
    home: 0
  - name: r_shoulder
    channel: 1
    bone: {from: neck, to: r_elbow, reference: down}
    calibration: {scale: 1, offset: 90, direction: 1}
    limits: {min: -80, max: 80, velocity: 120, acceleration: 600}
    home: 0
  - name: r_elbow
    channel: 2
    angle: {at: r_elbow, from: neck, to: r_hand}
    zero: 180                 # a straight arm is 0
    calibration: {scale: 1, offset: 90, direction: -1}
    limits: {min: -85, max: 0, velocity: 150, acceleration: 700}
    home: 0
  - name: l_shoulder
    channel: 4
    bone: {from: neck, to: l_elbow, reference: down}
    calibration: {scale: 1, offset: 90, direction: -1}
    limits: {min: -80, max: 80, velocity: 120, acceleration: 600}
    home: 0
  - name: l_elbow
    channel: 5
    angle: {at: l_elbow, from: neck, to: l_hand}
    zero: 180
    calibration: {scale: 1, offset: 90, direction: 1}
    limits: {min: -85, max: 0, velocity: 150, acceleration: 700}
    home: 0
  - name: waist
    channel: 8
    bone: {from: waist, to: neck, reference: up}
    calibration: {scale: 1, offset: 90, direction: 1}
    limits: {min: -20, max: 20, velocity: 45, acceleration: 200}
    home: 0
  - name: r_hip
    channel: 13
    bone: {from: waist, to: r_knee, reference: down}
    calibration: {scale: 1, offset: 90, direction: 1}
    limits: {min: -30, max: 30, velocity: 60, acceleration: 300}
    home: 0
  - name: r_knee
    channel: 14
    angle: {at: r_knee, from: waist, to: r_foot}
    zero: 180                 # a straight leg is 0
    calibration: {scale: 1, offset: 90, direction: 1}
    limits: {min: -60, max: 0, velocity: 60, acceleration: 300}
    home: 0
  - name: l_hip
    channel: 19
    bone: {from: waist, to: l_knee, reference: down}
    calibration: {scale: 1, offset: 90, direction: -1}
    limits: {min: -30, max: 30, velocity: 60, acceleration: 300}
    home: 0
  - name: l_knee
    channel: 20
    angle: {at: l_knee, from: waist, to: l_foot}
    zero: 180
    calibration: {scale: 1, offset: 90, direction: -1}
    limits: {min: -60, max: 0, velocity: 60, acceleration: 300}
    home: 0
