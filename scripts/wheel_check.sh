#!/usr/bin/env bash
# The installed-library check (issue 11): build the wheel, install it non-editable into a
# fresh venv, and use it from a directory that holds its own agents/, experiments/,
# baselines/ and configs/ folders (which must not shadow anything):
#   - the wheel provides ipp_gym and nothing else at top level;
#   - ipp-gym validate on a scenario name; gymnasium.make of every registered id;
#   - an evaluation of each shipped policy (PPO; the team PPO with 2 UAVs);
#   - the main job, ipp-gym run (fig6_11 --quick);
#   - a third-party planner package (docs/examples/varfrontier) installed beside it and
#     benchmarked by its bare entry-point name; its source changed and reinstalled, the
#     same run again must re-run exactly its trials (issue 14);
#   - the quick leaderboard with that package's row (ipp-gym run leaderboard --quick --agent);
#   - the quick moving_people and unknown_obstacles experiments (issue 30);
#   - ipp-gym run from inside the source checkout still runs the installed wheel;
#   - import-linter's contracts (.importlinter) on the installed package.
# Usage: bash scripts/wheel_check.sh [WORKDIR]   (default: a new temporary folder, removed if the check passes)
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
PY=${PYTHON:-python3}
if [ -n "${1:-}" ]; then
  work=$1
else  # a temporary folder (~1.6 GB: the venv with torch): removed when the check passes, kept when it fails
  work=$(mktemp -d -t ipp-gym-wheel.XXXXXX)
  trap 'rc=$?; if [ "$rc" -eq 0 ]; then rm -rf "$work"; else echo "wheel check failed: its folder is kept, $work" >&2; fi' EXIT
fi
mkdir -p "$work"
echo "wheel check in $work"

rm -rf "$work/dist" "$work/venv" "$work/user"
"$PY" -m pip wheel -q --no-deps --no-build-isolation -w "$work/dist" "$repo" 2>/dev/null \
  || "$PY" -m pip wheel -q --no-deps -w "$work/dist" "$repo"
rm -rf "$repo/build"
wheel=$(ls "$work"/dist/ipp_gym-*.whl)
echo "built $(basename "$wheel")"

"$PY" -m venv "$work/venv"
V="$work/venv/bin"
"$V/python" -m pip install -q --upgrade pip
"$V/python" -m pip install -q torch==2.13.0   # the CPU build on this machine's disk, before the rl extra
"$V/python" -m pip install -q "${wheel}[rl,multi]" import-linter

# A researcher's folder whose own packages would shadow generic top-level names.
user="$work/user"
mkdir -p "$user"/{agents,experiments,baselines,configs/scenarios}
for d in agents experiments baselines; do
  echo "raise ImportError('the user folder $d/ shadowed the installed ipp-gym')" > "$user/$d/__init__.py"
done
printf 'kind: scenario\nname: people_one_side\nthis: is not the shipped scenario\n' > "$user/configs/scenarios/people_one_side.yaml"
cd "$user"
export MPLBACKEND=Agg

