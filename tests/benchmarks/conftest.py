"""Loading a benchmark script (``benchmarks/NAME.py``, not a package) as a module."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def load_benchmark():
    """``load(name)``: ``benchmarks/<name>.py`` executed as module ``name``, registered in ``sys.modules``
    while the session runs (its dataclasses look their module up)."""
    loaded: list[str] = []

    def load(name: str):
        spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
        loaded.append(name)
        return module

    yield load
    for name in loaded:
        sys.modules.pop(name, None)


@pytest.fixture(scope="session")
def reference_episodes():
    """``run(policy, seed, episodes, **spec)``: at-suite's own evaluation of ``policy`` on WaypointReach
    (``spec``: :meth:`~at_suite.agents.parallel.EvaluationSpec.for_task`'s keywords), its episode results:
    what a benchmark's rows are checked against."""
    from at_suite.agents.evaluation import evaluate
    from at_suite.agents.parallel import EvaluationSpec

    def run(policy: str, seed: int, episodes: int, **spec_kwargs):
        spec = EvaluationSpec.for_task("WaypointReach", policy=policy, **spec_kwargs)
        env = spec.make_env()
        try:
            actor, _ = spec.episode_policies(env, seed=seed)
            result = evaluate(env, actor, episodes=episodes, seed=seed, policy_name=policy, progress=False,
                              workers=1, spec=spec)
        finally:
            env.close()
        return result.episodes

    return run
