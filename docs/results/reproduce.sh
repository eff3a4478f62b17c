#!/usr/bin/env bash
# Regenerates every file of docs/results/ but the spreads (about an hour on 2 cores). Usage:
#   bash docs/results/reproduce.sh OUT_DIR     (then compare or copy OUT_DIR/* here)
# Run it from the repository root (it uses examples/ and benchmarks/).
set -euo pipefail
R=${1:?usage: reproduce.sh OUT_DIR}
mkdir -p "$R"
export MUJOCO_GL=${MUJOCO_GL:-egl}
# the four cases in both loops, the robustness grid, slip against friction, figures, video
antislip cases --out "$R/cases" --robustness --video --quiet
# 50-stride Case 1 walks under each fault alone, both loops
antislip faults --out "$R/faults" --quiet
# the distributed robot, three-mass and multibody plans
antislip cases --out "$R/cases_distributed_three_mass" --set robot.mass_distribution=distributed --quiet
antislip cases --out "$R/cases_lumped_multibody" --set planner.model=multibody --set gait.cycle=min --quiet
antislip cases --out "$R/cases_distributed_multibody" --set planner.model=multibody \
  --set gait.cycle=min --set robot.mass_distribution=distributed --quiet
# the planner's summaries of the four default cases (README, "Results of the planner")
mkdir -p "$R/plan"
for c in 1 2 3 4; do
  antislip plan --case "$c" --out "$R/plan/tmp_case$c" > /dev/null
  mv "$R/plan/tmp_case$c/plan.json" "$R/plan/case$c.json"
  rm -r "$R/plan/tmp_case$c"
done
# limits
antislip limits --json > "$R/limits_lumped.json"
antislip limits --json --set gait.landing_time=0 > "$R/limits_no_landing.json"
antislip limits --json --set gait.step_height=0 --set gait.landing_time=0 > "$R/limits_paper.json"
antislip limits --json --set planner.model=multibody > "$R/limits_lumped_multibody.json"
antislip limits --json --set planner.model=multibody --set robot.mass_distribution=distributed \
  > "$R/limits_distributed_multibody.json"
# the fastest slip-free gaits, simulated in both loops
for name in lumped_three_mass lumped_multibody distributed_multibody; do
  case $name in
    lumped_three_mass) sets=() ;;
    lumped_multibody) sets=(--set planner.model=multibody) ;;
    distributed_multibody) sets=(--set planner.model=multibody --set robot.mass_distribution=distributed) ;;
  esac
  antislip fastest --out "$R/fastest_$name" --quiet "${sets[@]}"
  for loop in stabilized open_loop; do
    antislip simulate --config "$R/fastest_$name/fastest.yaml" --control "$loop" \
      --out "$R/fastest_$name/sim_$loop" --quiet
    # docs/results keeps the metrics only (sim.npz is large)
    mv "$R/fastest_$name/sim_$loop/metrics.json" "$R/fastest_$name/metrics_$loop.json"
    rm -r "$R/fastest_$name/sim_$loop"
  done
done
# the four cases by servo feed-forward mode (README, "Feed-forward, by mode")
python examples/feedforward_modes.py > "$R/feedforward_modes.md"
# the inverse-dynamics torque and speed peaks behind the actuator defaults (README, Configuration)
python benchmarks/bench_actuators.py > "$R/actuators.txt"
# the stiffer ankle admittance the README weighs against the default (robustness grid, faults)
antislip cases --out "$R/cases_stiff_ankle" --robustness --control stabilized --quiet \
  --set 'sim.stabilizer.cop_admittance=[0.002,0.002]'
antislip faults --out "$R/faults_stiff_ankle" --control stabilized --quiet \
  --set 'sim.stabilizer.cop_admittance=[0.002,0.002]'
# robots from their URDF: the derived parameters
antislip robot --json > "$R/robot_table1.json"
antislip robot --json --config examples/romeo.yaml > "$R/robot_romeo.json"
antislip robot --json --config examples/g1.yaml > "$R/robot_g1.json"
for robot in romeo g1; do
  antislip limits --json --config "examples/$robot.yaml" > "$R/limits_$robot.json"
  antislip limits --json --config "examples/$robot.yaml" --set planner.model=multibody \
    > "$R/limits_${robot}_multibody.json"
  antislip fastest --config "examples/$robot.yaml" --out "$R/fastest_$robot" --quiet
  # that gait, 10 strides, stabilized (sim.npz is not kept in git)
  antislip simulate --config "$R/fastest_$robot/fastest.yaml" --set gait.steps=10 \
    --out "$R/sim_${robot}_fastest" --quiet
  # its steps at the multibody model's slip-free minimum cycle
  antislip simulate --config "$R/fastest_$robot/fastest.yaml" --set gait.steps=10 \
    --set planner.model=multibody --set gait.cycle=min --out "$R/sim_${robot}_fastest_multibody" \
    --quiet || true  # Romeo's is out of reach (a one-line error, exit 2)
  # the fastest slip-free gait by the multibody model, and that gait simulated
  antislip fastest --config "examples/$robot.yaml" --set planner.model=multibody \
    --out "$R/fastest_${robot}_multibody" --quiet
  antislip simulate --config "$R/fastest_${robot}_multibody/fastest.yaml" --set gait.steps=10 \
    --out "$R/sim_${robot}_fastest_mbgait" --quiet \
    || true  # Romeo's: its 10-stride multibody plan is refused, 1.00001 x T_fcri (README)
  # the example's steps at a 1 s cycle, planned with the multibody model
  antislip simulate --config "examples/$robot.yaml" --set gait.steps=10 --set gait.cycle=1.0 \
    --set planner.model=multibody --out "$R/sim_${robot}_slow" --quiet
