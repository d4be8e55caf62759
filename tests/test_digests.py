"""Same numbers (issue 11, point 7): one seeded episode per registered id, single and 2-UAV,
with fixed actions and with the random baseline, is bit-identical to the digests taken
before the refactor (``scripts/digests.py record``). The shipped policies' evaluations and
the quick experiments are checked by ``scripts/digests.py check`` (minutes, not a unit test).

Digests are of float bit patterns: they hold on the platform they were taken on (CPU kind,
BLAS build, numpy). On another, the test says so and skips rather than fail on the last bit.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _digests_module():
    spec = importlib.util.spec_from_file_location("ipp_gym_digests", ROOT / "scripts" / "digests.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_episode_digests_are_unchanged():
    mod = _digests_module()
    data = json.loads((ROOT / "tests" / "data" / "digests.json").read_text())
    want = mod.platform_entry(data)
    if want is None:
        known = [data["platform"]] + [e["platform"] for e in data.get("other_platforms", [])]
        pytest.skip(f"digests were taken on {known}, this is {mod.platform_key()}")
    got = mod.compute(["episodes"])["episodes"]
    assert set(got) == set(want["episodes"]) and len(got) == 32   # 8 thesis ids (-v0 pinned, -v1) x single/2-UAV x fixed/random
    differ = sorted(k for k in got if got[k] != want["episodes"][k])
    assert not differ, f"these episodes changed: {differ}"


def test_digests_are_found_by_platform():
    mod = _digests_module()
    a, b = {"machine": "x86_64", "blas": ["openblas:A"]}, {"machine": "x86_64", "blas": ["openblas:B"]}
    data = {"platform": a, "episodes": {"e": "1"}, "other_platforms": [{"platform": b, "episodes": {"e": "2"}}]}
    assert mod.platform_entry(data, a)["episodes"] == {"e": "1"}
    assert mod.platform_entry(data, b)["episodes"] == {"e": "2"}
    assert mod.platform_entry(data, {"machine": "arm64", "blas": []}) is None


def test_digest_is_sensitive_to_the_last_bit():
    mod = _digests_module()
    import numpy as np

    a = np.array([0.1, 0.2])
    b = a.copy()
    b[1] = np.nextafter(b[1], 1.0)
    assert mod.digest([a, 1.0]) != mod.digest([b, 1.0])
    assert mod.digest({"x": 1.0, "y": 2}) == mod.digest({"y": 2, "x": 1.0})
    assert mod.digest([True]) != mod.digest([1])
