"""A tiny training run SIGKILLed at random points, resumed each time: every resume continues from a
complete checkpoint with its replay buffer, and the finished run's records are consistent."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from at_suite.agents.checkpoints import complete_units

ROOT = Path(__file__).resolve().parents[2]
TOTAL, EVERY, HORIZON, KILLS = 200, 40, 20, 3


def _config(path: Path) -> Path:
    data = {**yaml.safe_load((ROOT / "configs" / "tiny.yaml").read_text()), "total_steps": TOTAL,
            "checkpoint_every_steps": EVERY, "eval": {"every_steps": 100, "episodes": 1, "seed": 10_000}}
    data["env_kwargs"] = {**data["env_kwargs"], "horizon": HORIZON}
    data["hyperparameters"] = {**data["hyperparameters"], "learning_starts": 30}
    path.write_text(json.dumps(data))
    return path


def _newest(out: Path):
    """The newest complete unit (verified), or None."""
    units = [u for _, u in complete_units(out)] if out.is_dir() else []
    if units:
        units[0].verify()
    return units[0] if units else None


def _stamp(path: Path) -> int | None:
    try:
        return path.stat().st_mtime_ns
    except FileNotFoundError:
        return None


def _run_json(out: Path) -> dict:
    return json.loads((out / "run.json").read_text()) if (out / "run.json").is_file() else {}


@pytest.mark.slow
def test_sigkill_loop_resumes_from_complete_checkpoints(tmp_path):
    rng = np.random.default_rng(7)
    out = tmp_path / "run"
    config = _config(tmp_path / "kill.json")
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    base = [sys.executable, "-m", "at_suite.cli", "train", "--quiet"]
    resumes_seen = 0
    for attempt in range(KILLS + 1):
        if _run_json(out).get("finished"):  # a fast machine finished before a kill
            break
        newest = _newest(out)
        if newest is None:  # killed before its first checkpoint (or the first start): begin afresh
            args = ["--config", str(config), "--out", str(out)] + (["--restart"] if out.exists() else [])
        else:
            args = ["--resume", str(out)]
        before = _stamp(out / "run.json")
        proc = subprocess.Popen(base + args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        if attempt < KILLS:
            deadline = time.monotonic() + 60
            while _stamp(out / "run.json") in (before, None):  # until the model is built and training starts
                if proc.poll() is not None:
                    pytest.fail(proc.communicate()[1].decode())
                assert time.monotonic() < deadline
                time.sleep(0.02)
            time.sleep(rng.uniform(0.2, 3.0))
            proc.send_signal(signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=120)
        if attempt == KILLS:
            assert proc.returncode == 0, stderr.decode()
        run = _run_json(out)
        resumes = run.get("resumes", [])
        if newest is not None and len(resumes) > resumes_seen:  # this process got as far as its run.json
            assert resumes[-1]["steps"] == newest.steps and resumes[-1]["from"] == str(newest.model)
            assert run["steps_before"] == newest.steps and run["replay_buffer_loaded"] is True
            assert "warnings" not in run
        resumes_seen = len(resumes)
        after = _newest(out)
        if after is not None:
            assert after.replay_buffer is not None  # the newest unit always has its buffer
            assert run.get("steps_done", 0) <= after.steps

    run = _run_json(out)
    assert run["finished"] and run["steps_done"] == TOTAL and not run["interrupted"]
    assert not (out / ".lock").exists() and not [p for p in out.rglob(".*") if ".tmp" in p.name]
    rows = (out / "monitor" / "0.monitor.csv").read_text().splitlines()[2:]
    lengths = [int(r.split(",")[1]) for r in rows]
    assert all(0 < n <= HORIZON for n in lengths)
    assert TOTAL - (KILLS + 1) * HORIZON <= sum(lengths) <= TOTAL  # no rows from past a resumed checkpoint
    steps = [e["step"] for e in json.loads((out / "evaluations.json").read_text())]
    assert steps == sorted(set(steps)) and steps[-1] == TOTAL

    from stable_baselines3 import SAC

    model = SAC.load(out / "final_model.zip", device="cpu")
    model.load_replay_buffer(str(out / "final_model.replay_buffer.pkl"))
    assert model.num_timesteps == TOTAL
    assert model.replay_buffer.pos == TOTAL  # every resume carried the buffer of its checkpoint on
