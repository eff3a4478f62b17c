schema_version: 1
robot:
  description: null
  feet:
    left: null
    right: null
  posture: {}
  stance_reach_fraction: 0.84
  mass:
    trunk: 30.0
    thigh: 10.0
    shank_foot: 10.0
  com_height: 0.7
  sole:
    length: 0.25
    width: 0.15
    polygon: null
  mass_distribution: lumped
  geometry:
    thigh_length: 0.38
    shank_length: 0.38
    ankle_height: 0.08
    hip_width: 0.172
    hip_height: 0.72
  segments:
    thigh_com_fraction: 0.1
    shank_com_fraction: 0.9
    foot_mass_fraction: 0.3
    foot_com:
    - 0.0
    - 0.0
    - 0.0
    trunk_com:
    - -0.013662601021279466
    - 0.0
    - -0.01200000000000003
    trunk_inertia:
    - 0.625
    - 0.55625
    - 0.38125000000000003
    thigh_inertia:
    - 0.12933333333333333
    - 0.12933333333333333
    - 0.018
    shank_inertia:
    - 0.08860833333333334
    - 0.08860833333333334
    - 0.00875
    foot_inertia:
    - 0.006250000000000001
    - 0.01625
    - 0.02125
  actuators:
    torque_limit_nm:
      hip_yaw: 60.0
      hip_roll: 150.0
      hip_pitch: 500.0
      knee: 330.0
      ankle_pitch: 390.0
      ankle_roll: 50.0
    velocity_limit_rad_s:
      hip_yaw: 8.0
      hip_roll: 8.0
      hip_pitch: 8.0
      knee: 8.0
      ankle_pitch: 8.0
      ankle_roll: 8.0
    position_limit_rad:
      hip_yaw:
      - -0.5
      - 0.5
      hip_roll:
      - -0.5
      - 0.5
      hip_pitch:
      - -2.0
      - 0.8
      knee:
      - 0.0
      - 2.4
      ankle_pitch:
      - -1.2
      - 0.8
      ankle_roll:
      - -0.5
      - 0.5
  waist_yaw: false
  waist:
    joint: null
    position_limit_rad:
    - -0.5
    - 0.5
    torque_limit_nm: 100.0
    velocity_limit_rad_s: 6.0
    upper_body_fraction: 0.8
    upper_body_inertia: null
gait:
  step_length: 0.5524293293378963
  step_width: 0.172
  steps: 6
  cycle: 0.6410526315789474
  double_support_ratio: 0.05
  step_height: 0.04877877977257786
  swing_x: friction
  zmp_compensation: true
  closing_step: true
  landing_time: 0.04
  landing_clearance: 0.003
  turn_per_step: 0.0
  foot_clearance: 0.01
ground:
  mu_static: 0.75
  mu_design: 0.5
planner:
  dt: 0.001
  preview_horizon: 1.6
  q_e: 1.0
  r: 1.0e-10
  t_stand: 1.8
  t_start_shift: 0.6
  t_final_ds: 1.0
  t_end_stand: 1.0
  gravity: 9.81
  model: multibody
  mb_tol: 0.002
  mb_iterations: 12
  mpend_iterations: 30
  mpend_tol: 0.001
  friction_model: moment_only
  yaw_strategy: swing_shaping
  pelvis_offset_m: 0.0
sim:
  control: stabilized
  state: estimated
  timestep: 0.001
  kp: 40000.0
  kv: 800.0
  armature: 0.05
  joint_damping: 1.0
  pads_nx: 5
  pads_ny: 5
  fall_height: 0.45
  fall_tilt_deg: 30.0
  feedforward: inverse_dynamics
  compensate_pads: true
  latency_steps: 0
  step_adjustment: auto
  push:
    time: 0.0
    force:
    - 0.0
    - 0.0
    - 0.0
    duration: 0.0
  floor_change:
    time: null
    mu_static: null
  model_error:
    mass_scale: 1.0
  noise:
    seed: 0
    imu_rad: 0.0
    gyro_rad_s: 0.0
    force_n: 0.0
    torque_nm: 0.0
    encoder_rad: 0.0
  stabilizer:
    dcm_gain: 2.0
    zmp_margin: 0.02
    cop_admittance:
    - 0.001
    - 0.001
    foot_leak_time: 0.5
    force_admittance: 0.0002
    height_leak_time: 0.5
    com_admittance: 5.0
    com_offset_max: 0.1
    contact_force_n: 40.0
    liftoff_load_fraction: 0.5
    liftoff_wait_max: 0.15
    landing_depth_max: 0.015
    landing_speed: 0.1
    step_change_max: 0.15
    step_ankle_share: 0.5
  estimator:
    attitude_time: 0.2
    velocity_time: 0.03
    position_time: 0.01
fastest:
  step_length_min: 0.25
  step_length_max: 0.6
  double_support_min: 0.05
  double_support_max: 0.3
  step_height_min: 0.02
  step_height_max: 0.08
  zmp_margin: 0.02
  knee_margin_rad: 0.15
  max_evaluations: 60
