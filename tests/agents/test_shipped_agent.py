"""The shipped waypoint models: the clone with its run record, and ``agent`` (``rl-push``, the servo with its
learned pushes). Each completes every template action and WaypointReach on fixed seeds (the template seeds
100-119 of docs/results.md, where both succeed)."""

import json

import pytest

from at_suite.agents.checkpoints import file_sha256
from at_suite.agents.policies import (SHIPPED_AGENT, SHIPPED_CLONE_WAYPOINT, SHIPPED_PUSH_WAYPOINT, TrainedPolicy,
                                      load_policy, meta_path, observation_kwargs, read_meta)
from at_suite.agents.pushes import PushRecoveryPolicy
from at_suite.cli import main
from at_suite.envs.gymnasium_env import make_gymnasium_env
from at_suite.templates import list_templates, load

# every test loads a shipped model (torch) or runs whole episodes with it
pytestmark = pytest.mark.slow

RUN_KEYS = {"env", "template", "action", "policy", "episodes", "success_rate", "return_mean", "return_std",
            "per_episode"}
EPISODE_KEYS = {"success", "return", "steps", "waypoints_reached", "n_waypoints"}
# Push's template is one (theta, l) primitive its env carries out itself inside a step: no waypoint agent acts there
TEMPLATE_ACTIONS = [(name, action) for name in list_templates() if load(name).env != "Push"
                    for action in load(name).action_names]


def test_shipped_clone_has_its_run_record_and_layout():
    assert SHIPPED_CLONE_WAYPOINT.is_file() and meta_path(SHIPPED_CLONE_WAYPOINT).is_file()
    run = json.loads((SHIPPED_CLONE_WAYPOINT.parent / "run.json").read_text())
    meta = read_meta(SHIPPED_CLONE_WAYPOINT)
    assert meta["env"] == "WaypointReach" and meta["algorithm"] == "SAC" and meta["learning"] == "clone"
    assert run["config"]["env"] == "WaypointReach" and run["finished"]
    env = make_gymnasium_env("WaypointReach", **meta["observation_kwargs"])
    assert meta["observation_layout"] == env.observation_spec.to_list()
    model, name = load_policy("clone", env.observation_spec)
    assert name == "clone" and isinstance(model, TrainedPolicy)
    assert model.observation_space.shape == (env.observation_spec.size,)
    env.close()


def test_the_waypoint_agent_is_the_servo_with_its_learned_pushes():
    assert SHIPPED_AGENT == SHIPPED_PUSH_WAYPOINT
    run = json.loads((SHIPPED_AGENT.parent / "run.json").read_text())
    assert run["env"] == "WaypointReach" and run["episodes"] == 10_000 and run["stuck_states"] > 0
    assert observation_kwargs("agent", "WaypointReach") == observation_kwargs(None) == {}  # the default layout
    env = make_gymnasium_env("BallValve")
    assert run["observation_layout"] == env.observation_spec.to_list()
    for spec in ("agent", None):
        model, name = load_policy(spec, env.observation_spec, env=env)
        assert name == "agent" and isinstance(model, PushRecoveryPolicy)
    env.close()


def run_json(argv: list[str], out, policy: str = "agent") -> dict:
    assert main([*argv, "--json", str(out), "--quiet"]) == 0
    data = json.loads(out.read_text())
    assert RUN_KEYS <= set(data) and data["policy"] == policy
    if policy == "servo":  # a named policy: no model file
        assert data["model"] is None
        return data
    shipped = {"agent": SHIPPED_AGENT, "clone": SHIPPED_CLONE_WAYPOINT}[policy]  # the file it resolved to
    assert data["model"] == {"path": str(shipped), "sha256": file_sha256(shipped),
                             "learning": {"agent": "rl-push", "clone": "clone"}[policy]}
    assert all(EPISODE_KEYS <= set(ep) and isinstance(ep["success"], bool) for ep in data["per_episode"])
    return data


def assert_completed(data: dict, episodes: int) -> None:
    assert data["episodes"] == episodes and data["success_rate"] == 1.0
    for ep in data["per_episode"]:
        assert ep["success"] and ep["waypoints_reached"] == ep["n_waypoints"] > 0, ep


@pytest.mark.parametrize("template,action", TEMPLATE_ACTIONS, ids=[f"{t}:{a}" for t, a in TEMPLATE_ACTIONS])
def test_shipped_agent_completes_each_template_action(template, action, tmp_path):
    # the default policy is the shipped agent: no task-specific model anywhere; the env's own horizon
    data = run_json(["run", template, "--action", action, "--episodes", "1", "--seed", "100"], tmp_path / "r.json")
    assert (data["template"], data["action"]) == (template, action)
    assert_completed(data, episodes=1)


@pytest.mark.parametrize("template,action", TEMPLATE_ACTIONS, ids=[f"{t}:{a}" for t, a in TEMPLATE_ACTIONS])
def test_shipped_clone_completes_each_template_action(template, action, tmp_path):
    data = run_json(["run", template, "--action", action, "--policy", "clone", "--episodes", "1", "--seed", "100"],
                    tmp_path / "r.json", policy="clone")
    assert_completed(data, episodes=1)


@pytest.mark.parametrize("policy", ["agent", "clone"])
def test_shipped_models_complete_waypoint_reach(policy, tmp_path):
    # seeds 110-112 of the template seeds 100-119, where both succeed (docs/results.md)
    data = run_json(["evaluate", "--model", policy, "--env", "WaypointReach", "--episodes", "3", "--seed", "110"],
                    tmp_path / "r.json", policy=policy)
    assert data["env"] == "WaypointReach"
    assert_completed(data, episodes=3)


def test_run_horizon_sets_the_episode_length(tmp_path):
    data = run_json(["run", "ball_valve", "--action", "push_turn", "--episodes", "2", "--seed", "0", "--horizon", "20"],
                    tmp_path / "r.json")
    assert data["episodes"] == 2 and [ep["steps"] for ep in data["per_episode"]] == [20, 20]


def test_the_agent_records_the_push_that_solves_a_servo_failure(tmp_path, capsys):
    # WaypointReach seed 1072: a servo failure of the held-out set 1000-1099 that rl-push solves (docs/results.md)
    servo = run_json(["evaluate", "--model", "servo", "--env", "WaypointReach", "--episodes", "1", "--seed", "1072"],
                     tmp_path / "s.json", policy="servo")
    assert not servo["per_episode"][0]["success"] and "policy_record" not in servo["per_episode"][0]
    assert main(["evaluate", "--model", "agent", "--env", "WaypointReach", "--episodes", "1", "--seed", "1072",
                 "--workers", "1", "--json", str(tmp_path / "a.json")]) == 0
    episode = json.loads((tmp_path / "a.json").read_text())["per_episode"][0]
    pushes = episode["policy_record"]["pushes"]
    assert episode["success"] and pushes and pushes[0]["arm"] > 0, episode  # a push, not the servo's own phase
    assert f"stuck at step {pushes[0]['step']} (push {pushes[0]['arm']})" in capsys.readouterr().out
