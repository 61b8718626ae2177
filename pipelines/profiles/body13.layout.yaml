# A 13-marker body suit (the capture benchmark's, docs/benchmarks.md): head, neck (between the
# shoulders), shoulders, elbows, wrists, the middle of the hips, knees, ankles, with its 12 bones.
# For `mimic markers suggest CLIP --layout pipelines/profiles/body13.layout.yaml` (docs/formats.md,
# "Layout files").
#
# The rest pose: a person standing upright facing the camera, arms hanging, in units of the
# standing height from between the feet, x to the image's right (the person's left), y down; the
# heights of the joints are the usual anthropometric fractions of the standing height (D. A.
# Winter, "Biomechanics and Motor Control of Human Movement", segment lengths after Drillis and
# Contini): shoulder 0.818, elbow 0.630, wrist 0.485, hip 0.530, knee 0.285, ankle 0.039.
dims: 2
markers: [head, neck, l_shoulder, r_shoulder, l_elbow, r_elbow, l_wrist, r_wrist, hip, l_knee, r_knee, l_ankle, r_ankle]
bones: [[head, neck], [neck, l_shoulder], [neck, r_shoulder], [l_shoulder, l_elbow], [l_elbow, l_wrist], [r_shoulder, r_elbow], [r_elbow, r_wrist], [neck, hip], [hip, l_knee], [hip, r_knee], [l_knee, l_ankle], [r_knee, r_ankle]]
rest:
  head: [0, -0.93]
  neck: [0, -0.82]
  l_shoulder: [0.13, -0.81]
  r_shoulder: [-0.13, -0.81]
  l_elbow: [0.15, -0.63]
  r_elbow: [-0.15, -0.63]
  l_wrist: [0.16, -0.485]
  r_wrist: [-0.16, -0.485]
  hip: [0, -0.53]
  l_knee: [0.06, -0.285]
  r_knee: [-0.06, -0.285]
  l_ankle: [0.06, -0.039]
  r_ankle: [-0.06, -0.039]
