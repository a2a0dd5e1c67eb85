# A fixed-base robot from a URDF next to this file, in weighted mode.
scenario: {name: arm, duration: 2.0}
robot:
  urdf: arm.urdf
  base: fixed
  initial_posture: {elbow: 0.5}
controller: {mode: weighted}
tasks:
  tip:
    kind: frame
    frame: tip
    position: {target: [0.2, 0.0, 0.4], duration: 1.0}
    position_axes: xz
  rest: {kind: posture, weight: 0.01}
