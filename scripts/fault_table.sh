#!/usr/bin/env bash
# The fault table of issue 8: every fault through the whole graph (test/graph/faults.test), N runs
# each; prints one Markdown row per fault from the tests' FAULT_RESULT lines.
#   bash scripts/fault_table.sh [runs]     (after make setup; about a minute per run)
set -o pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT" || exit 1
# shellcheck disable=SC1091
source build/env.sh
runs=${1:-1}
export HANDOVER_BAGS="$ROOT/build/bags/faults"
mkdir -p "$HANDOVER_BAGS"
bag="$HANDOVER_BAGS/grasp_N_jenga_rest15_20s.bag"
[ -f "$bag" ] || rosrun handover make_scene_bag --trajectory N --object jenga --profile rest15 --seed 1 --duration 20 -o "$bag" > /dev/null
CASES=(
  "fault:=dropout duration:=0.2" "fault:=dropout duration:=1.0" "fault:=dropout duration:=3.0"
  "fault:=burst" "fault:=reorder" "fault:=depth_nan" "fault:=depth_zero" "fault:=depth_saturated"
  "fault:=encoding" "fault:=info_size" "fault:=tf_jump" "fault:=tf_gap" "fault:=second_hand"
  "fault:=hand_leaves" "fault:=none kill:=mediapipe,object_extractor" "fault:=none kill:=bounding_box_compute,pose_planner"
  "fault:=none planner_failure_rate:=0.5" "fault:=none planner_delay:=0.3"
)
echo "| fault | runs | passed | node exits | limit violations | worst stop time [s] | states |"
echo "|---|---|---|---|---|---|---|"
for case in "${CASES[@]}"; do
  passed=0 exits=0 violations=0 worst=0 states=""
  for _ in $(seq "$runs"); do
    # shellcheck disable=SC2086
    log=$(timeout 400 rostest test/graph/faults.test $case 2>&1)
    echo "$log" | grep -q "RESULT: SUCCESS" && passed=$((passed + 1))
    line=$(grep -ah "FAULT_RESULT" ~/.ros/log/latest/faults_graph-*-stdout.log 2>/dev/null | tail -1)
    exits=$((exits + $(sed -n 's/.*exits=\([0-9]*\).*/\1/p' <<< "$line")))
    violations=$((violations + $(sed -n 's/.*violations=\([0-9]*\).*/\1/p' <<< "$line")))
    stop=$(sed -n 's/.*worst_stop=\([0-9.a-z]*\).*/\1/p' <<< "$line")
    worst=$(python3 -c "print(max(float('$worst'), float('${stop:-0}')))")
    states=$(sed -n 's/.*states=\(.*\)/\1/p' <<< "$line")
  done
  echo "| ${case//:=/=} | $runs | $passed | $exits | $violations | $worst | $states |"
done
