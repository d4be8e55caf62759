"""Issue 27, point 2: model files are data.

A PPO zip whose serialized ``policy_class`` held a pickle payload validated ``ok`` and
``ipp-gym run`` executed the payload before failing. Now no serialized entry of a checkpoint
goes through (cloud)pickle: what acting does not need is replaced, the rest is read by an
unpickler that resolves only spaces, numpy's rebuilders and the classes of policies,
buffers and torch modules; the weights load with torch's ``weights_only``; a shipped model
must hash to its record.
"""

from __future__ import annotations

import base64
import json
import pickle
import shutil
import zipfile
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from ipp_gym.agents.rl import UnsafeModelFile, load_model, safe_custom_objects  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "models" / "ppo_search_procedural.zip"


class _Payload:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):  # what an attacker's pickle does: call a function of their choice
        return (__import__("os").system, (f"touch {self.marker}",))


def _tampered(tmp_path: Path, key: str = "policy_class") -> tuple[Path, Path]:
    marker = tmp_path / "PAYLOAD_RAN"
    out = tmp_path / "evil.zip"
    with zipfile.ZipFile(SHIPPED) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "data":
                d = json.loads(data)
                d[key] = {":type:": "<class 'abc.ABCMeta'>",
                          ":serialized:": base64.b64encode(pickle.dumps(_Payload(marker))).decode()}
                data = json.dumps(d).encode()
            dst.writestr(item, data)
    return out, marker


@pytest.mark.parametrize("key", ["policy_class", "observation_space", "lr_schedule", "some_new_entry"])
def test_a_tampered_checkpoint_never_runs_its_payload(tmp_path, key):
    path, marker = _tampered(tmp_path, key)
    if key == "lr_schedule":  # not needed to act: replaced unread, and the model loads
        assert load_model("ppo", path) is not None
    else:
        with pytest.raises(UnsafeModelFile, match=rf"evil\.zip: entry '{key}' references posix\.system"):
            load_model("ppo", path)
    assert not marker.exists()


def test_the_harness_refuses_a_tampered_policy_and_nothing_runs(tmp_path):
    import os
    import subprocess
    import sys

    path, marker = _tampered(tmp_path)
    (tmp_path / "e.yaml").write_text(
        "kind: experiment\nname: evil\nscenarios: [procedural_search]\n"
        f"agents: [{{name: evil, type: ppo, params: {{checkpoint: {path}}}}}]\ntrials: 1\nbudget_s: 5\n"
        "env: {contact: stop, reward: search, budget_end: terminated, min_leg_m: 1.0}\n"
        "overrides: {flight: {control_points: 2}}\n")
    out = subprocess.run([sys.executable, "-m", "ipp_gym.cli", "run", "e.yaml", "--results", "res", "--no-progress",
                          "--workers", "1"], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                         env=dict(os.environ, MPLBACKEND="Agg"))
    assert out.returncode != 0, out.stdout + out.stderr   # refused at validation, before any trial
    assert "evil.zip: entry 'policy_class' references posix.system" in out.stdout + out.stderr
    assert not marker.exists()
    val = subprocess.run([sys.executable, "-m", "ipp_gym.cli", "validate", "e.yaml"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    assert val.returncode != 0 and "unsafe model file" in val.stdout + val.stderr, val.stdout + val.stderr
    assert "agents.0" in val.stdout + val.stderr or "agents[0]" in val.stdout + val.stderr or "checkpoint" in val.stdout + val.stderr
    assert not marker.exists()


def test_every_shipped_model_loads_as_data_and_matches_its_record(tmp_path):
    import hashlib

    for z in sorted((ROOT / "models").glob("*.zip")):
        record = json.loads(z.with_suffix(".json").read_text())
        assert record["sha256"] == hashlib.sha256(z.read_bytes()).hexdigest(), z.name
        custom = safe_custom_objects(z)
        assert "policy_class" in custom and "observation_space" in custom
        load_model("sac" if z.name.startswith("sac") else "ppo", z)


def test_a_shipped_model_whose_bytes_changed_is_refused(tmp_path, monkeypatch):
    """The shipped folder is checked against the records: a changed byte is refused, naming the file."""
    import ipp_gym.resources as resources

    fake = tmp_path / "models"
    fake.mkdir()
    shutil.copy(SHIPPED, fake / SHIPPED.name)
    shutil.copy(SHIPPED.with_suffix(".json"), fake / SHIPPED.with_suffix(".json").name)
    monkeypatch.setattr(resources, "models_root", lambda: fake)
    load_model("ppo", fake / SHIPPED.name)  # unchanged: fine
    with zipfile.ZipFile(fake / SHIPPED.name, "a") as z:
        z.writestr("extra.txt", "x")
    with pytest.raises(UnsafeModelFile, match=r"ppo_search_procedural\.zip is not the shipped file"):
        load_model("ppo", fake / SHIPPED.name)
