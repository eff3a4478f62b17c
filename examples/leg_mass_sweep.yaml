# The paper's leg-mass claim (Sec. 5): slip limits the speed once a leg weighs more than
# 1/6 of the robot. Total mass 70 kg kept; one leg = thigh + shank_foot (split 50/50 as in
# Table 1) = share x 70 kg; trunk = 70 - 2 legs. For each share and swing planner: the
# fastest slip-free gait (task fastest, then simulated), and a simulation at a common speed
# (cycle 0.63 s, step 0.44 m: 2.51 km/h, just slower than the friction planner's minimum with
# the landing phase at the heaviest leg, 0.622 s; task simulate).
#   antislip sweep examples/leg_mass_sweep.yaml --out leg-mass && antislip legmass leg-mass
set:
  gait.steps: 6
  gait.cycle: 0.63
zip:
  robot.mass.trunk: [56.0, 50.4, 46.6667, 42.0, 35.0, 30.002, 21.0]
  robot.mass.thigh: [3.5, 4.9, 5.8333, 7.0, 8.75, 9.9995, 12.25]
  robot.mass.shank_foot: [3.5, 4.9, 5.8333, 7.0, 8.75, 9.9995, 12.25]
grid:
  gait.swing_x: [friction, quartic]
  task: [fastest, simulate]
task: simulate
