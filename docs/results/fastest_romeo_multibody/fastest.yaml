schema_version: 1
robot:
  description: package://example-robot-data/robots/romeo_description/urdf/romeo_small.urdf
  feet:
    left: l_sole
    right: r_sole
  posture: {}
  stance_reach_fraction: 0.94
  mass:
    trunk: 21.17377
    thigh: 5.49482
    shank_foot: 4.18298
  com_height: 0.8094236455252541
  sole:
    length: 0.25
    width: 0.15
    polygon:
    - - -0.0734947994351387
      - 0.04067840054631233
    - - -0.0734947994351387
      - -0.03589620068669319
    - - -0.06725089997053146
      - -0.03767889738082886
    - - -0.05498209968209267
      - -0.03934419900178909
    - - 0.08489979803562164
      - -0.04877719655632973
    - - 0.11715430021286011
      - -0.030723299831151962
    - - 0.11715430021286011
      - 0.02606549859046936
    - - 0.11690279841423035
      - 0.049359194934368134
    - - 0.08489979803562164
      - 0.061804600059986115
    - - 0.06478549540042877
      - 0.06003729626536369
    - - 0.03887289762496948
      - 0.05678119882941246
    - - -0.05498209968209267
      - 0.04457949846982956
    - - -0.06725089997053146
      - 0.04268750175833702
  mass_distribution: lumped
  geometry:
    thigh_length: 0.32000000000000006
    shank_length: 0.29000000000000004
    ankle_height: 0.06747979670763016
    hip_width: 0.192
    hip_height: 0.6408797967076181
  segments:
    thigh_com_fraction: 0.1
    shank_com_fraction: 0.9
    foot_mass_fraction: 0.3
    foot_com:
    - 0.0
    - 0.0
    - 0.0
    trunk_com:
    - -0.005393446629912012
    - 0.0
    - 0.2717302847284213
    trunk_inertia:
    - 0.4411202083333334
    - 0.3925969854166667
    - 0.2690833270833333
    thigh_inertia:
    - 0.05183446866666669
    - 0.05183446866666669
    - 0.009890676
    shank_inertia:
    - 0.02235105646666667
    - 0.02235105646666667
    - 0.0036601075
    foot_inertia:
    - 0.0026143625
    - 0.0067973425
    - 0.008888832499999999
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
  step_length: 0.13996112284604573
  step_width: 0.192
  steps: 6
  cycle: 0.49158120632484376
  double_support_ratio: 0.050004365522062146
  step_height: 0.02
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
  kp: 5000.0
  kv: 62.5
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
  step_length_min: 0.08
  step_length_max: 0.25
  double_support_min: 0.05
  double_support_max: 0.3
  step_height_min: 0.02
  step_height_max: 0.04
  zmp_margin: 0.02
  knee_margin_rad: 0.15
  max_evaluations: 60