"$V/python" - "$wheel" <<'EOF'
import sys, zipfile
names = zipfile.ZipFile(sys.argv[1]).namelist()
top = sorted({n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")})
assert top == ["ipp_gym"], f"the wheel installs {top} at top level, not only ipp_gym"
for must in ("ipp_gym/configs/scenarios/people_one_side.yaml", "ipp_gym/configs/experiments/fig6_11.yaml",
             "ipp_gym/configs/agents/ppo.yaml", "ipp_gym/models/ppo_people_one_side.zip",
             "ipp_gym/models/ppo_team_people_one_side.zip", "ipp_gym/agents/ipp.py",
             "ipp_gym/baselines/coverage.py", "ipp_gym/experiments/harness.py"):
    assert must in names, f"{must} is not in the wheel"
print(f"wheel: top level {top}, {len(names)} files, configs and models included")
EOF

"$V/ipp-gym" validate people_one_side fig6_11 ppo

"$V/python" - <<'EOF'
import gymnasium as gym
import ipp_gym
import ipp_gym.agents, ipp_gym.baselines, ipp_gym.experiments
assert "site-packages" in ipp_gym.agents.__file__, ipp_gym.agents.__file__
for env_id in ipp_gym.ENV_IDS:
    env = gym.make(env_id)
    obs, info = env.reset(seed=0)
    obs, r, term, trunc, info = env.step(env.action_space.sample())
    print(f"{env_id}: ok (rse {info['rse']:.3f})")
from ipp_gym import multi_search_v0
env = multi_search_v0.parallel_env(n_uavs=2)
obs, infos = env.reset(seed=0)
print(f"multi_search_v0: ok ({len(obs)} UAVs)")
EOF

"$V/python" - <<'EOF'
from ipp_gym.agents.config import agent_from_config, load_agent_config
from ipp_gym.agents.rollout import run_episode
from ipp_gym.agents.team import TeamAgent, run_team_episode
from ipp_gym.envs import SearchEnv
from ipp_gym.envs.multi import MultiSearchEnv

res = run_episode(SearchEnv("people_one_side_v1"), agent_from_config(load_agent_config("ppo")), seed=0)
print(f"shipped ppo, people_one_side_v1 seed 0: final RSE {res['curve'][-1]['rse']:.3f} in {res['steps']} decisions")
cfg = load_agent_config("ppo_team")
res = run_team_episode(MultiSearchEnv("people_one_side_v1", n_uavs=2), TeamAgent(cfg.type, 2, **cfg.params), seed=0)
print(f"shipped ppo_team x2, people_one_side_v1 seed 0: final RSE {res['curve'][-1]['rse']:.3f} in {res['steps']} decisions")
EOF

"$V/ipp-gym" run --workers 2 --results "$user/results" --no-progress
test -f "$user/results/fig6_11_quick/report/report.md"

# A researcher's own planner package, installed from a copy, run by its bare name.
cp -r "$repo/docs/examples/varfrontier" "$work/varfrontier"
install_vf() {
  "$V/python" -m pip install -q --no-deps --no-build-isolation --force-reinstall "$work/varfrontier" 2>/dev/null \
    || "$V/python" -m pip install -q --no-deps --force-reinstall "$work/varfrontier"
}
install_vf
mkdir -p "$work/vf_run"
cp "$work/varfrontier/experiment.yaml" "$work/vf_run/"
cd "$work/vf_run"
"$V/ipp-gym" run experiment.yaml --workers 2 --no-progress > first.log 2>&1 || { cat first.log; exit 1; }
grep -q "6 trial(s) run, 0 skipped" first.log || { cat first.log; echo "own planner: the first run did not run 6 trials" >&2; exit 1; }
"$V/python" - <<'EOF'
import json
side = json.load(open("results/varfrontier_vs_baselines/people_one_side_og/varfrontier/seed_0000.json"))
planner = side["code"]["planner"]
assert planner["distribution"] == "varfrontier" and planner["version"] == "0.1.0", planner
assert planner["class"] == "varfrontier.planner:VarFrontier", planner
print(f"own planner: sidecar records {planner['distribution']} {planner['version']} ({planner['source_sha256'][:12]})")
EOF
"$V/ipp-gym" run experiment.yaml --workers 2 --no-progress > same.log 2>&1 || { cat same.log; exit 1; }
grep -q "0 trial(s) run, 6 skipped" same.log || { cat same.log; echo "own planner: an unchanged re-run ran trials" >&2; exit 1; }
echo "        # (changed by the wheel check: a new version of the planner's source)" >> "$work/varfrontier/varfrontier/planner.py"
install_vf
"$V/ipp-gym" run experiment.yaml --workers 2 --no-progress > changed.log 2>&1 || { cat changed.log; exit 1; }
if ! { grep -q "4 trial(s) re-run: planner source changed (varfrontier)" changed.log \
       && grep -q "4 trial(s) run, 2 skipped" changed.log && grep -q "4 of them re-run: planner source changed (varfrontier) (4)" changed.log; }; then
  cat changed.log; echo "own planner: changing its source did not re-run exactly its 4 trials" >&2; exit 1
fi
echo "own planner: installed, run by its bare name, re-run after its source changed"

# The leaderboard's quick board with the worked package's row (issue 28): every shipped
# planner and policy plus varfrontier by its bare entry-point name, one seed, short budgets.
"$V/ipp-gym" run leaderboard --quick --agent varfrontier --results "$work/board" --workers 2 --no-progress \
  > "$work/board.log" 2>&1 || { cat "$work/board.log"; echo "the quick leaderboard failed" >&2; exit 1; }
grep -q "^| varfrontier |" "$work/board/leaderboard_quick/leaderboard.md" \
  || { cat "$work/board.log"; echo "the quick leaderboard has no varfrontier row" >&2; exit 1; }
echo "leaderboard --quick: every planner and policy, and varfrontier's row"

# quick_rows NAME ROW...: run experiment NAME --quick from the installed wheel and check that
# its report has each "scenario | agent" ROW
quick_rows() {
  local name=$1; shift
  "$V/ipp-gym" run "$name" --quick --results "$work/$name" --workers 2 --no-progress \
    > "$work/$name.log" 2>&1 || { cat "$work/$name.log"; echo "$name --quick failed" >&2; exit 1; }
  for row in "$@"; do
    grep -q "^| $row |" "$work/$name/${name}_quick/report/report.md" \
      || { cat "$work/$name.log"; echo "$name --quick has no row '$row'" >&2; exit 1; }
  done
}

# People who move (issue 30): the quick moving_people experiment, every planner at both speeds
# and on the static map, from the installed wheel.
quick_rows moving_people "walk_0.5 | lookahead" "walk_1.4 | ipp" "walk_0.5_static_map | coverage_repeated"
echo "moving_people --quick: five planners, two walking speeds and the static map"

# Obstacles found in flight (issue 30): the quick unknown_obstacles experiment, every planner
# in the random tall worlds known and unknown, every leg audited against the true world.
quick_rows unknown_obstacles "tall_5_unknown | ipp" "tall_15_unknown | coverage_10m" "tall_15_unknown | ppo_search_shielded"
grep -q "^\*\*0 contacts and 0 band exits\*\*" "$work/unknown_obstacles/unknown_obstacles_quick/report/report.md" \
  || { cat "$work/unknown_obstacles.log"; echo "unknown_obstacles --quick: a flight touched" >&2; exit 1; }
echo "unknown_obstacles --quick: six planners, known and unknown worlds, 0 contacts"

# From inside a source checkout (whose ipp_gym/ folder lacks the mapped subpackages) the
# installed wheel must still be the ipp-gym that runs, in the spawned workers too.
printf 'kind: experiment\nname: from_checkout\nscenarios: [people_one_side_og]\nagents: [random]\nseeds: [0]\nbudget_s: 8\n' \
  > "$work/from_checkout.yaml"
cd "$repo"
"$V/ipp-gym" run "$work/from_checkout.yaml" --results "$work/from_checkout" --workers 1 --no-progress --no-report \
  > "$work/from_checkout.log" 2>&1 || { cat "$work/from_checkout.log"; echo "ipp-gym run from a source checkout failed" >&2; exit 1; }
grep -q "1 trial(s) run, 0 skipped (already complete), 0 failed" "$work/from_checkout.log" \
  || { cat "$work/from_checkout.log"; echo "ipp-gym run from a source checkout did not run its trial" >&2; exit 1; }
echo "run from a source checkout: the installed wheel runs"
cd "$user"

"$V/lint-imports" "$repo/.importlinter"
echo "wheel check: ok"
