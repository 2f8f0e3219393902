"""Weight interpolation (``at_suite.agents.interpolation``, ``at-suite interpolate``): the weights on the
line between two models, the unit it writes (zip, meta with both sources, manifest), and the refusals."""

from __future__ import annotations

import io
import json
import math
import shutil
import zipfile
from pathlib import Path

import pytest
import torch

from at_suite.agents.checkpoints import file_sha256, read_unit
from at_suite.agents.interpolation import InterpolationError, interpolate_models, interpolate_weights
from at_suite.agents.policies import (SHIPPED_CLONE_WAYPOINT, SHIPPED_RL_WAYPOINT_BASE, load_policy, meta_path, observation_kwargs,
                                      read_meta, zip_weights)
from at_suite.cli import main

from at_suite.errors import ConfigError

BASE = SHIPPED_RL_WAYPOINT_BASE


def _rewrite_weights(src: Path, dst: Path, state: dict) -> Path:
    buffer = io.BytesIO()
    torch.save(state, buffer)
    with zipfile.ZipFile(src) as a, zipfile.ZipFile(dst, "w") as b:
        for entry in a.namelist():
            b.writestr(entry, buffer.getvalue() if entry == "policy.pth" else a.read(entry))
    shutil.copy(meta_path(src), meta_path(dst))
    return dst


@pytest.fixture(scope="module")
def tuned(tmp_path_factory) -> Path:
    """The shipped ``rl`` model's base with every weight moved by seeded noise: a stand-in for its fine-tune."""
    g = torch.Generator().manual_seed(0)
    state = {k: v + 0.01 * torch.randn(v.shape, generator=g) if v.is_floating_point() else v
             for k, v in zip_weights(SHIPPED_RL_WAYPOINT_BASE).items()}
    return _rewrite_weights(SHIPPED_RL_WAYPOINT_BASE, tmp_path_factory.mktemp("tuned") / "tuned.zip", state)


def test_interpolate_weights_is_the_line_between_the_two():
    a = {"w": torch.tensor([0.0, 2.0]), "n": torch.tensor(3)}
    b = {"w": torch.tensor([4.0, -2.0]), "n": torch.tensor(5)}
    assert torch.equal(interpolate_weights(a, b, 0.0)["w"], a["w"])
    assert torch.equal(interpolate_weights(a, b, 1.0)["w"], b["w"])
    mid = interpolate_weights(a, b, 0.25)
    assert torch.allclose(mid["w"], torch.tensor([1.0, 1.0])) and int(mid["n"]) == 5  # counters: tuned's


@pytest.mark.parametrize("alpha", [-0.1, 1.5, math.nan, math.inf, True, "0.5"])
def test_alpha_outside_zero_one_is_refused(alpha):
    with pytest.raises(InterpolationError, match=r"^alpha: expected a number in \[0, 1\]"):
        interpolate_weights({"w": torch.zeros(1)}, {"w": torch.ones(1)}, alpha)


def test_different_networks_are_refused_by_tensor():
    with pytest.raises(InterpolationError, match=r"tensors \['b'\] only in the base$"):
        interpolate_weights({"w": torch.zeros(1), "b": torch.zeros(1)}, {"w": torch.zeros(1)}, 0.5)
    with pytest.raises(InterpolationError, match=r"w is \(2,\) torch.float32, the base's \(1,\)"):
        interpolate_weights({"w": torch.zeros(1)}, {"w": torch.zeros(2)}, 0.5)


def test_the_interpolated_unit_records_both_sources_and_loads(tuned, tmp_path):
    out = interpolate_models(BASE, tuned, 0.5, tmp_path / "mix.zip")
    base_w, tuned_w, mixed = zip_weights(SHIPPED_RL_WAYPOINT_BASE), zip_weights(tuned), zip_weights(out)
    assert mixed.keys() == base_w.keys()
    for k in mixed:
        assert torch.allclose(mixed[k], 0.5 * (base_w[k] + tuned_w[k]), atol=1e-7)
    unit = read_unit(out)
    assert unit is not None
    unit.verify()  # the manifest seals the zip
    meta = read_meta(out)
    record = meta["interpolation"]
    assert record["alpha"] == 0.5 and meta["learning"] == "rl" and meta["goal_conditioned"]
    assert record["base"] == {"file": SHIPPED_RL_WAYPOINT_BASE.name, "sha256": file_sha256(SHIPPED_RL_WAYPOINT_BASE),
                              "num_timesteps": 280_000}
    assert record["tuned"]["sha256"] == file_sha256(tuned)
    with zipfile.ZipFile(out) as z, zipfile.ZipFile(tuned) as t:
        assert sorted(z.namelist()) == sorted(t.namelist())  # tuned's optimiser states stay: sb3's load reads it
        assert json.loads(z.read("data"))["num_timesteps"] == json.loads(t.read("data"))["num_timesteps"]
    from stable_baselines3 import SAC

    loaded = SAC.load(out, device="cpu",  # our own file (sb3 unpickles); no env: no HER buffer
                      custom_objects={"replay_buffer_class": None, "replay_buffer_kwargs": {}})
    assert torch.equal(loaded.policy.state_dict()["actor.mu.weight"], mixed["actor.mu.weight"])


