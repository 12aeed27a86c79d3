#!/usr/bin/env bash
# Mutation testing (mutmut 3.x) of the control laws and the envs' step code against the fast oracle tests.
#
#   scripts/mutation.sh [baselines|joint|operational|kinematic|envs|all|interaction|visual|vision|sensors|sensor_timing|
#                        insertion|peg_env|visual_env]
#                       [--max-children N] [MUTANT-GLOB...]
#
# Each target names the files mutated and the fast test files run per mutant (never the slow closed-loop
# bars): mutmut runs, for each mutant, only the selected tests that call the mutated function. The run
# happens in a scratch copy, runs/mutation/<target>/ (baselines/, robot_envs/, tests/, pyproject.toml and a
# generated setup.cfg holding the [mutmut] section), so the repository needs no mutmut config and the
# worktree is never touched. Results: runs/mutation/<target>/summary.txt (score and every surviving mutant
# with its diff); `cd runs/mutation/<target> && mutmut show <name>` for one mutant.
# Needs mutmut >= 3.10 in the venv (pip install mutmut); VENV=/path/to/venv overrides ./.venv.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${VENV:-$root/.venv}"
target="${1:-baselines}"
shift || true

names=""  # mutant-name globs (default: every mutant of the mutated files)
case "$target" in
  joint)       mutate="baselines/joint.py";       tests="tests/test_laws_joint.py tests/test_laws_cartesian.py tests/test_laws_gains.py" ;;
  operational) mutate="baselines/operational.py"; tests="tests/test_laws_joint.py tests/test_laws_cartesian.py tests/test_laws_gains.py" ;;
  kinematic)   mutate="baselines/kinematic.py";   tests="tests/test_laws_joint.py tests/test_laws_cartesian.py tests/test_laws_gains.py tests/test_kinematics.py" ;;
  baselines)   mutate="baselines/joint.py baselines/operational.py baselines/kinematic.py"
               tests="tests/test_laws_joint.py tests/test_laws_cartesian.py tests/test_laws_gains.py tests/test_kinematics.py" ;;
  # The envs' step code only (not the path placement and obstacle rule of reset, which the slow bars cover):
  # the step, observation, noise, action, torque-log and divergence helpers, and the reference samplers.
  envs)        mutate="robot_envs/envs/base.py robot_envs/envs/joint_tracking.py robot_envs/envs/cartesian_tracking.py robot_envs/tasks/trajectories.py"
               tests="tests/test_env_contracts.py tests/test_env_references.py"
               names="robot_envs.envs.base.* robot_envs.envs.joint_tracking.*step* robot_envs.envs.joint_tracking.*_observation*
                      robot_envs.envs.cartesian_tracking.*step* robot_envs.envs.cartesian_tracking.*_observe*
                      robot_envs.tasks.trajectories.*sample* robot_envs.tasks.trajectories.*make_trajectory*" ;;
  all)         mutate="baselines/joint.py baselines/operational.py baselines/kinematic.py robot_envs/envs/base.py robot_envs/envs/joint_tracking.py robot_envs/envs/cartesian_tracking.py robot_envs/tasks/trajectories.py"
               tests="tests/test_laws_joint.py tests/test_laws_cartesian.py tests/test_laws_gains.py tests/test_kinematics.py tests/test_env_contracts.py tests/test_env_references.py" ;;
  # The contact and vision code (issue 24), each against the fast oracle tests that cover it:
  interaction) mutate="baselines/interaction.py"; tests="tests/test_interaction_laws.py" ;;
  visual)      mutate="baselines/visual.py";      tests="tests/test_visual_laws.py" ;;
  vision)      mutate="robot_envs/vision/camera.py robot_envs/vision/projection.py robot_envs/vision/interaction.py robot_envs/vision/pose.py robot_envs/vision/detection.py"
               tests="tests/test_vision.py tests/test_visual_laws.py" ;;
  sensors)     mutate="robot_envs/sim/sensors.py"; tests="tests/test_peg_sensor.py tests/test_hot_path.py" ;;
  sensor_timing) mutate="robot_envs/sim/sensor_timing.py"; tests="tests/test_sensor_timing.py" ;;
  insertion)   mutate="robot_envs/tasks/insertion.py"; tests="tests/test_peg_strategy.py tests/test_peg_env.py tests/test_insertion_strategy.py" ;;
  # The two envs' step code (not reset's placement): PegInHole's plan, step, reward, end, observation and info;
  # VisualServo's step, reward, observation, info, command, gate, arm motion, measurement and success hold.
  peg_env)     mutate="robot_envs/envs/peg_in_hole.py robot_envs/envs/peg_observation.py"
               tests="tests/test_peg_env.py tests/test_peg_sensor.py tests/test_peg_tiers.py tests/test_peg_step.py"
               names="robot_envs.envs.peg_in_hole.*_plan__* robot_envs.envs.peg_in_hole.*ǁstep__* robot_envs.envs.peg_in_hole.*_reward__*
                      robot_envs.envs.peg_in_hole.*_ended__* robot_envs.envs.peg_observation.*_observe__* robot_envs.envs.peg_observation.*_goal__*
                      robot_envs.envs.peg_observation.*_episode_info__* robot_envs.envs.peg_observation.*_yaw_frame__*" ;;
  visual_env)  mutate="robot_envs/envs/visual_servo/env.py robot_envs/envs/visual_servo/observation.py robot_envs/envs/visual_servo/motion.py robot_envs/envs/visual_servo/measurement.py robot_envs/envs/visual_servo/tracking.py"
               tests="tests/test_visual_env.py tests/test_visual_tiers.py tests/test_visual_step.py"
               names="robot_envs.envs.visual_servo.env.*ǁstep__* robot_envs.envs.visual_servo.env.*_reward__* robot_envs.envs.visual_servo.env.*_observe__*
                      robot_envs.envs.visual_servo.env.*_info__* robot_envs.envs.visual_servo.motion.* robot_envs.envs.visual_servo.measurement.*
                      robot_envs.envs.visual_servo.tracking.*_update_hold__* robot_envs.envs.visual_servo.tracking.*_advance_target__* robot_envs.envs.visual_servo.tracking.*_target_at__*" ;;
  *) echo "unknown target '$target'; choose one of: joint, operational, kinematic, baselines, envs, all, interaction, visual, vision, sensors, sensor_timing, insertion, peg_env, visual_env" >&2; exit 2 ;;
