"""Issue 27, point 1: a planner that kills, crashes, floods or stalls its worker fails its own
trials only; every other planner's trials end ``ok`` and the sweep completes.

Before: ``os._exit(3)`` in one planner's ``act`` beside ``random`` and ``coverage`` failed 6 of 6
trials with ``--workers 2`` (each blamed on its own agent, "worker process died"), on every
re-run. Each worker now holds one trial at a time, so a dead worker takes only its own
trial with it, and a trial past ``--trial-timeout`` is killed and recorded as timed out.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

CLI = [sys.executable, "-m", "ipp_gym.cli"]

BAD = textwrap.dedent("""\
    import ctypes, os, time
    import numpy as np
    from ipp_gym.agents.base import BaseAgent


    class Exiter(BaseAgent):
        name = "exiter"

        def act(self, observation, context):
            os._exit(3)           # stands in for an abort or an OOM kill


    class Segfault(BaseAgent):
        name = "segfault"

        def act(self, observation, context):
            ctypes.string_at(0)   # reads address 0: SIGSEGV


    class Hog(BaseAgent):
        name = "hog"

        def act(self, observation, context):
            keep = []
            while True:           # reserves without bound: MemoryError under --trial-memory-gb
                # np.empty reserves address space (what RLIMIT_AS counts) without writing it, so
                # it meets the limit in milliseconds; np.ones wrote every page first and, on a host
                # slow to fault pages in, ran into the 30-s trial timeout instead
                keep.append(np.empty(2**24))


    class Sleeper(BaseAgent):
        name = "sleeper"

        def act(self, observation, context):
            time.sleep(3600)      # never returns: killed at --trial-timeout
    """)


@pytest.mark.slow
def test_crashing_flooding_and_stalling_planners_fail_alone(tmp_path):
    (tmp_path / "bad.py").write_text(BAD)
    (tmp_path / "e.yaml").write_text(textwrap.dedent("""\
        kind: experiment
        name: adversarial
        scenarios: [people_one_side]
        agents:
          - random
          - {name: exiter, type: "bad:Exiter"}
          - coverage
          - {name: segfault, type: "bad:Segfault"}
          - {name: hog, type: "bad:Hog"}
          - {name: sleeper, type: "bad:Sleeper"}
        trials: 2
        budget_s: 10
        metrics: [rse]
        """))
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run(CLI + ["run", "e.yaml", "--results", "res", "--workers", "2", "--no-progress",
                                "--trial-timeout", "30", "--trial-memory-gb", "3"],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
    log = out.stdout + out.stderr
    assert "8 failed" in out.stdout, log
    folder = tmp_path / "res" / "adversarial" / "people_one_side"
    status = {}
    for side in folder.glob("*/seed_*.json"):
        meta = json.loads(side.read_text())
        status[(side.parent.name, side.stem)] = (meta["status"], meta.get("error") or "")
    assert len(status) == 12, status
    for agent in ("random", "coverage_10m"):
        for seed in ("seed_0000", "seed_0001"):
            assert status[(agent, seed)][0] == "ok", (agent, seed, status[(agent, seed)])
    for seed in ("seed_0000", "seed_0001"):
        assert status[("exiter", seed)] == ("error", status[("exiter", seed)][1])
        assert "worker process died (exit code 3)" in status[("exiter", seed)][1]
        assert "worker process died (killed by SIGSEGV)" in status[("segfault", seed)][1]
        # past RLIMIT_AS the trial fails with MemoryError, or its worker dies allocating (the
        # harness's documented contract, run_experiment's trial_memory_gb): a failure of its own
        hog = status[("hog", seed)]
        assert hog[0] == "error" and ("MemoryError" in hog[1] or "worker process died" in hog[1]), hog
        assert "timed out" in status[("sleeper", seed)][1] and "30 s" in status[("sleeper", seed)][1]
    # the report is written and counts them
    assert (tmp_path / "res" / "adversarial" / "report" / "report.md").is_file()


def test_trial_limits_are_checked_at_the_command_line(tmp_path):
    for flag in ("--trial-timeout", "--trial-memory-gb"):
        out = subprocess.run(CLI + ["run", "fig6_11", "--quick", flag, "0"], cwd=tmp_path, capture_output=True,
                             text=True, timeout=120)
        assert out.returncode == 2 and f"{flag} must be a positive number" in out.stderr


def test_an_experiment_states_its_trial_timeout(tmp_path):
    from ipp_gym.configio import ConfigError
    from ipp_gym.experiments.config import load_experiment

    path = Path(tmp_path) / "t.yaml"
    path.write_text("kind: experiment\nname: t\nscenarios: [people_one_side]\nagents: [random]\ntrials: 1\n"
                    "budget_s: 5\ntrial_timeout_s: 60\n")
    assert load_experiment(path).trial_timeout_s == 60
    path.write_text(path.read_text().replace("60", "-1"))
    with pytest.raises(ConfigError, match="trial_timeout_s"):
        load_experiment(path)