done
antislip simulate --config examples/romeo.yaml --set gait.steps=10 --set planner.model=multibody \
  --out "$R/sim_romeo_multibody_min" --quiet
# Romeo's two strides at a 1 s cycle (tests/test_sim_described.py, a short stabilized walk)
antislip simulate --config examples/romeo.yaml --set gait.steps=2 --set gait.cycle=1.0 \
  --set planner.model=multibody --out "$R/sim_romeo_short" --quiet
# the four cases on Romeo: 2 strides at a 1 s cycle, 0.1 m steps (the quartic swing of Cases
# 3-4 needs the ankle pitch past its -0.52 rad stop at the example's 0.15 m)
antislip cases --config examples/romeo.yaml --set gait.steps=2 --set gait.cycle=1.0 \
  --set gait.step_length=0.1 --out "$R/cases_romeo" --quiet
# push recovery: the stabilizer alone against replanning with step adjustment, at the default
# gait (on the slip limit) and at a 0.8 s cycle (yaw reserve)
antislip pushes --out "$R/pushes" --quiet
antislip pushes --config docs/results/pushes_cycle08.yaml --out "$R/pushes_cycle08" --quiet
# ... and with pushes of 0.2 s
antislip pushes --duration 0.2 --out "$R/pushes_d02" --quiet
antislip pushes --duration 0.2 --config docs/results/pushes_cycle08.yaml \
  --out "$R/pushes_cycle08_d02" --quiet
# the coupled friction limit: the pad sole's yaw breakaway under a tangential load
antislip limit-surface --out "$R/limit_surface" --quiet
antislip limit-surface --cop 0.06,0 --out "$R/limit_surface_cop" --quiet
# the planner's coupled yaw limit (planner.friction_model): both models' minimum cycles, and
# Case 1 at its minimum cycle, stabilized, 20 and 50 strides
mkdir -p "$R/friction_model"
antislip limits --json > "$R/friction_model/limits_default.json"
antislip limits --json --set gait.zmp_compensation=false --set planner.friction_model=limit_surface \
  > "$R/friction_model/limits_uncompensated_limit_surface.json"
for fm in moment_only limit_surface; do
  for n in 20 50; do
    antislip simulate --control stabilized --set gait.steps=$n --set planner.friction_model=$fm \
      --out "$R/friction_model/sim_${fm}_$n" --quiet
    mv "$R/friction_model/sim_${fm}_$n/metrics.json" "$R/friction_model/metrics_${fm}_$n.json"
    rm -r "$R/friction_model/sim_${fm}_$n"
  done
done
# turning (gait.turn_per_step): slip against the turning rate on a 1 m radius and in place,
# stabilized, 20 strides, multibody planning; in place again with 300 N*m hip-yaw actuators
T="--set gait.turn_per_step=0.3 --set gait.step_width=0.25 --set planner.model=multibody"
antislip turning $T --set gait.step_length=0.3 --out "$R/turning/arc_1m" --quiet
antislip turning $T --set gait.step_length=0 --out "$R/turning/in_place" --quiet
antislip turning $T --set gait.step_length=0 --set robot.actuators.torque_limit_nm.hip_yaw=300 \
  --out "$R/turning/in_place_hip_yaw_300" --quiet
antislip limits --json $T --set gait.step_length=0.3 > "$R/turning/limits_arc_1m.json"
antislip limits --json $T --set gait.step_length=0 > "$R/turning/limits_in_place.json"
# the three yaw strategies on the Table 1 robot with a waist: at the default gait (stabilized,
# 20 strides; again with a 300 N*m waist servo), and each strategy's fastest gait, simulated
antislip strategies --out "$R/strategies" --quiet
antislip strategies --set robot.waist.torque_limit_nm=300 --out "$R/strategies_waist_300" --quiet
# ... on URDF robots with their own waist joint: Romeo (multibody, with a cycle scan), the G1
antislip strategies --config examples/romeo.yaml --set planner.model=multibody \
  --cycles 0.6,0.7,0.8,0.9,1.0,1.2 --out "$R/strategies_romeo" --quiet
antislip strategies --config examples/g1.yaml --no-sim --out "$R/strategies_g1" --quiet
for st in swing_shaping counter_rotation both; do
  antislip fastest --set robot.waist_yaw=true --set planner.yaw_strategy=$st \
    --out "$R/strategies/fastest_$st" --quiet
  antislip simulate --config "$R/strategies/fastest_$st/fastest.yaml" --control stabilized \
    --set gait.steps=20 --out "$R/strategies/fastest_$st/sim" --quiet
  mv "$R/strategies/fastest_$st/sim/metrics.json" "$R/strategies/fastest_$st/metrics_20.json"
  rm -r "$R/strategies/fastest_$st/sim"
done
# the paper's 1/6 leg-mass claim
antislip sweep examples/leg_mass_sweep.yaml --out "$R/leg_mass" --quiet
antislip legmass "$R/leg_mass"
# the whole-body controller against the stabilizer on the example robots
python docs/results/wbc_robots.py --out "$R/wbc_robots"
antislip faults --control wbc --out "$R/faults_wbc" --quiet
# sim.npz files are not kept in git (large): metrics.json is what the docs and tests read
find "$R" -name sim.npz -delete
# The spreads (spread.json) need a second environment: see docs/results/spread.py