esac

"$venv/bin/python" -c "import mutmut" 2>/dev/null || { echo "mutmut is not installed in $venv: $venv/bin/pip install mutmut" >&2; exit 2; }

work="$root/runs/mutation/$target"
mkdir -p "$work"
# A fresh copy of the code and tests; mutmut's cache (mutants/) survives between runs of the same target.
rm -rf "$work/baselines" "$work/robot_envs" "$work/tests"
cp -r "$root/baselines" "$root/robot_envs" "$root/tests" "$root/pyproject.toml" "$work/"
find "$work" -name __pycache__ -prune -exec rm -rf {} +
{
  echo "[mutmut]"
  echo "source_paths ="
  echo "    baselines/"
  echo "    robot_envs/"
  echo "only_mutate ="
  for f in $mutate; do echo "    $f"; done
  echo "pytest_add_cli_args_test_selection ="
  for t in $tests; do echo "    $t"; done
  echo "    -m"
  echo "    not slow"
  echo "pytest_add_cli_args ="
  echo "    -p"
  echo "    no:cacheprovider"
  echo "    -q"
} > "$work/setup.cfg"

cd "$work"
start=$(date +%s)
# PYTHONPATH empty: mutmut puts its mutated copy first on sys.path; nothing else may shadow it.
# shellcheck disable=SC2086  # $names: a list of globs, quoted against the shell's own expansion by set -f
set -f
PYTHONPATH= "$venv/bin/mutmut" run $names "$@" || true
set +f
elapsed=$(( $(date +%s) - start ))
PYTHONPATH= "$venv/bin/mutmut" results --all true > results.txt 2>&1 || true
{
  echo "target: $target; mutated: $mutate; tests per mutant: $tests (-m 'not slow'); wall time ${elapsed} s"
  "$venv/bin/python" - <<'PY'
import collections, re
counts = collections.Counter()
for line in open("results.txt"):
    m = re.match(r"\s*(\S+): (.+)$", line)
    if m and "__mutmut_" in m.group(1):
        counts[m.group(2).strip()] += 1
# "not checked": mutants outside the target's name globs (the envs target's reset code); not part of the score.
total = sum(v for k, v in counts.items() if k != "not checked")
killed = counts.get("killed", 0)
print(", ".join(f"{k}: {v}" for k, v in sorted(counts.items())))
if total:
    print(f"score (killed / checked): {killed}/{total} = {100.0 * killed / total:.1f} %")
PY
  echo
  echo "surviving mutants:"
  grep -E ": survived$" results.txt | sed -E 's/^\s*//; s/: survived$//' | while read -r name; do
    echo "== $name"
    PYTHONPATH= "$venv/bin/mutmut" show "$name" </dev/null 2>/dev/null | grep -E '^[-+][^-+]' || true
  done
} > summary.txt
head -3 summary.txt
echo "details: $work/summary.txt"
