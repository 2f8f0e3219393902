"""load_policy builds a model's network from plain JSON and its weights, never unpickling the zip: a crafted
model file runs no code, a bad .meta.json is refused naming the file and the field, and the shipped agent
acts exactly as stable-baselines3's own load makes it act."""

import base64
import json
import pathlib
import zipfile

import cloudpickle
import gymnasium
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO, SAC, TD3

from at_suite.agents.policies import (SHIPPED_AGENT, SHIPPED_CLONE_WAYPOINT, PolicyLoadError, TrainedPolicy, load_policy, meta_path,
                                      observation_kwargs, read_meta)
from at_suite.cli import main
from at_suite.envs import ObservationSpec

SPEC = ObservationSpec((("joint_pos", 3), ("progress", 1)))
ALGORITHMS = {"SAC": SAC, "TD3": TD3, "PPO": PPO}


class _BoxEnv(gymnasium.Env):
    """Spaces only: models are built and saved, never trained."""

    def __init__(self, n_obs: int, n_act: int, high: float = 1.0):
        self.observation_space = gymnasium.spaces.Box(-5.0, 5.0, (n_obs,), np.float32)
        self.action_space = gymnasium.spaces.Box(-high, high, (n_act,), np.float32)

    def reset(self, *, seed=None, options=None):
        return np.zeros(self.observation_space.shape, np.float32), {}

    def step(self, action):
        return np.zeros(self.observation_space.shape, np.float32), 0.0, False, False, {}


def _save_model(path: pathlib.Path, algorithm: str = "SAC", spec: ObservationSpec = SPEC, n_act: int = 2,
                high: float = 2.0, meta: dict | None = None) -> pathlib.Path:
    extra = {"n_steps": 8, "batch_size": 8} if algorithm == "PPO" else {"buffer_size": 10}
    model = ALGORITHMS[algorithm]("MlpPolicy", _BoxEnv(spec.size, n_act, high), seed=0, device="cpu",
                                  policy_kwargs={"net_arch": [16, 16]}, **extra)
    model.save(path)
    if meta is None:
        meta = {"algorithm": algorithm, "observation_layout": spec.to_list(), "observation_kwargs": {}}
    meta_path(path).write_text(json.dumps(meta))
    return path


class _Touch:
    """Unpickling this creates ``marker``: what a planted model file could do with any callable."""

    def __init__(self, marker: pathlib.Path):
        self.marker = marker

    def __reduce__(self):
        return pathlib.Path.touch, (self.marker,)


def _rewrite_zip(src: pathlib.Path, dst: pathlib.Path, entries: dict[str, bytes]) -> pathlib.Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for name in zin.namelist():
            zout.writestr(name, entries.get(name, zin.read(name)))
    meta = meta_path(src)
    if meta.is_file():
        meta_path(dst).write_text(meta.read_text())
    return dst


def _crafted(src: pathlib.Path, dst: pathlib.Path, marker: pathlib.Path) -> pathlib.Path:
    """``src`` with every pickled entry of its ``data`` (lr_schedule, spaces, policy_class...) replaced."""
    data = json.loads(zipfile.ZipFile(src).read("data"))
    payload = base64.b64encode(cloudpickle.dumps(_Touch(marker))).decode()
    pickled = [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]
    assert {"lr_schedule", "observation_space", "action_space", "policy_class"} <= set(pickled)
    for key in pickled:
        data[key][":serialized:"] = payload
    return _rewrite_zip(src, dst, {"data": json.dumps(data).encode()})


def _observations(n: int = 8, size: int = SPEC.size) -> np.ndarray:
    return np.random.default_rng(0).uniform(-3, 3, (n, size)).astype(np.float32)


@pytest.mark.parametrize("algorithm", ["SAC", "TD3", "PPO"])
def test_a_model_loads_from_weights_and_acts_as_sb3_load(tmp_path, algorithm):
    path = _save_model(tmp_path / "m.zip", algorithm)
    policy, name = load_policy(path, SPEC)
    assert isinstance(policy, TrainedPolicy) and policy.algorithm == algorithm and name == str(path)
    assert policy.observation_space.shape == (SPEC.size,) and policy.action_space.high.tolist() == [2.0, 2.0]
    reference = ALGORITHMS[algorithm].load(path, device="cpu")
    obs = _observations()
    np.testing.assert_allclose(policy.predict(obs, deterministic=True)[0],
                               reference.predict(obs, deterministic=True)[0], atol=1e-6)
    np.testing.assert_allclose(policy.predict(obs[0], deterministic=True)[0],
                               reference.predict(obs[0], deterministic=True)[0], atol=1e-6)


