# reach.toml in YAML: both formats load into the same model.
scenario:
  name: reach_yaml
  duration: 3.0   # s
robot:
  model: icub
  initial_posture: {l_hip_pitch: 0.3, r_hip_pitch: 0.3, l_knee: -0.55, r_knee: -0.55,
                    l_ankle_pitch: -0.25, r_ankle_pitch: -0.25, l_elbow: 0.7, r_elbow: 0.7}
  initial_base: {rpy: [0.0, 0.0, 3.14159265]}
controller:
  mode: hierarchical
  joint_limits: {horizon: 0.05}   # s: a short horizon (sharper torque peaks, Fig. 4)
contacts:
  left_foot: {body: l_foot}
  right_foot: {body: r_foot}
tasks:
  balance: {kind: com, axes: xy, stiffness: 50.0}
  reach:
    kind: frame
    frame: l_hand
    level: 1
    stiffness: 40.0
    position: {target: [0.32, 0.05, 0.82], duration: 1.0, profile: min_jerk}
  posture: {kind: posture, level: 1, weight: 0.05}