def test_alpha_zero_acts_as_the_base(tuned, tmp_path):
    import numpy as np

    from at_suite.envs.gymnasium_env import make_gymnasium_env

    out = interpolate_models(SHIPPED_RL_WAYPOINT_BASE, tuned, 0.0, tmp_path / "zero.zip")
    env = make_gymnasium_env("WaypointReach", **observation_kwargs(str(out), "WaypointReach"))
    try:
        obs, _ = env.reset(seed=3)
        base, _ = load_policy(str(BASE), env.observation_spec, env=env)
        zero, _ = load_policy(str(out), env.observation_spec, env=env)
        noisy, _ = load_policy(str(tuned), env.observation_spec, env=env)
        a, b, c = (p.predict(obs, deterministic=True)[0] for p in (base, zero, noisy))
    finally:
        env.close()
    assert np.array_equal(a, b) and not np.allclose(a, c)


def test_models_of_different_kinds_or_paths_are_refused(tuned, tmp_path):
    with pytest.raises(InterpolationError, match=r"^tuned: its (observation_layout|learning|goal_conditioned)"):
        interpolate_models(SHIPPED_CLONE_WAYPOINT, tuned, 0.5, tmp_path / "x.zip")  # the clone and an RL model
    with pytest.raises(InterpolationError, match="^out: .* is one of the two models"):
        interpolate_models(BASE, tuned, 0.5, tuned)
    with pytest.raises(InterpolationError, match=r"^out: expected a \.zip path"):
        interpolate_models(BASE, tuned, 0.5, tmp_path / "x.pt")
    with pytest.raises(InterpolationError, match="^tuned: no such model file"):
        interpolate_models(BASE, tmp_path / "missing.zip", 0.5, tmp_path / "x.zip")
    with pytest.raises(InterpolationError, match="^tuned: .* is the base itself"):
        interpolate_models(BASE, BASE, 0.5, tmp_path / "x.zip")
    with pytest.raises(InterpolationError, match="^base: .* is itself an interpolation"):
        interpolate_models("rl", tuned, 0.5, tmp_path / "x.zip")  # the shipped rl
    assert issubclass(InterpolationError, ConfigError)
    assert not (tmp_path / "x.zip").exists()


def test_an_existing_output_is_replaced_only_when_asked(tuned, tmp_path):
    out = interpolate_models(BASE, tuned, 0.25, tmp_path / "mix.zip")
    stale = out.with_name("mix.replay_buffer.pkl")
    stale.write_bytes(b"not this unit's")
    with pytest.raises(InterpolationError, match="^out: .* exists"):
        interpolate_models(BASE, tuned, 0.75, out)
    assert read_meta(out)["interpolation"]["alpha"] == 0.25
    interpolate_models(BASE, tuned, 0.75, out, overwrite=True)
    assert read_meta(out)["interpolation"]["alpha"] == 0.75 and not stale.exists()
    read_unit(out).verify()
    assert not list(tmp_path.glob(".*.tmp.zip"))


def test_cli_interpolate(tuned, tmp_path, capsys):
    out = tmp_path / "cli.zip"
    assert main(["interpolate", str(BASE), str(tuned), "--alpha", "0.25", "--out", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    assert read_meta(out)["interpolation"]["alpha"] == 0.25
    assert main(["interpolate", str(BASE), str(tuned), "--alpha", "2", "--out", str(out)]) == 2
    assert "--alpha" in capsys.readouterr().err
    assert main(["interpolate", str(BASE), str(tuned), "--alpha", "0.5", "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["interpolate", str(BASE), str(tuned), "--alpha", "0.5", "--out", str(out), "--force"]) == 0
    assert main(["interpolate", "clone", str(tuned), "--alpha", "0.5", "--out", str(tmp_path / "y.zip")]) == 2
    assert capsys.readouterr().err.startswith("at-suite interpolate: tuned: its ")
    # the waypoint envs' agent is a push model (the servo and its pushes): no network to interpolate
    assert main(["interpolate", "agent", str(tuned), "--alpha", "0.5", "--out", str(tmp_path / "y.zip")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("at-suite interpolate: base: 'agent' is ") and "a push model" in err, err
