# An 18-servo hobby humanoid on a Pololu Mini Maestro 18, driven from the built-in humanoid's 11
# markers. Maestro units are quarter-microseconds: 6000 = 1500 us = servo centre, and a typical
# hobby servo turns 90 degrees per 1000 us, i.e. 4000/90 = 44.44 units per degree.
# Channels: 0 head, 1-3 right arm, 4-6 left arm, 7 waist, 8-12 right leg, 13-17 left leg; the
# channels this profile does not drive (wrists, hip yaw, ankle roll) keep the Maestro's own
# startup setting. Check each direction with `device=log` before the first run.
robot: humanoid18
controller: maestro
channels: 18
units: {min: 3968, max: 8000}   # 992..2000 us, the usual safe pulse range
safety:
  max_step_interval: 0.05
  jump_threshold: 60
  jump_confirm: 3
  home_velocity: 30
joints:
  - name: head
    channel: 0
    bone: {from: neck, to: head, reference: up}
    calibration: {scale: 44.444, offset: 6000, direction: 1}
    limits: {min: -35, max: 35, velocity: 90, acceleration: 400}
    home: 0
  - name: r_shoulder
    channel: 1
    bone: {from: neck, to: r_elbow, reference: down}
    calibration: {scale: 44.444, offset: 6000, direction: 1}
    limits: {min: -40, max: 40, velocity: 120, acceleration: 600}
    home: 0
  - name: r_elbow
    channel: 2
    angle: {at: r_elbow, from: neck, to: r_hand}
    zero: 180
    calibration: {scale: 44.444, offset: 6000, direction: -1}
    limits: {min: -40, max: 0, velocity: 150, acceleration: 700}
    home: 0
  - name: l_shoulder
    channel: 4
    bone: {from: neck, to: l_elbow, reference: down}
    calibration: {scale: 44.444, offset: 6000, direction: -1}
    limits: {min: -40, max: 40, velocity: 120, acceleration: 600}
    home: 0
  - name: l_elbow
    channel: 5
    angle: {at: l_elbow, from: neck, to: l_hand}
    zero: 180
    calibration: {scale: 44.444, offset: 6000, direction: 1}
    limits: {min: -40, max: 0, velocity: 150, acceleration: 700}
    home: 0
  - name: waist
    channel: 7
    bone: {from: waist, to: neck, reference: up}
    calibration: {scale: 44.444, offset: 6000, direction: 1}
    limits: {min: -20, max: 20, velocity: 45, acceleration: 200}
    home: 0
  - name: r_hip
    channel: 9
    bone: {from: waist, to: r_knee, reference: down}
    calibration: {scale: 44.444, offset: 6000, direction: 1}
    limits: {min: -30, max: 30, velocity: 60, acceleration: 300}
    home: 0
  - name: r_knee
    channel: 10
    angle: {at: r_knee, from: waist, to: r_foot}
    zero: 180
    calibration: {scale: 44.444, offset: 6000, direction: 1}
    limits: {min: -40, max: 0, velocity: 60, acceleration: 300}
    home: 0
  - name: r_ankle
    channel: 11
    bone: {from: r_knee, to: r_foot, reference: down}
    calibration: {scale: 44.444, offset: 6000, direction: -1}
    limits: {min: -25, max: 25, velocity: 60, acceleration: 300}
    home: 0
  - name: l_hip
    channel: 14
    bone: {from: waist, to: l_knee, reference: down}
    calibration: {scale: 44.444, offset: 6000, direction: -1}
    limits: {min: -30, max: 30, velocity: 60, acceleration: 300}
    home: 0
  - name: l_knee
    channel: 15
    angle: {at: l_knee, from: waist, to: l_foot}
    zero: 180
    calibration: {scale: 44.444, offset: 6000, direction: -1}
    limits: {min: -40, max: 0, velocity: 60, acceleration: 300}
    home: 0
  - name: l_ankle
    channel: 16
    bone: {from: l_knee, to: l_foot, reference: down}
    calibration: {scale: 44.444, offset: 6000, direction: 1}
    limits: {min: -25, max: 25, velocity: 60, acceleration: 300}
    home: 0
