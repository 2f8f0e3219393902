"""Run directories that cannot be corrupted or silently mixed: checkpoint units and their manifests,
damaged files on resume, config changes on resume, the directory lock, --restart, Monitor rows."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
import yaml

from at_suite.agents.checkpoints import complete_units, latest_checkpoint, manifest_path, read_unit
from at_suite.agents.config import ConfigError
from at_suite.agents.policies import resolve_model_path
from at_suite.agents.run_dir import RunDirLocked, config_changes, locked, truncate_monitors
from at_suite.agents.training import train
from at_suite.cli import main

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "configs" / "tiny.yaml"


def _config(**changes) -> dict:
    """tiny.yaml, 100 steps, a checkpoint every 50, no periodic evaluation, one final evaluation episode."""
    return {**yaml.safe_load(TINY.read_text()), "total_steps": 100, "checkpoint_every_steps": 50,
            "eval": {"every_steps": 0, "episodes": 1, "seed": 10_000}, **changes}


@pytest.fixture(scope="module")
def base_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "base"
    train(_config(), out, progress=False)
    return out


@pytest.fixture
def run_dir(base_run, tmp_path) -> Path:
    d = tmp_path / "run"
    shutil.copytree(base_run, d)
    return d


def _snapshot(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def _refused_resume(d: Path, capsys, *extra: str) -> str:
    """Run ``at-suite train --resume d`` expecting exit 2; the error (at most three lines), with the
    directory checked unchanged (run.json included) and no lock or temporary left."""
    before = _snapshot(d)
    capsys.readouterr()
    assert main(["train", "--resume", str(d), "--steps", "150", "--quiet", *extra]) == 2
    err = capsys.readouterr().err
    assert 1 <= len(err.strip().splitlines()) <= 3, err
    assert "Traceback" not in err
    assert _snapshot(d) == before
    return err


# ------------------------------------------------------------------------------------------ units

@pytest.mark.slow
def test_every_model_is_a_unit_with_a_manifest(base_run):
    units = complete_units(base_run)
    assert [(p.name, u.steps) for p, u in units] == [("final_model.zip", 100), ("step_100.zip", 100),
                                                     ("step_50.zip", 50)]
    for _, unit in units:
        unit.verify()
    final, newest, older = (u for _, u in units)
    assert final.replay_buffer is not None and newest.replay_buffer is not None
    assert older.replay_buffer is None and not (base_run / "checkpoints" / "step_50.replay_buffer.pkl").exists()
    assert read_unit(base_run / "best_model.zip").manifest["files"].keys() == {"best_model.zip"}
    assert json.loads((base_run / "run.json").read_text())["run_format"] == 2
    assert not (base_run / ".lock").exists()
    assert latest_checkpoint(base_run) == base_run / "checkpoints" / "step_100.zip"


@pytest.mark.slow
def test_a_checkpoint_buffer_holds_every_counted_step(base_run):
    from stable_baselines3 import SAC

    model = SAC.load(base_run / "checkpoints" / "step_100.zip", device="cpu")
    model.load_replay_buffer(str(base_run / "checkpoints" / "step_100.replay_buffer.pkl"))
    assert model.num_timesteps == model.replay_buffer.pos == 100


@pytest.mark.slow
def test_a_run_killed_after_its_last_step_is_finished_by_resume(run_dir):
    record = json.loads((run_dir / "run.json").read_text())
    record.update(finished=False, final_evaluation=None)  # killed during the final evaluation
    (run_dir / "run.json").write_text(json.dumps(record))
    train(run_dir / "config.json", run_dir, resume=run_dir, progress=False)
    run = json.loads((run_dir / "run.json").read_text())
    assert run["finished"] and run["steps_done"] == 100 and run["final_evaluation"]["episodes"] == 1
    with pytest.raises(ConfigError, match="already has 100 steps"):
        train(run_dir / "config.json", run_dir, resume=run_dir, progress=False)


@pytest.mark.slow
def test_a_run_dir_without_manifests_still_resumes(run_dir):
    for p in run_dir.rglob("*.manifest.json"):
        p.unlink()
    record = json.loads((run_dir / "run.json").read_text())
    del record["run_format"]
    (run_dir / "run.json").write_text(json.dumps(record))
    train(run_dir / "config.json", run_dir, steps=110, resume=run_dir, progress=False)
    run = json.loads((run_dir / "run.json").read_text())
    assert run["resumed_from"].endswith("final_model.zip") and run["replay_buffer_loaded"] is True
    assert run["steps_done"] == 110


@pytest.mark.slow
def test_an_incomplete_unit_is_skipped_cleaned_and_a_missing_buffer_is_loud(run_dir, capsys):
    ckpts = run_dir / "checkpoints"
    for name in ("final_model.zip", "final_model.manifest.json", "final_model.meta.json",
                 "final_model.replay_buffer.pkl", "best_model.zip", "best_model.manifest.json",
                 "best_model.meta.json"):
        (run_dir / name).unlink()
    manifest_path(ckpts / "step_100.zip").unlink()  # killed after the zip's and buffer's rename
    (ckpts / ".step_150.tmp.pkl").write_bytes(b"half")  # an orphan temporary
    assert latest_checkpoint(run_dir) == ckpts / "step_50.zip"
    assert resolve_model_path(run_dir) == ckpts / "step_50.zip"
    capsys.readouterr()
    train(run_dir / "config.json", run_dir, steps=90, resume=run_dir, progress=False)
    err = capsys.readouterr().err
    assert "warning" in err and "step_50.zip has no replay buffer" in err
    run = json.loads((run_dir / "run.json").read_text())
    assert run["resumed_from"].endswith("step_50.zip") and run["steps_before"] == 50
    assert run["replay_buffer_loaded"] is False and "no replay buffer" in run["warnings"][0]
    assert not (ckpts / ".step_150.tmp.pkl").exists() and not (ckpts / "step_100.zip").exists()
    rows = (run_dir / "monitor" / "0.monitor.csv").read_text().splitlines()[2:]
    assert sum(int(r.split(",")[1]) for r in rows) <= 90


def test_monitor_rows_past_the_checkpoint_are_dropped(tmp_path):
    monitor = tmp_path / "monitor"
    monitor.mkdir()
    rows = "".join(f"{r:.1f},50,{i}.0,False\n" for i, r in enumerate([1.0, 2.0, 3.0, 4.0]))
    (monitor / "0.monitor.csv").write_text('#{"t_start": 0.0}\nr,l,t,is_success\n' + rows + "5.0,5")
    assert truncate_monitors(tmp_path, 120) == 3  # two whole episodes fit; the third, fourth and torn row go
    assert (monitor / "0.monitor.csv").read_text().splitlines()[2:] == ["1.0,50,0.0,False", "2.0,50,1.0,False"]
    assert truncate_monitors(tmp_path, 120) == 0


# ------------------------------------------------------------------------------------------ damaged files

@pytest.mark.slow
def test_a_bit_flipped_checkpoint_names_the_file_and_the_newest_intact_one(run_dir, capsys):
    data = bytearray((run_dir / "final_model.zip").read_bytes())
    data[len(data) // 2] ^= 0x10
    (run_dir / "final_model.zip").write_bytes(bytes(data))
    err = _refused_resume(run_dir, capsys)
    assert f"{run_dir / 'final_model.zip'} is damaged (its SHA-256 differs" in err
    assert f"the newest intact checkpoint is {run_dir / 'checkpoints' / 'step_100.zip'} (100 steps)" in err
    assert f"move {run_dir / 'final_model'}.* aside" in err


@pytest.mark.slow
def test_a_truncated_replay_buffer_is_named(run_dir, capsys):
    buffer = run_dir / "final_model.replay_buffer.pkl"
    buffer.write_bytes(buffer.read_bytes()[:100])
    err = _refused_resume(run_dir, capsys)
    assert f"{buffer} is damaged (100 bytes, the manifest says" in err
    assert "step_100.zip (100 steps)" in err


@pytest.mark.slow
def test_no_intact_checkpoint_left_points_at_restart(run_dir, capsys):
    for p in [run_dir / "final_model.zip", *(run_dir / "checkpoints").glob("step_*.zip")]:
        p.write_bytes(p.read_bytes()[:-10])
    err = _refused_resume(run_dir, capsys)
    assert "is damaged" in err and "no intact checkpoint remains: pass --restart" in err


@pytest.mark.slow
@pytest.mark.parametrize("name", ["run.json", "evaluations.json", "config.json"])
def test_a_truncated_record_is_named(run_dir, capsys, name):
    path = run_dir / name
    path.write_text(path.read_text()[:30])
    err = _refused_resume(run_dir, capsys)
    assert str(path) in err and "invalid JSON" in err  # config.json: read by the cli itself, without --config
    if name != "config.json":
        assert f"the newest intact checkpoint is {run_dir / 'final_model.zip'} (100 steps): move {name} aside" in err


@pytest.mark.slow
def test_a_damaged_manifest_is_named(run_dir, capsys):
    manifest = run_dir / "final_model.manifest.json"
    manifest.write_text("{")
    err = _refused_resume(run_dir, capsys)
    assert f"{manifest} is damaged (invalid JSON" in err and "step_100.zip (100 steps)" in err


# ------------------------------------------------------------------------------------------ config changes

@pytest.mark.slow
@pytest.mark.parametrize("changes, fields", [
    ({"hyperparameters": {**_config()["hyperparameters"], "batch_size": 64}}, ["hyperparameters.batch_size 32 -> 64"]),
    ({"hyperparameters": {**_config()["hyperparameters"], "policy_kwargs": {"net_arch": [64, 64]}}},
     ["hyperparameters.policy_kwargs.net_arch [32, 32] -> [64, 64]"]),
    ({"env": "BallValve", "env_kwargs": {"horizon": 50}}, ['env "WaypointReach" -> "BallValve"', "env_kwargs.n_waypoints"]),
    ({"algorithm": "TD3"}, ['algorithm "SAC" -> "TD3"']),
    ({"env_kwargs": {"n_waypoints": 1, "horizon": 50, "observation": "relative"}},
     ['env_kwargs.observation "<unset>" -> "relative"']),
    ({"reward": {"position_weight": 2.0}}, ["reward.position_weight 1.0 -> 2.0"]),
    ({"seed": 3}, ["seed 0 -> 3"]),
    ({"eval": {"every_steps": 0, "episodes": 3, "seed": 10_000}}, ["eval.episodes 1 -> 3"]),
])
def test_resume_refuses_a_config_that_changes_the_run(run_dir, tmp_path, capsys, changes, fields):
    other = tmp_path / "other.json"
    other.write_text(json.dumps(_config(**changes)))
    err = _refused_resume(run_dir, capsys, "--config", str(other))
    assert f"the config changes what defines the run in {run_dir}: " in err
    for f in fields:
        assert f in err
    assert "a resume may change only total_steps, eval.every_steps, checkpoint_every_steps, overlap" in err


@pytest.mark.slow
def test_resume_records_the_fields_it_may_change(run_dir, tmp_path):
    other = tmp_path / "other.json"
    other.write_text(json.dumps(_config(checkpoint_every_steps=20, total_steps=130)))
    assert main(["train", "--resume", str(run_dir), "--config", str(other), "--quiet"]) == 0
    run = json.loads((run_dir / "run.json").read_text())
    (resume,) = run["resumes"]
    assert resume["changed"] == {"checkpoint_every_steps": [50, 20], "total_steps": [100, 130]}
    assert resume["from"].endswith("final_model.zip") and resume["steps"] == 100 and isinstance(resume["command"], list)
    assert run["steps_done"] == 130 and json.loads((run_dir / "config.json").read_text())["checkpoint_every_steps"] == 20
    assert main(["train", "--resume", str(run_dir), "--steps", "140", "--quiet"]) == 0  # its own config.json
    run = json.loads((run_dir / "run.json").read_text())
    assert [r["steps"] for r in run["resumes"]] == [100, 130]
    assert run["resumes"][1]["changed"] == {"total_steps": [130, 140]}


def test_config_changes_split_allowed_and_refused():
    allowed, refused = config_changes({"total_steps": 1, "eval": {"every_steps": 2, "seed": 3}, "env": "A"},
                                      {"total_steps": 5, "eval": {"every_steps": 2, "seed": 4}, "env": "A", "x": 1})
    assert allowed == {"total_steps": [1, 5]}
    assert refused == {"eval.seed": [3, 4], "x": ["<unset>", 1]}


# ------------------------------------------------------------------------------------------ lock

def test_a_locked_run_dir_is_refused_naming_the_pid(tmp_path, capsys):
    d = tmp_path / "run"
    d.mkdir()
    with locked(d):
        assert (d / ".lock").read_text().strip() == str(os.getpid())
        with pytest.raises(RunDirLocked, match=rf"^out: {d} is in use by another training run \(PID {os.getpid()}"):
            train(_config(), d, progress=False)
        with pytest.raises(RunDirLocked, match=r"^resume: .* in use .*PID"):
            train(_config(), tmp_path / "elsewhere", resume=d, progress=False)
        with pytest.raises(RunDirLocked, match=rf"^resume: {d} is in use by another training run"):  # in place
            train(_config(), d, resume=d, progress=False)
        assert not (tmp_path / "elsewhere").exists()
        capsys.readouterr()
        assert main(["train", "--config", str(TINY), "--out", str(d), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and f"PID {os.getpid()}" in err
    assert not (d / ".lock").exists()


def test_a_stale_lock_of_a_killed_process_is_cleared(tmp_path):
    import subprocess
    import sys

    d = tmp_path / "run"
    d.mkdir()
    # a process that took the lock and died without releasing it (its PID stays in the file)
    code = "import sys, pathlib; from at_suite.agents.run_dir import locked\n" \
           "cm = locked(pathlib.Path(sys.argv[1])); cm.__enter__(); import os; os._exit(0)"
    subprocess.run([sys.executable, "-c", code, str(d)], check=True)
    assert (d / ".lock").read_text().strip().isdigit()
    with locked(d):
        assert (d / ".lock").read_text().strip() == str(os.getpid())
    assert not (d / ".lock").exists()


# ------------------------------------------------------------------------------------------ restart

def _killed_before_first_checkpoint(d: Path) -> None:
    d.mkdir()
    (d / "config.json").write_text(json.dumps(_config(total_steps=60)))
    (d / "run.json").write_text(json.dumps({"run_format": 2, "steps_done": 0, "finished": False}))
    (d / "monitor").mkdir()
    (d / "monitor" / "0.monitor.csv").write_text('#{"t_start": 0.0}\nr,l,t,is_success\n')
    (d / "notes.txt").write_text("mine")
    (d / "plots").mkdir()
    (d / "plots" / "mine.png").write_text("mine")


@pytest.mark.slow
def test_a_run_killed_before_its_first_checkpoint_points_at_restart(tmp_path, capsys):
    d = tmp_path / "run"
    _killed_before_first_checkpoint(d)
    err = _refused_resume(d, capsys)
    assert f"nothing to resume in {d}" in err and "pass --restart" in err
    assert main(["train", "--config", str(d / "config.json"), "--out", str(d), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "it has no checkpoint to continue from: pass --restart to discard it" in err and "--resume" not in err
    assert main(["train", "--restart", "--resume", str(d), "--quiet"]) == 2
    assert "--restart: needs --out DIR and no --resume" in capsys.readouterr().err
    assert main(["train", "--restart", "--out", str(d), "--quiet"]) == 0  # with the run's own config.json
    run = json.loads((d / "run.json").read_text())
    assert run["finished"] and run["steps_done"] == 60 and run["resumes"] == []
    assert (d / "notes.txt").read_text() == "mine"  # only the run's own files are cleared
    assert (d / "plots" / "mine.png").read_text() == "mine"
    assert not (d / "monitor" / "0.monitor.csv").read_text().endswith("is_success\n")  # the new run's


@pytest.mark.slow
def test_restart_on_a_directory_without_a_run_removes_nothing(tmp_path):
    """Files a user keeps in the --out directory (a zip, the folders a run would write) are not a run:
    --restart decides that before removing anything, then trains there."""
    from at_suite.agents.run_dir import clear_run

    d = tmp_path / "mine"
    for name in ("vacation.zip", "plots/mine.png", "tb/notes.txt", "monitor/readme.txt", "README"):
        (d / name).parent.mkdir(parents=True, exist_ok=True)
        (d / name).write_text(name)
    before = sorted(str(p.relative_to(d)) for p in d.rglob("*"))
    assert clear_run(d) == []  # nothing in it is what a run writes
    assert sorted(str(p.relative_to(d)) for p in d.rglob("*")) == before
    config = tmp_path / "c.json"
    config.write_text(json.dumps(_config(total_steps=20, checkpoint_every_steps=0)))
    assert main(["train", "--config", str(config), "--out", str(d), "--restart", "--quiet"]) == 0
    assert set(before) <= {str(p.relative_to(d)) for p in d.rglob("*")}
    assert all((d / name).read_text() == name for name in before if (d / name).is_file())
