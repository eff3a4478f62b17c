# Aldebaran's Romeo from the example-robot-data wheel (yaw-roll-pitch hips).
#   antislip robot --config examples/romeo.yaml [--json]
#   antislip limits --config examples/romeo.yaml ; antislip plan --config examples/romeo.yaml --out DIR
# Romeo's ankle pitch stops at -0.52 rad: the default walking posture (knees bent to 84 % of
# the reach) already needs -0.61 rad, so Romeo stands straighter (94 %) and steps shorter.
schema_version: 1
robot:
  description: package://example-robot-data/robots/romeo_description/urdf/romeo_small.urdf
  feet: {left: l_sole, right: r_sole}
  stance_reach_fraction: 0.94
gait:
  step_length: 0.15
  step_width: 0.192      # the hip width
  step_height: 0.03
fastest:                 # Romeo's legs are short (0.61 m reach) and its ankles limited
  step_length_min: 0.08
  step_length_max: 0.25
  step_height_max: 0.04
sim:                     # servos these actuators can follow: the default 4e4 N*m/rad stays linear
  kp: 5000.0             # only within ~1 mrad under the URDF's torque limits and chatters at them
  kv: 62.5
