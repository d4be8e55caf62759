#!/usr/bin/env bash
# The installed-library check (issue 11): build the wheel, install it non-editable into a
# fresh venv, and use it from a directory that holds its own agents/, experiments/,
# baselines/ and configs/ folders (which must not shadow anything):
#   - the wheel provides ipp_gym and nothing else at top level;
#   - ipp-gym validate on a scenario name; gymnasium.make of every registered id;
#   - an evaluation of each shipped policy (PPO; the team PPO with 2 UAVs);
#   - the main job, ipp-gym run (fig6_11 --quick);
#   - import-linter's contracts (.importlinter) on the installed package.
# Usage: bash scripts/wheel_check.sh [WORKDIR]   (default: a new temporary folder)
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
PY=${PYTHON:-python3}
work=${1:-$(mktemp -d -t ipp-gym-wheel.XXXXXX)}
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

"$V/lint-imports" "$repo/.importlinter"
echo "wheel check: ok"
