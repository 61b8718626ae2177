# The humanoid figure's 11 markers and 10 bones (core/humanoid.hpp): markertrack's default profile.
# The bones make what is tracked draw as a stick figure (skeletonrender) and keep identities by
# the figure's geometry (markertrack).
# Generated from mimic::default_marker_profile(); tests/core/test_marker_profile.cpp checks they agree.
# mimic marker profile (docs/formats.md, "Marker profiles")
adapt: 0.05
frame-height: 480
markers:
  - name: head
    hsv: {h: [346, 14], s: [0.45, 1], v: [0.3, 1]}
    size: 6
    position: [0.5, 0.21]
  - name: neck
    hsv: {h: [116.824, 144.824], s: [0.45, 1], v: [0.3, 1]}
    size: 6
    position: [0.5, 0.306]
  - name: r_elbow
    hsv: {h: [247.882, 275.882], s: [0.45, 1], v: [0.3, 1]}
    size: 6
    position: [0.4, 0.433]
  - name: r_hand
    hsv: {h: [18.7059, 46.7059], s: [0.45, 1], v: [0.3, 1]}
    size: 6
    position: [0.39, 0.561]
  - name: l_elbow
    hsv: {h: [149.529, 177.529], s: [0.45, 1], v: [0.3, 1]}
    size: 6
    position: [0.6, 0.433]
  - name: l_hand
    hsv: {h: [280.588, 308.588], s: [0.45, 1], v: [0.3, 1]}
    size: 6
    position: [0.61, 0.561]
  - name: waist
    hsv: {h: [51.4118, 79.4118], s: [0.45, 1], v: [0.3, 1]}
    size: 6
    position: [0.5, 0.514]
  - name: r_knee
    hsv: {h: [182.471, 210.471], s: [0.45, 1], v: [0.3, 1]}
    size: 6
    position: [0.461, 0.738]
  - name: r_foot
    hsv: {h: [313.294, 341.294], s: [0.45, 1], v: [0.3, 1]}
    size: 6
    position: [0.461, 0.898]
  - name: l_knee
    hsv: {h: [84.1176, 112.118], s: [0.45, 1], v: [0.3, 1]}
    size: 6
    position: [0.539, 0.738]
  - name: l_foot
    hsv: {h: [215.176, 243.176], s: [0.45, 1], v: [0.3, 1]}
    size: 6
    position: [0.539, 0.898]
bones: [[head, neck], [neck, r_elbow], [r_elbow, r_hand], [neck, l_elbow], [l_elbow, l_hand], [neck, waist], [waist, r_knee], [r_knee, r_foot], [waist, l_knee], [l_knee, l_foot]]
