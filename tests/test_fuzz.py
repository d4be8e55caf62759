"""Issue 27, point 7: the fuzzer over configs, actions, reset options and CLI arguments runs
200 cases in every CI run (``ipp-gym fuzz --cases 5000`` is the slow mode): 0 tracebacks, 0 hangs, 0 configs accepted and then crashed."""

from __future__ import annotations

import pytest

from ipp_gym.experiments import fuzz


def test_two_hundred_fuzz_cases_find_nothing():
    from ipp_gym.cli import main as cli_main

    rep = fuzz.run(cases=200, seed=0, cli_main=cli_main)
    assert sum(rep.cases.values()) == 200
    assert set(rep.cases) == {"config", "action", "reset", "cli"}
    # not vacuous: configs are refused and accepted (and then used), actions both too
    for outcome in ("config: refused", "config: accepted", "action: refused", "action: accepted", "reset: refused"):
        assert rep.outcomes[outcome] > 0, rep.outcomes
    assert rep.ok, rep.findings[:5]


def test_the_fuzzer_reports_what_it_is_meant_to_find(monkeypatch):
    """It can fail: a config accepted and then crashed, and a case that hangs, are findings."""
    import time

    def crash(path):
        raise RuntimeError("crash after accept")

    monkeypatch.setattr(fuzz, "_use", crash)
    rep = fuzz.run(cases=30, seed=3)
    assert any("accepted, then crashed: RuntimeError" in f["detail"] for f in rep.findings)
    monkeypatch.setattr(fuzz, "CASE_LIMIT_S", 1)
    monkeypatch.setattr(fuzz, "_use", lambda path: time.sleep(5))
    rep = fuzz.run(cases=30, seed=3)
    assert any("a hang" in f["detail"] for f in rep.findings)