def test_a_crafted_model_zip_runs_no_code_on_load(tmp_path):
    marker = tmp_path / "pwned"
    path = _crafted(_save_model(tmp_path / "m.zip"), tmp_path / "evil.zip", marker)
    policy, _ = load_policy(path, SPEC)
    assert not marker.exists()
    reference = SAC.load(tmp_path / "m.zip", device="cpu")
    obs = _observations()
    np.testing.assert_allclose(policy.predict(obs, deterministic=True)[0],
                               reference.predict(obs, deterministic=True)[0], atol=1e-6)
    try:  # the control: sb3's own load does run it
        SAC.load(path, device="cpu")
    except Exception:
        pass
    assert marker.exists()


@pytest.mark.slow
def test_evaluate_of_a_crafted_model_runs_no_code(tmp_path):
    from at_suite.envs.gymnasium_env import make_gymnasium_env

    env = make_gymnasium_env("WaypointReach", horizon=2)
    spec, n_act = env.observation_spec, env.action_space.shape[0]
    env.close()
    marker = tmp_path / "pwned"
    src = _save_model(tmp_path / "m.zip", spec=spec, n_act=n_act, high=1.0,
                      meta={"algorithm": "SAC", "env": "WaypointReach", "observation_layout": spec.to_list(),
                            "observation_kwargs": {"orientation_repr": "rot6d", "observation": "full"}})
    path = _crafted(src, tmp_path / "evil.zip", marker)
    out = tmp_path / "r.json"
    assert main(["evaluate", "--model", str(path), "--env", "WaypointReach", "--episodes", "1", "--horizon", "2",
                 "--quiet", "--json", str(out)]) == 0
    assert not marker.exists()
    assert json.loads(out.read_text())["per_episode"][0]["steps"] == 2


def test_weights_that_are_not_plain_tensors_are_refused(tmp_path):
    marker = tmp_path / "pwned"
    src = _save_model(tmp_path / "m.zip")
    evil = tmp_path / "evil.pth"
    torch.save({"x": _Touch(marker)}, evil)
    path = _rewrite_zip(src, tmp_path / "evil.zip", {"policy.pth": evil.read_bytes()})
    with pytest.raises(PolicyLoadError, match=r"evil\.zip: policy\.pth is not a weights-only state dict"):
        load_policy(path, SPEC)
    assert not marker.exists()


def test_a_pickled_policy_kwargs_is_refused_not_unpickled(tmp_path):
    marker = tmp_path / "pwned"
    src = _save_model(tmp_path / "m.zip")
    data = json.loads(zipfile.ZipFile(src).read("data"))
    data["policy_kwargs"] = {":type:": "<class 'dict'>",
                             ":serialized:": base64.b64encode(cloudpickle.dumps(_Touch(marker))).decode()}
    path = _rewrite_zip(src, tmp_path / "evil.zip", {"data": json.dumps(data).encode()})
    with pytest.raises(PolicyLoadError, match=r"evil\.zip: policy_kwargs: stored pickled"):
        load_policy(path, SPEC)
    assert not marker.exists()
    meta = read_meta(path)  # recorded as JSON in our own meta, it loads
    meta_path(path).write_text(json.dumps({**meta, "policy_kwargs": {"net_arch": [16, 16], "use_sde": False}}))
    assert load_policy(path, SPEC)[0].policy.net_arch == [16, 16]


def test_a_non_box_action_space_is_refused(tmp_path):
    src = _save_model(tmp_path / "m.zip")
    data = json.loads(zipfile.ZipFile(src).read("data"))
    data["action_space"][":type:"] = "<class 'gymnasium.spaces.discrete.Discrete'>"
    path = _rewrite_zip(src, tmp_path / "d.zip", {"data": json.dumps(data).encode()})
    with pytest.raises(PolicyLoadError, match=r"d\.zip: action_space: only a Box action space"):
        load_policy(path, SPEC)


