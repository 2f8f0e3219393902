"""Fixtures of the agent tests."""

import pytest


@pytest.fixture
def run_episodes():
    """``run_episodes(task, policy, episodes, seed, **spec_kwargs)``: the episodes (and the policy's name)
    of ``policy`` on ``task`` through :class:`~at_suite.agents.parallel.EvaluationSpec`, in this process."""
    def run(task, policy, episodes, seed, **spec_kwargs):
        from at_suite.agents.evaluation import evaluate
        from at_suite.agents.parallel import EvaluationSpec

        spec = EvaluationSpec.for_task(task, policy=policy, **spec_kwargs)
        env = spec.make_env()
        try:
            policy_for, name = spec.episode_policies(env, seed=seed)
            result = evaluate(env, policy_for, episodes=episodes, seed=seed, policy_name=name, progress=False,
                              workers=1)
        finally:
            env.close()
        return result.episodes, name
    return run


@pytest.fixture(scope="module")
def reach():
    """A one-waypoint WaypointReach of 40 steps (the gymnasium adapter), shared by a test module."""
    from at_suite.envs.gymnasium_env import make_gymnasium_env

    env = make_gymnasium_env("WaypointReach", n_waypoints=1, horizon=40)
    yield env
    env.close()
