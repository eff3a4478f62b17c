# Unitree G1 (29 DoF) from the example-robot-data wheel (pitch-roll-yaw hips, spheres under
# each foot for its sole).
#   antislip robot --config examples/g1.yaml [--json]
#   antislip limits --config examples/g1.yaml ; antislip plan --config examples/g1.yaml --out DIR
schema_version: 1
robot:
  description: package://example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf
  feet: {left: left_ankle_roll_link, right: right_ankle_roll_link}
gait:
  step_length: 0.25
  step_width: 0.13       # about the hip width
sim:                     # servos these actuators can follow: the default 4e4 N*m/rad stays linear
  kp: 5000.0             # only within ~1 mrad under the URDF's torque limits and chatters at them
  kv: 62.5