def test_a_file_that_is_not_a_model_zip_is_refused(tmp_path):
    (tmp_path / "text.zip").write_text("not a zip")
    with pytest.raises(PolicyLoadError, match=r"text\.zip: not a readable model zip"):
        load_policy(tmp_path / "text.zip", SPEC)
    with zipfile.ZipFile(tmp_path / "empty.zip", "w") as z:
        z.writestr("data", "{}")
    with pytest.raises(PolicyLoadError, match=r"empty\.zip: no policy\.pth"):
        load_policy(tmp_path / "empty.zip", SPEC)


def test_weights_of_another_network_are_refused(tmp_path):
    path = _save_model(tmp_path / "m.zip")
    meta_path(path).write_text(json.dumps({**read_meta(path), "policy_kwargs": {"net_arch": [8]}}))
    with pytest.raises(PolicyLoadError, match=r"m\.zip: policy\.pth does not fit SACPolicy"):
        load_policy(path, SPEC)


@pytest.mark.parametrize("meta, field", [
    ([1, 2], r"expected a JSON object, got list"),
    ({"algorithm": "DQN"}, r"algorithm: unknown 'DQN'"),
    ({"env": "NoSuchEnv"}, r"env: unknown environment 'NoSuchEnv'"),
    ({"observation_kwargs": "full"}, r"observation_kwargs: expected an object"),
    ({"observation_kwargs": {"orientation_repr": "euler"}}, r"observation_kwargs\.orientation_repr: expected one of"),
    ({"observation_kwargs": {"observation": 3}}, r"observation_kwargs\.observation: expected a string"),
    ({"observation_kwargs": {"horizon": 5}}, r"observation_kwargs\.horizon: not an observation argument"),
    ({"env": "WaypointReach", "observation_kwargs": {"observation": "pixels"}},
     r"observation_kwargs\.observation: expected one of"),
    ({"observation_layout": [["joint_pos", 0]]}, r"observation_layout\[0\]: expected \[name, positive size\]"),
    ({"observation_layout": "joint_pos"}, r"observation_layout: expected a list"),
    ({"observation_layout": [["progress", 1], ["progress", 1]]}, r"observation_layout: a component is listed twice"),
    ({"action_space": {"low": [1.0], "high": [-1.0]}}, r"action_space: low \[1.0\] and high \[-1.0\]"),
    ({"action_space": {"low": [float("nan")], "high": [1.0]}}, r"action_space: low: expected a list of finite"),
    ({"policy_kwargs": {":serialized:": "gAU="}}, r"policy_kwargs: stored pickled"),
])
def test_a_bad_meta_is_refused_naming_the_file_and_field(tmp_path, meta, field):
    path = _save_model(tmp_path / "m.zip")
    meta_path(path).write_text(json.dumps(meta))
    pattern = rf"^{tmp_path}/m\.meta\.json: {field}"
    with pytest.raises(PolicyLoadError, match=pattern):
        observation_kwargs(path)
    with pytest.raises(PolicyLoadError, match=pattern):
        load_policy(path, SPEC)


