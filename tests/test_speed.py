"""The speed script's own arithmetic (its wall times are never asserted: the machines are noisy)."""

import numpy as np

from ipp_gym.experiments import speed
from ipp_gym.maps import GaussianProcessMap


def test_gp_update_bound_counts_the_envs_own_looks_and_leaves_the_map_class_alone():
    before = GaussianProcessMap.update
    out = speed._gp_update_bound(steps=6, seed=3)
    assert GaussianProcessMap.update is before  # the recording hook is removed
    assert 0 < out["env_gp_updates_per_step"] <= 6  # a step of a 0.15 Hz camera takes few looks
    assert 0 < out["env_gp_update_cells_mean"] <= 1600
    assert out["env_gp_update_ms"] > 0 and out["env_gp_update_syrk_ms"] > 0
    np.testing.assert_allclose(out["env_gp_update_bound_steps_per_s"],
                               1e3 / (out["env_gp_updates_per_step"] * out["env_gp_update_ms"]))


def test_a_failing_group_loses_no_other_groups_figures(monkeypatch, tmp_path, capsys):
    import json

    def good():
        return {"good_figure": 1.5}

    def bad():
        raise RuntimeError("a worker died")

    monkeypatch.setattr(speed, "BENCHMARKS", {"bad": bad, "good": good})
    out = tmp_path / "figures.json"
    rc = speed.main(["--only", "bad", "good", "--json", str(out)])
    assert rc == 1
    assert json.loads(out.read_text()) == {"good_figure": 1.5}
    err = capsys.readouterr().err
    assert "group 'bad' failed: RuntimeError: a worker died" in err
