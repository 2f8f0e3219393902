"""Training pipeline: tiny runs (configs/tiny.yaml), resume, interrupt, config validation, plots."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from at_suite.agents.algorithms import algorithm_class
from at_suite.agents.config import ConfigError, load_config
from at_suite.agents.evaluation import evaluate
from at_suite.agents.policies import PolicyLoadError, load_policy, read_meta, resolve_model_path
from at_suite.agents.training import TRAIN_SEED_STRIDE, train, train_seed
from at_suite.envs.gymnasium_env import GymnasiumEnv, make_gymnasium_env

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "configs" / "tiny.yaml"


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "tiny"
    train(TINY, out, progress=False)
    return out


def _env_for(run_dir: Path, **overrides):
    cfg = load_config(run_dir / "config.json")
    return make_gymnasium_env(cfg.env, **{**cfg.env_construction_kwargs(), **overrides})


@pytest.mark.slow
def test_tiny_run_writes_models_meta_and_run_json(tiny_run):
    for name in ("final_model", "best_model"):
        assert (tiny_run / f"{name}.zip").is_file()
        meta = read_meta(tiny_run / f"{name}.zip")
        assert meta["algorithm"] == "SAC"
        assert meta["observation_kwargs"] == {"orientation_repr": "rot6d", "observation": "full"}
        assert meta["observation_layout"] and all(len(c) == 2 for c in meta["observation_layout"])
        assert meta["num_timesteps"] > 0
        assert meta["action_space"] == {"low": [-1.0] * 7, "high": [1.0] * 7}
        assert meta["policy_kwargs"]["net_arch"] == [32, 32]  # from tiny.yaml: the meta alone rebuilds the network
    assert (tiny_run / "final_model.replay_buffer.pkl").is_file()
    assert (tiny_run / "checkpoints" / "step_200.zip").is_file()
    assert (tiny_run / "checkpoints" / "step_200.replay_buffer.pkl").is_file()
    assert list((tiny_run / "monitor").glob("*.monitor.csv"))
    assert list((tiny_run / "tb").rglob("events.out.tfevents.*"))
    assert not list(tiny_run.rglob("*.tmp.*"))  # atomic saves leave no temporaries
    run = json.loads((tiny_run / "run.json").read_text())
    assert run["steps_done"] == 300 and run["finished"] and not run["interrupted"]
    assert run["config"]["hyperparameters"]["batch_size"] == 32
    assert run["config"]["reward"]["position_weight"] == 1.0
    for pkg in ("at_suite", "robosuite", "mujoco", "stable_baselines3", "torch", "numpy", "gymnasium", "python"):
        assert run["versions"][pkg]
    assert run["observation_layout"] == read_meta(tiny_run / "final_model.zip")["observation_layout"]
    assert run["final_evaluation"]["episodes"] == 2 and "success_rate" in run["final_evaluation"]
    assert isinstance(run["command"], list) and run["wall_time"] > 0
    evals = json.loads((tiny_run / "evaluations.json").read_text())
    assert [e["step"] for e in evals] == [200, 300]


@pytest.mark.slow
def test_saved_model_loads_and_evaluates(tiny_run):
    env = _env_for(tiny_run)
    try:
        policy, _ = load_policy(tiny_run, env.observation_spec)
        result = evaluate(env, policy, episodes=2, seed=10_000, policy_name="tiny", progress=False)
    finally:
        env.close()
    assert len(result.episodes) == 2 and all(e.steps == 50 for e in result.episodes)


@pytest.mark.slow
def test_layout_mismatch_is_caught(tiny_run):
    env = _env_for(tiny_run, observation="relative")  # the tiny run used the default, full layout
    try:
        with pytest.raises(PolicyLoadError, match="observation layout"):
            load_policy(tiny_run / "best_model.zip", env.observation_spec)
    finally:
        env.close()


@pytest.mark.slow
def test_resume_continues_counting_and_loads_replay_buffer(tiny_run, tmp_path):
    run_dir = tmp_path / "resumed"
    shutil.copytree(tiny_run, run_dir)
    train(run_dir / "config.json", run_dir, steps=450, resume=run_dir, progress=False)
    run = json.loads((run_dir / "run.json").read_text())
    assert run["steps_before"] == 300 and run["steps_done"] == 450
    assert run["resumed_from"].endswith("final_model.zip")
    assert run["replay_buffer_loaded"] is True
    assert read_meta(run_dir / "final_model.zip")["num_timesteps"] == 450
    evals = json.loads((run_dir / "evaluations.json").read_text())
    assert [e["step"] for e in evals] == [200, 300, 400, 450]
    with pytest.raises(ConfigError, match="already has 450 steps"):
        train(run_dir / "config.json", run_dir, steps=400, resume=run_dir, progress=False)


@pytest.mark.slow
def test_keyboard_interrupt_leaves_loadable_final_model(tmp_path):
    from stable_baselines3.common.callbacks import BaseCallback

    class Interrupt(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps >= 120:
                raise KeyboardInterrupt
            return True

    out = tmp_path / "interrupted"
    train(TINY, out, progress=False, callbacks=[Interrupt()])
    run = json.loads((out / "run.json").read_text())
    assert run["interrupted"] is True and not run["finished"]
    assert run["steps_done"] == 120
    assert (out / "final_model.replay_buffer.pkl").is_file()
    env = _env_for(out)
    try:
        policy, _ = load_policy(out / "final_model.zip", env.observation_spec)
        obs, _ = env.reset(seed=0)
        action, _ = policy.predict(obs, deterministic=True)
        assert action.shape == env.action_space.shape
    finally:
        env.close()


@pytest.mark.slow
@pytest.mark.parametrize("signame", ["SIGTERM", "SIGINT"])
def test_stop_signal_saves_like_ctrl_c_even_when_sigint_was_ignored(tmp_path, signame):
    """kill -TERM (schedulers) or kill -INT of a background job (started with SIGINT ignored)."""
    import os
    import signal

    from stable_baselines3.common.callbacks import BaseCallback

    class Kill(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps == 50:
                os.kill(os.getpid(), getattr(signal, signame))
            return True

    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        out = tmp_path / "killed"
        train(_fast(total_steps=120), out, progress=False, callbacks=[Kill()])
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN  # train restored the handler it found
    finally:
        signal.signal(signal.SIGINT, before)
    run = json.loads((out / "run.json").read_text())
    assert run["interrupted"] is True and 50 <= run["steps_done"] < 120
    assert (out / "final_model.zip").is_file()


@pytest.mark.parametrize("data, key", [
    ({"algorithmm": "SAC"}, "algorithmm"),
    ({"eval": {"every_step": 10}}, "eval.every_step"),
    ({"hyperparameters": {"learning_rat": 1e-3}}, "hyperparameters.learning_rat"),
    ({"reward": {"position_wieght": 1.0}}, "reward.position_wieght"),
    ({"env_kwargs": {"n_waypoint": 2}}, "env_kwargs.n_waypoint"),
    ({"algorithm": "DQN"}, "algorithm"),
    ({"env": "Nope"}, "env"),
    ({"n_envs": 0}, "n_envs"),
    ({"hyperparameters": {"seed": 3}}, "hyperparameters.seed"),
    ({"her": True}, "reward.reached_credit"),
    ({"her": {"n_sampled_goal": 0}, "reward": {"reached_credit": 0.0}}, "her.n_sampled_goal"),
])
def test_invalid_config_rejected_naming_the_key(data, key):
    with pytest.raises(ConfigError) as e:
        load_config(data)
    assert str(e.value).startswith(f"{key}:"), str(e.value)


@pytest.mark.parametrize("data, key", [
    ({"env_kwargs": {"nullspace_posture": "ik"}}, "env_kwargs.nullspace_posture"),
    ({"env_kwargs": {"n_waypoints": 0}}, "env_kwargs.n_waypoints"),
    ({"env_kwargs": {"orientation_repr": "euler"}}, "env_kwargs.orientation_repr"),
    ({"env": "BallValve", "env_kwargs": {"valve_x_range": (0.1, -0.1)}}, "env_kwargs.valve_x_range"),
    ({"env": "WaypointDoor", "env_kwargs": {"n_waypoints": 2}}, "env_kwargs.n_waypoints"),
    ({"env_kwargs": {"reward_config": {}}}, "env_kwargs.reward_config"),
    ({"env_kwargs": {"has_renderer": True}}, "env_kwargs.has_renderer"),
    ({"eval": {"env_kwargs": {"n_waypoint": 3}}}, "eval.env_kwargs.n_waypoint"),
    ({"eval": {"env_kwargs": {"n_waypoints": 0}}}, "eval.env_kwargs.n_waypoints"),
    ({"eval": {"env_kwargs": {"observation": "relative"}}}, "eval.env_kwargs.observation"),
    ({"eval": {"env_kwargs": {"orientation_repr": "quat"}}}, "eval.env_kwargs.orientation_repr"),
    ({"eval": {"env_kwargs": {"reward_config": {}}}}, "eval.env_kwargs.reward_config"),
    ({"eval": {"env_kwargs": {"robots": "UR5e"}}}, "eval.env_kwargs.robots"),
    ({"eval": {"env_kwargs": [1]}}, "eval.env_kwargs"),
])
def test_config_env_kwargs_are_checked_by_the_env_at_load(data, key):
    with pytest.raises(ConfigError) as e:
        load_config(data)
    assert str(e.value).startswith(f"{key}:"), str(e.value)


def test_eval_env_kwargs_override_the_training_ones_for_evaluation_only():
    cfg = load_config({**_tiny_dict(), "eval": {"episodes": 2, "env_kwargs": {"n_waypoints": 3, "horizon": 150}}})
    assert cfg.env_construction_kwargs()["n_waypoints"] == 1 and cfg.env_construction_kwargs()["horizon"] == 50
    evaluation = cfg.eval_env_kwargs()
    assert (evaluation["n_waypoints"], evaluation["horizon"]) == (3, 150)
    assert evaluation["reward_config"] == cfg.env_construction_kwargs()["reward_config"]
    assert load_config(cfg.to_dict()) == cfg  # round trip
    assert "env_kwargs" not in load_config(_tiny_dict()).to_dict()["eval"]  # records of runs without it unchanged


def test_periodic_evaluation_runs_on_the_eval_env_kwargs(tmp_path):
    data = _fast(total_steps=40, eval={"every_steps": 20, "episodes": 1, "seed": 10_000,
                                       "env_kwargs": {"n_waypoints": 2, "horizon": 7}})
    train(data, tmp_path / "run", progress=False)
    evals = json.loads((tmp_path / "run" / "evaluations.json").read_text())
    assert [e["step"] for e in evals] == [20, 40]
    assert all(e["steps_mean"] == 7 for e in evals)  # the evaluation env's horizon; training episodes last 50
    assert json.loads((tmp_path / "run" / "config.json").read_text())["eval"]["env_kwargs"] == \
        {"n_waypoints": 2, "horizon": 7}


def test_unknown_algorithm_message_lists_choices():
    with pytest.raises(ConfigError, match=r"algorithm: unknown 'DQN'; choose one of SAC, TD3, PPO, TRPO"):
        load_config({"algorithm": "DQN"})


def test_shipped_configs_parse():
    for path in sorted((ROOT / "configs").glob("*.yaml")):
        cfg = load_config(path)
        assert cfg.total_steps > 0, path
    agent = load_config(ROOT / "configs" / "waypoint_agent.yaml")
    assert (agent.algorithm, agent.n_envs) == ("SAC", 2)
    assert agent.guide.steps >= agent.total_steps and agent.guide.bc_learning_rate > 0  # the servo acts throughout, cloning
    assert agent.hyperparameters["policy_kwargs"]["net_arch"] == [256, 256]
    # the config is the shipped clone's recipe, field for field
    shipped = ROOT / "at_suite" / "agents" / "shipped" / "waypoint_clone"
    assert agent.to_dict() == json.loads((shipped / "config.json").read_text()) \
        == json.loads((shipped / "run.json").read_text())["config"]


def test_paper_reward_variants_differ_from_the_base_only_in_reward_and_success():
    import importlib.util

    spec = importlib.util.spec_from_file_location("paper_reward_study", ROOT / "benchmarks" / "paper_reward_study.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    base = load_config(ROOT / "configs" / "paper_reward_study.yaml").to_dict()
    rewards = set()
    for name in study.VARIANTS:
        cfg = study.variant_config(name).to_dict()
        assert cfg["reward"]["reached_credit"] == 0.0, name
        rewards.add(json.dumps(cfg["reward"], sort_keys=True))
        env_kwargs = cfg.pop("env_kwargs")
        assert set(env_kwargs) - set(base["env_kwargs"]) <= {"position_tolerance", "orientation_tolerance",
                                                             "gripper_tolerance"}, name
        assert {k: env_kwargs[k] for k in base["env_kwargs"]} == base["env_kwargs"], name
        assert {k: v for k, v in cfg.items() if k != "reward"} \
            == {k: v for k, v in base.items() if k not in ("reward", "env_kwargs")}, name
    assert len(rewards) == len(study.VARIANTS)


def test_defaults_are_benchmark_sac():
    cfg = load_config({"n_envs": 1})
    hp = cfg.hyperparameters
    assert (hp["gamma"], hp["learning_rate"], hp["batch_size"], hp["tau"], hp["train_freq"]) == (0.99, 1e-3, 128, 0.005, 2)
    assert load_config({"n_envs": 2}).hyperparameters["train_freq"] == 1  # train_freq counts vector steps


@pytest.mark.slow
def test_cli_train_with_subprocess_envs_and_plot(tmp_path, capsys):
    from at_suite.cli import main

    cfg = tmp_path / "two.json"
    cfg.write_text(json.dumps({**_tiny_dict(), "n_envs": 2, "total_steps": 200,
                               "eval": {"every_steps": 0, "episodes": 1}, "checkpoint_every_steps": 0}))
    out = tmp_path / "run"
    assert main(["train", "--config", str(cfg), "--out", str(out), "--quiet"]) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["steps_done"] == 200 and run["config"]["n_envs"] == 2
    assert len(list((out / "monitor").glob("*.monitor.csv"))) == 2
    assert main(["plot", str(out)]) == 0
    assert (out / "plots" / "training_return.png").is_file()
    assert (out / "plots" / "evaluation.png").is_file()
    capsys.readouterr()
    assert main(["train", "--config", str(tmp_path / "missing.yaml")]) == 2
    assert "no such config file" in capsys.readouterr().err


def _tiny_dict() -> dict:
    import yaml

    return yaml.safe_load(TINY.read_text())


def _fast(**changes) -> dict:
    """tiny.yaml with no periodic evaluation or checkpoint, one eval episode, no gradient steps."""
    return {**_tiny_dict(), "total_steps": 60, "eval": {"every_steps": 0, "episodes": 1, "seed": 10_000},
            "checkpoint_every_steps": 0, **changes}


# ------------------------------------------------------------------------------------------ existing out dir

@pytest.mark.slow
def test_train_refuses_an_out_dir_holding_a_run(tiny_run, tmp_path):
    before = sorted(p.name for p in tiny_run.iterdir())
    with pytest.raises(ConfigError, match=r"already holds a training run.*--resume") as e:
        train(_fast(), tiny_run, progress=False)
    assert str(tiny_run) in str(e.value)
    assert sorted(p.name for p in tiny_run.iterdir()) == before
    only_ckpt = tmp_path / "only_checkpoint"
    (only_ckpt / "checkpoints").mkdir(parents=True)
    shutil.copy(tiny_run / "checkpoints" / "step_200.zip", only_ckpt / "checkpoints")
    with pytest.raises(ConfigError, match="new --out"):
        train(_fast(), only_ckpt, progress=False)
    with pytest.raises(ConfigError, match="already holds"):  # resuming another run into it mixes them too
        train(_fast(total_steps=400), only_ckpt, resume=tiny_run, progress=False)


# ------------------------------------------------------------------------------------------ seeds + quat

@pytest.fixture(scope="module")
def quat_run(tmp_path_factory):
    """A tiny run with orientation_repr 'quat' and seed 10 (the old seeding gave training env seed 10_000 =
    the first eval seed); records every seed passed to a GymnasiumEnv reset."""
    seeds: list[int] = []
    original = GymnasiumEnv.reset

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            seeds.append(int(seed))
        return original(self, seed=seed, options=options)

    out = tmp_path_factory.mktemp("runs") / "quat"
    data = _fast(seed=10, env_kwargs={**_tiny_dict()["env_kwargs"], "orientation_repr": "quat", "observation": "full"})
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(GymnasiumEnv, "reset", reset)
        train(data, out, progress=False)
    return out, seeds


@pytest.mark.slow
def test_training_seeds_are_disjoint_from_eval_seeds(quat_run):
    _, seeds = quat_run
    assert sorted(set(seeds)) == [10_000, 11_000_000]  # one eval episode, one training env
    assert train_seed(10) == 11 * TRAIN_SEED_STRIDE >= 1_000_000
    with pytest.raises(ConfigError, match=r"^eval.seed: .*1000000"):
        load_config({"eval": {"seed": 999_990, "episodes": 10}})


@pytest.mark.slow
def test_load_policy_of_a_quat_run_dir_with_meta_observation_kwargs(quat_run):
    run_dir, _ = quat_run
    path = resolve_model_path(run_dir)
    assert path == run_dir / "best_model.zip"
    meta = read_meta(path)
    assert meta["observation_kwargs"] == {"orientation_repr": "quat", "observation": "full"}
    env = make_gymnasium_env(meta["env"], n_waypoints=1, horizon=50, **meta["observation_kwargs"])
    try:
        policy, _ = load_policy(run_dir, env.observation_spec)
        obs, _ = env.reset(seed=0)
        assert policy.predict(obs, deterministic=True)[0].shape == env.action_space.shape
    finally:
        env.close()
    env = make_gymnasium_env(meta["env"], n_waypoints=1, horizon=50)  # rot6d: the wrong layout
    try:
        with pytest.raises(PolicyLoadError, match="observation layout"):
            load_policy(run_dir, env.observation_spec)
    finally:
        env.close()


@pytest.mark.slow
def test_resolve_model_path_fallbacks(tiny_run, tmp_path):
    assert resolve_model_path(tiny_run) == tiny_run / "best_model.zip"
    assert resolve_model_path(tiny_run / "final_model.zip") == tiny_run / "final_model.zip"
    final_only = tmp_path / "final_only"
    final_only.mkdir()
    shutil.copy(tiny_run / "final_model.zip", final_only)
    assert resolve_model_path(final_only) == final_only / "final_model.zip"
    ckpts = tmp_path / "ckpts" / "checkpoints"
    ckpts.mkdir(parents=True)
    for n in (100, 20, 200):
        shutil.copy(tiny_run / "checkpoints" / "step_200.zip", ckpts / f"step_{n}.zip")
    assert resolve_model_path(ckpts.parent) == ckpts / "step_200.zip"
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(PolicyLoadError, match="no best_model.zip"):
        resolve_model_path(empty)
    with pytest.raises(PolicyLoadError, match="no such model file"):
        resolve_model_path(tmp_path / "missing.zip")


# ------------------------------------------------------------------------------------------ resume

@pytest.mark.slow
def test_resume_takes_the_step_count_from_the_zip_not_a_stale_meta(tiny_run, tmp_path):
    run_dir = tmp_path / "stale"
    shutil.copytree(tiny_run, run_dir)
    meta_file = run_dir / "final_model.meta.json"
    meta = json.loads(meta_file.read_text())
    meta["num_timesteps"] = 100  # as if interrupted between the zip's and the meta's replace
    meta_file.write_text(json.dumps(meta))
    train(run_dir / "config.json", run_dir, steps=310, resume=run_dir, progress=False)
    run = json.loads((run_dir / "run.json").read_text())
    assert run["resumed_from"].endswith("final_model.zip")
    assert (run["steps_before"], run["steps_done"]) == (300, 310)


# ------------------------------------------------------------------------------------------ config

def test_replace_rederives_hyperparameters_from_the_user_config():
    two = load_config({"n_envs": 2})
    assert two.hyperparameters["train_freq"] == 1
    assert two.replace(n_envs=1).hyperparameters["train_freq"] == 2
    assert load_config({"n_envs": 1}).replace(n_envs=4).hyperparameters["train_freq"] == 1
    own = load_config({"n_envs": 2, "hyperparameters": {"train_freq": 3}})
    assert own.replace(n_envs=1).hyperparameters["train_freq"] == 3
    assert two.replace(hyperparameters={"batch_size": 64}).hyperparameters["batch_size"] == 64
    assert two.replace(total_steps=5).hyperparameters == two.hyperparameters
    with pytest.raises(ConfigError, match="^nope: unknown key"):
        two.replace(nope=1)


def test_train_config_is_deeply_immutable_and_to_dict_is_plain():
    cfg = load_config({**_tiny_dict(), "env_kwargs": {"n_waypoints": 1, "horizon": 50}})
    with pytest.raises(TypeError):
        cfg.hyperparameters["batch_size"] = 1
    with pytest.raises((TypeError, AttributeError)):
        cfg.env_kwargs.update(horizon=1)
    with pytest.raises(AttributeError):
        cfg.seed = 3
    cfg.hyperparameters["policy_kwargs"]["net_arch"].append(8)  # a copy: the config is unchanged
    cfg.hyperparameters["policy_kwargs"]["use_sde"] = False  # what sb3 does to dict(hyperparameters)
    assert cfg.hyperparameters["policy_kwargs"] == {"net_arch": [32, 32]}
    hyper = dict(cfg.hyperparameters)  # benchmarks/train_throughput.py's pattern
    hyper["policy_kwargs"]["use_sde"] = False
    assert "use_sde" not in cfg.hyperparameters["policy_kwargs"]
    d = cfg.to_dict()
    assert type(d["hyperparameters"]) is dict and type(d["hyperparameters"]["policy_kwargs"]["net_arch"]) is list
    assert type(d["env_kwargs"]) is dict and type(d["eval"]) is dict
    d["hyperparameters"]["policy_kwargs"]["net_arch"].append(8)
    d["env_kwargs"]["horizon"] = 1
    assert cfg.hyperparameters["policy_kwargs"]["net_arch"] == [32, 32] and cfg.env_kwargs["horizon"] == 50
    assert load_config(json.loads(json.dumps(cfg.to_dict()))) == cfg
    kwargs = cfg.env_construction_kwargs()
    kwargs["horizon"] = 2  # a plain copy
    assert cfg.env_kwargs["horizon"] == 50


# ------------------------------------------------------------------------------------------ TD3 / PPO

@pytest.mark.slow
@pytest.mark.parametrize("algorithm, hyper", [
    ("TD3", None),  # tiny.yaml's off-policy hyperparameters over TD3's defaults
    ("PPO", {"n_steps": 128, "batch_size": 32, "policy_kwargs": {"net_arch": [32, 32]}}),
])
def test_tiny_td3_and_ppo_runs_train_save_and_load(tmp_path, algorithm, hyper):
    data = {**_tiny_dict(), "algorithm": algorithm, "total_steps": 200, "checkpoint_every_steps": 0,
            "eval": {"every_steps": 0, "episodes": 1, "seed": 10_000}}
    if hyper is not None:
        data["hyperparameters"] = hyper
    out = tmp_path / algorithm
    train(data, out, progress=False)
    run = json.loads((out / "run.json").read_text())
    assert run["finished"] and run["steps_done"] >= 200 and run["algorithm"] == algorithm
    assert read_meta(out / "final_model.zip")["algorithm"] == algorithm
    assert (out / "final_model.replay_buffer.pkl").is_file() == (algorithm == "TD3")
    env = _env_for(out)
    try:
        policy, _ = load_policy(out, env.observation_spec)
        assert policy.algorithm == algorithm
        assert isinstance(policy.policy, algorithm_class(algorithm).policy_aliases["MlpPolicy"])
        result = evaluate(env, policy, episodes=1, seed=10_000, policy_name=algorithm, progress=False)
    finally:
        env.close()
    assert result.episodes[0].steps == 50


@pytest.mark.slow
def test_run_json_is_current_after_each_checkpoint(tmp_path):
    """A run killed without Ctrl-C (no final write) still records its steps and wall time."""
    from stable_baselines3.common.callbacks import BaseCallback

    seen = {}
    out = tmp_path / "run"

    class Peek(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps == 110 and "run" not in seen:
                seen["run"] = json.loads((out / "run.json").read_text())
            return True

    train(_fast(total_steps=120, checkpoint_every_steps=100), out, progress=False, callbacks=[Peek()])
    assert seen["run"]["steps_done"] == 100 and seen["run"]["wall_time"] > 0 and not seen["run"]["finished"]


@pytest.mark.slow
def test_evaluation_records_training_and_evaluation_wall_time(tiny_run):
    evals = json.loads((tiny_run / "evaluations.json").read_text())
    assert all(e["eval_wall_time"] > 0 for e in evals)
    assert evals[1]["wall_time"] > evals[0]["wall_time"] >= evals[0]["eval_wall_time"]


@pytest.mark.slow
def test_guided_run_acts_with_the_servo(tmp_path):
    from stable_baselines3 import SAC

    from at_suite.agents.config import load_config
    from at_suite.agents.servo import ServoPolicy

    config = load_config(TINY).replace(total_steps=150, guide={"steps": 120, "noise": 0.0})
    out = train(config, tmp_path / "guided", progress=False)
    model = SAC.load(out / "final_model.zip", device="cpu")
    model.load_replay_buffer(str(out / "final_model.replay_buffer.pkl"))
    rb = model.replay_buffer
    obs, actions = rb.observations[: rb.pos, 0], rb.actions[: rb.pos, 0]
    env = _env_for(out)
    servo = ServoPolicy(env.observation_spec)
    env.close()
    np.testing.assert_allclose(actions[:120], servo.predict(obs[:120])[0], atol=1e-6)
    assert not np.allclose(actions[120:], servo.predict(obs[120:])[0], atol=1e-3)
    assert json.loads((out / "run.json").read_text())["config"]["guide"] == {"steps": 120, "noise": 0.0, "bc_learning_rate": 0.0, "advantage_beta": 0.0, "bc_alpha": 2.5,
                                                                     "actor_learning_rate": 0.0, "labels": "stored", "after": "rl"}


@pytest.mark.slow
def test_resumed_guided_run_keeps_acting_with_the_servo_until_guide_steps(tmp_path):
    from stable_baselines3 import SAC

    from at_suite.agents.servo import ServoPolicy

    out = tmp_path / "guided"
    guide = {"steps": 200, "noise": 0.0, "bc_learning_rate": 1e-3}
    train(_fast(total_steps=120, guide=guide), out, progress=False)
    train(out / "config.json", out, steps=260, resume=out, progress=False)
    run = json.loads((out / "run.json").read_text())
    assert (run["steps_before"], run["steps_done"], run["replay_buffer_loaded"]) == (120, 260, True)
    model = SAC.load(out / "final_model.zip", device="cpu")
    model.load_replay_buffer(str(out / "final_model.replay_buffer.pkl"))
    rb = model.replay_buffer
    obs, actions = rb.observations[: rb.pos, 0], rb.actions[: rb.pos, 0]
    assert rb.pos == 260
    env = _env_for(out)
    servo = ServoPolicy(env.observation_spec)
    env.close()
    np.testing.assert_allclose(actions[:200], servo.predict(obs[:200])[0], atol=1e-6)  # the resumed part too
    assert not np.allclose(actions[200:], servo.predict(obs[200:])[0], atol=1e-3)


def test_push_configs_have_no_waypoint_reward():
    cfg = load_config({"env": "Push", "env_kwargs": {"action_repr": "vector"}})
    assert cfg.reward is None and cfg.to_dict()["reward"] is None
    assert "reward_config" not in cfg.env_construction_kwargs()
    assert cfg.replace(total_steps=5).reward is None
    with pytest.raises(ConfigError, match=r"^reward: Push has no reward options"):
        load_config({"env": "Push", "reward": {"position_scale": 10.0}})
    assert load_config({"env": "WaypointReach"}).reward is not None


@pytest.mark.slow
def test_a_push_run_records_its_action_form_and_evaluates(tmp_path):
    out = tmp_path / "push"
    train({"env": "Push", "env_kwargs": {"action_repr": "vector"}, "n_envs": 1, "total_steps": 30,
           "hyperparameters": {"learning_starts": 10, "batch_size": 8, "policy_kwargs": {"net_arch": [8]}},
           "eval": {"every_steps": 0, "episodes": 1}, "checkpoint_every_steps": 0}, out, progress=False)
    meta = read_meta(out / "final_model.zip")
    assert meta["observation_kwargs"] == {"action_repr": "vector"} and meta["reward"] is None
    assert meta["action_space"] == {"low": [-1.0, -1.0], "high": [1.0, 1.0]}
    env = make_gymnasium_env("Push", action_repr="vector")
    try:
        policy, _ = load_policy(out, env.observation_spec, env=env)
        result = evaluate(env, policy, episodes=1, seed=3, policy_name="model")
        assert len(result.episodes) == 1 and "invalid_action_rate" in result.to_dict()
    finally:
        env.close()