def test_run_refuses_a_bad_meta_before_building_an_env(tmp_path, monkeypatch, capsys):
    import at_suite.envs.gymnasium_env as gymnasium_env

    def boom(*a, **k):
        raise AssertionError("an env was built before the bad meta was reported")

    monkeypatch.setattr(gymnasium_env, "make_gymnasium_env", boom)
    path = _save_model(tmp_path / "m.zip", meta={"observation_kwargs": {"orientation_repr": "euler"}})
    assert main(["run", "ball_valve", "--policy", str(path), "--episodes", "1", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "m.meta.json: observation_kwargs.orientation_repr: expected one of" in err[0], err


@pytest.mark.slow  # loads the shipped agent and builds its env
def test_the_shipped_clone_acts_as_sb3_load_makes_it_act():
    from at_suite.envs.gymnasium_env import make_gymnasium_env

    env = make_gymnasium_env("WaypointReach", **observation_kwargs("clone"))
    try:
        policy, name = load_policy("clone", env.observation_spec)
        assert name == "clone" and isinstance(policy, TrainedPolicy) and policy.algorithm == "SAC"
        reference = SAC.load(SHIPPED_CLONE_WAYPOINT, device="cpu")
        obs, _ = env.reset(seed=100)
        for _ in range(5):
            action = policy.predict(obs, deterministic=True)[0]
            np.testing.assert_allclose(action, reference.predict(obs, deterministic=True)[0], atol=1e-6)
            obs, *_ = env.step(action)
        batch = np.random.default_rng(0).uniform(env.observation_space.low, env.observation_space.high,
                                                 (16, env.observation_spec.size)).astype(np.float32)
        np.testing.assert_allclose(policy.predict(batch, deterministic=True)[0],
                                   reference.predict(batch, deterministic=True)[0], atol=1e-6)
    finally:
        env.close()


def test_each_env_has_its_shipped_agent_and_named_policies():
    import gymnasium

    from at_suite.agents.policies import (SHIPPED_AGENTS, SHIPPED_PUSH_WAYPOINT, RandomPolicy, named_policies,
                                          resolve_model_path, shipped_agent)

    assert shipped_agent("Push") == SHIPPED_AGENTS["Push"] != SHIPPED_AGENT
    assert shipped_agent("WaypointReach") == shipped_agent(None) == SHIPPED_AGENT == SHIPPED_PUSH_WAYPOINT
    assert resolve_model_path("agent") == resolve_model_path(None) == SHIPPED_AGENT
    assert set(named_policies("Push")) == {"scripted", "random"}
    assert set(named_policies("BallValve")) == {"servo"}
    space = gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32)
    a = RandomPolicy(space, seed=3).predict(np.zeros(24))[0]
    np.testing.assert_array_equal(a, RandomPolicy(space, seed=3).predict(np.zeros(24))[0])
    assert a.shape == (2,) and a.dtype == np.float32 and np.all(np.abs(a) <= 1)
    assert RandomPolicy(space, seed=3).predict(np.zeros((5, 24)))[0].shape == (5, 2)


def test_a_model_record_names_the_file_a_spec_resolved_to():
    from at_suite.agents.checkpoints import file_sha256
    from at_suite.agents.policies import SHIPPED_AGENTS, SHIPPED_PUSH_WAYPOINT, model_record

    assert model_record("servo", "WaypointReach") is None and model_record("scripted", "Push") is None
    assert model_record("agent", "BallValve") == model_record(None) == {
        "path": str(SHIPPED_PUSH_WAYPOINT), "sha256": file_sha256(SHIPPED_PUSH_WAYPOINT), "learning": "rl-push"}
    assert model_record("clone")["learning"] == "clone" and model_record("rl")["learning"] == "rl"
    assert model_record("agent", "Push")["path"] == str(SHIPPED_AGENTS["Push"])
    with pytest.raises(PolicyLoadError, match="no such model file"):
        model_record("no/such/model.zip")


def test_a_push_model_records_and_gets_its_action_form(tmp_path):
    from at_suite.agents.policies import observation_kwargs

    model = tmp_path / "m.zip"
    model.write_bytes(b"")
    meta_path(model).write_text(json.dumps({"algorithm": "SAC", "env": "Push",
                                            "observation_kwargs": {"action_repr": "vector"}}))
    assert observation_kwargs(model, "Push") == {"action_repr": "vector"}
    meta_path(model).write_text(json.dumps({"algorithm": "SAC", "env": "Push",
                                            "observation_kwargs": {"action_repr": "polar"}}))
    with pytest.raises(PolicyLoadError, match="observation_kwargs.action_repr"):
        observation_kwargs(model, "Push")


def test_shipped_models_are_named_by_how_they_learned():
    from at_suite.agents.policies import (SHIPPED_AGENTS, SHIPPED_PAPER_WAYPOINT, SHIPPED_PUSH_WAYPOINT,
                                          SHIPPED_RL_WAYPOINT, model_meta, resolve_model_path, shipped_by_learning)
    from at_suite.agents.pushes import load_push_model

    assert resolve_model_path("clone", "WaypointReach") == SHIPPED_CLONE_WAYPOINT
    assert resolve_model_path("clone") == SHIPPED_CLONE_WAYPOINT
    assert resolve_model_path("rl", "WaypointReach") == resolve_model_path("rl", "BallValve") == SHIPPED_RL_WAYPOINT
    assert resolve_model_path("rl-paper", "WaypointDoor") == SHIPPED_PAPER_WAYPOINT
    # the best measured on the waypoint envs (docs/results.md): the servo with its learned pushes
    assert resolve_model_path("agent", "WaypointReach") == resolve_model_path("agent", "BallValve") == SHIPPED_PUSH_WAYPOINT
    assert resolve_model_path("rl", "Push") == SHIPPED_AGENTS["Push"]
    assert resolve_model_path("rl", "Navigation") == SHIPPED_AGENTS["Navigation"]
    assert resolve_model_path("rl", "SequentialReach") == SHIPPED_AGENTS["SequentialReach"]
    assert resolve_model_path("rl-push", "WaypointReach") == SHIPPED_PUSH_WAYPOINT
    for env in ("WaypointReach", "Push", "Navigation", "SequentialReach"):
        for learning, path in shipped_by_learning(env).items():
            # each shipped meta records how it learned (the paper's setting is a setting, not a way of learning)
            if path.suffix == ".json":  # a push model: its file says how it learned
                assert learning == json.loads(path.read_text())["learning"] == "rl-push" and load_push_model(path)
            else:
                assert model_meta(path).learning == learning.removesuffix("-paper")
    with pytest.raises(PolicyLoadError, match=r"^policy: no shipped 'clone' model for Push \(shipped: 'rl', and 'agent'"):
        resolve_model_path("clone", "Push")


def test_a_file_named_like_a_learning_name_is_a_model_path(tmp_path, monkeypatch):
    from at_suite.agents.policies import resolve_model_path

    monkeypatch.chdir(tmp_path)
    (tmp_path / "rl").mkdir()
    with pytest.raises(PolicyLoadError, match=r"^policy: no best_model.zip, final_model.zip"):
        resolve_model_path("rl", "Push")


def test_a_boolean_observation_argument_is_recorded_and_checked(tmp_path):
    from at_suite.agents.policies import ModelMeta

    meta = ModelMeta.parse({"env": "SequentialReach", "observation_kwargs": {"distance_sensors": True}}, tmp_path / "m")
    assert dict(meta.observation_kwargs) == {"distance_sensors": True}
    with pytest.raises(PolicyLoadError, match=r"observation_kwargs.distance_sensors: expected a string or true/false"):
        ModelMeta.parse({"env": "SequentialReach", "observation_kwargs": {"distance_sensors": 1.5}}, tmp_path / "m")


def test_the_scene_and_joint_ranges_of_a_sequential_reach_model_are_recorded_and_checked(tmp_path):
    """The fixed positions and joint ranges a policy learned come back to the env that runs it; the env's
    own checker validates them."""
    from at_suite.agents.policies import ModelMeta

    kwargs = {"distance_sensors": False, "positions": "default", "joint_ranges": None}
    meta = ModelMeta.parse({"env": "SequentialReach", "observation_kwargs": kwargs}, tmp_path / "m")
    assert dict(meta.observation_kwargs) == kwargs
    ranges = [[-1.0, 1.0]] * 7
    meta = ModelMeta.parse({"env": "SequentialReach", "observation_kwargs": {"joint_ranges": ranges}}, tmp_path / "m")
    assert dict(meta.observation_kwargs) == {"joint_ranges": ranges}
    with pytest.raises(PolicyLoadError, match=r"observation_kwargs.positions: expected null, a string"):
        ModelMeta.parse({"env": "SequentialReach", "observation_kwargs": {"positions": 3}}, tmp_path / "m")
    with pytest.raises(PolicyLoadError, match=r"observation_kwargs.positions"):
        ModelMeta.parse({"env": "SequentialReach", "observation_kwargs": {"positions": "nowhere"}}, tmp_path / "m")
    with pytest.raises(PolicyLoadError, match=r"observation_kwargs.joint_ranges"):
        ModelMeta.parse({"env": "SequentialReach", "observation_kwargs": {"joint_ranges": "wide"}}, tmp_path / "m")
