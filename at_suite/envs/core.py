"""What every at_suite environment shares, with an arm or without: argument checks, seeding, the step's
success / termination / truncation bookkeeping, the flat observation contract and rendering.

:class:`CoreMixin` goes first among the bases of an environment, before robosuite's class
(``class ArmEnv(CoreMixin, ManipulationEnv)``; a task with no arm: ``(CoreMixin, MujocoEnv)``).
"""

from __future__ import annotations

import inspect
from collections import OrderedDict
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
from robosuite.environments.base import REGISTERED_ENVS

from ..errors import ATSuiteError
from ..templates.success import next_success
from .arguments import EnvConfigError, check_flag, check_positive, check_positive_int, check_range

if TYPE_CHECKING:
    from ..templates.success import TaskStateKey
    from .observation import ObservationSpec

__all__ = ["CoreMixin", "EnvConfigError", "ActionError", "check_range", "unregister", "ASSETS"]

ASSETS = Path(__file__).resolve().parent / "assets"
"""Folder of the environments' MJCF files (package data)."""


class ActionError(ATSuiteError, ValueError):
    """An action the env refuses before it touches the simulation (names ``action``)."""


def unregister(cls: type) -> type:
    """Remove an intermediate base class from robosuite's registry (its metaclass adds every subclass by
    its bare class name, so a base must neither stay listed nor share a stock robosuite env's name)."""
    REGISTERED_ENVS.pop(cls.__name__, None)
    return cls


class _ArgumentsChecked(Exception):
    """Raised by :meth:`CoreMixin.__init__` in place of building the simulation (see :meth:`check_arguments`)."""


class CoreMixin:
    """Shared behaviour of every at_suite environment (a mixin placed before robosuite's env class).

    The constructors of an at_suite env check and store their own arguments, then call their base's;
    this one checks what is left against robosuite's constructor and only then lets robosuite build the
    simulation. :meth:`check_arguments` runs that chain without the last step.

    A subclass provides :attr:`observation_spec_flat` and ``_get_observations`` (with the flat vector
    under :data:`~at_suite.envs.observation.OBS_KEY`), :meth:`_step_task` (the step's reward and info),
    ``_check_success`` and, optionally, :meth:`task_state` and :meth:`reset_info`.

    ``terminate_on_success``: the episode terminates when the task succeeds and :meth:`_success_is_final`
    says the success is final (always, unless a subclass says otherwise; else it runs to the horizon).
    Success latches (while :attr:`success_latches`, the default): once reached in an episode,
    ``info["is_success"]`` stays True; otherwise it is the success check of each step.
    ``horizon``: the episode length in control steps, a positive integer (default
    :attr:`DEFAULT_HORIZON`); it only ever truncates. ``use_camera_obs``: not supported (render with
    :meth:`render_frame`). The remaining keyword arguments go to robosuite's constructor; a name it
    does not take is an error, and its ``control_freq`` must be a finite number > 0. Each argument is
    checked with :mod:`~at_suite.envs.arguments`.

    :meth:`step` refuses an action of the wrong size or with a non-finite value (:class:`ActionError`)
    before it touches the simulation; the episode goes on with the next valid action.
    """

    DEFAULT_HORIZON: int = 500
    """Episode length (control steps) when ``horizon`` is not given."""

    POLICY_ARGUMENTS: Mapping[str, str] = {}
    """The constructor arguments, with their defaults, that decide the observation layout and the action
    space a policy reads and writes: a trained model records their values (its meta's
    ``observation_kwargs``), and an env built for it is given them."""

    TASK_STATE_KEYS: Mapping[str, TaskStateKey] = {}
    """The keys :meth:`task_state` returns, exactly, each with its unit, meaning and physical range; a
    template's ``success`` may name them (the loader checks it against this declaration)."""

    TEMPLATE_SUCCESS: bool = False
    """Whether the env takes the ``success`` a template action states (else a template with one is refused
    when it loads)."""

    success_latches: bool = True
    """Whether success, once met in an episode, stays (else ``is_success`` is each step's check)."""

    frame_hook: Callable[[], None] | None = None
    """Set by a video recorder: an env whose one step spans many control steps (``Push``'s whole push)
    calls it every :attr:`frame_hook_every` control steps inside the step, so that the video shows the
    motion. Other envs leave it alone (the recorder renders after each step)."""
    frame_hook_every: int = 4

    _arguments_only = False  # set on the throwaway instance of check_arguments()

    def __init__(self, *, terminate_on_success: bool = False, horizon: int | None = None,
                 use_camera_obs: bool = False, **robosuite_kwargs: Any) -> None:
        robosuite_init = super().__init__
        accepted = set(inspect.signature(robosuite_init).parameters) - {"self"}
        unknown = sorted(set(robosuite_kwargs) - accepted)
        if unknown:
            raise EnvConfigError(f"{unknown[0]}: unknown argument of {type(self).__name__}")
        if use_camera_obs:
            raise EnvConfigError("use_camera_obs: camera observations are not supported; render with env.render_frame()")
        self.terminate_on_success = check_flag("terminate_on_success", terminate_on_success)
        horizon = check_positive_int("horizon", horizon if horizon is not None else self.DEFAULT_HORIZON,
                                     "control steps")
        if "control_freq" in robosuite_kwargs:
            check_positive("control_freq", robosuite_kwargs["control_freq"], "Hz")
        self.terminated = False
        self._success = False
        if self._arguments_only:
            raise _ArgumentsChecked
        if "use_camera_obs" in accepted:  # robosuite's RobotEnv and below; its MujocoEnv has no cameras
            robosuite_kwargs["use_camera_obs"] = False
        robosuite_init(horizon=horizon, **robosuite_kwargs)

    @classmethod
    def check_arguments(cls, kwargs: Mapping[str, Any]) -> None:
        """Run the checks of ``cls(**kwargs)`` without building a simulation.

        The constructor chain runs on a throwaway instance and stops where robosuite would build the
        model, so the checks are exactly the constructor's. Raises what the constructor would
        (:class:`EnvConfigError` naming the first invalid argument).
        """
        env = cls.__new__(cls)
        env._arguments_only = True
        try:
            env.__init__(**kwargs)
        except _ArgumentsChecked:
            return
        raise AssertionError(f"{cls.__name__}.__init__ does not reach CoreMixin.__init__")  # pragma: no cover

    # -- raw MuJoCo access -------------------------------------------------------------------------
    @property
    def mj_model(self) -> mujoco.MjModel:
        """The raw MuJoCo model of the loaded simulation."""
        return self.sim.model._model

    @property
    def mj_data(self) -> mujoco.MjData:
        """The raw MuJoCo data of the loaded simulation."""
        return self.sim.data._data

    # -- observation -----------------------------------------------------------------------------
    @property
    def observation_spec_flat(self) -> ObservationSpec:
        """Layout of the flat observation ``obs[OBS_KEY]``."""
        raise NotImplementedError

    def _setup_observables(self) -> OrderedDict:
        """No robosuite observables: the observation is computed once per control step instead."""
        return OrderedDict()

    def _update_observables(self, force: bool = False) -> None:
        """Skipped every physics substep; ``_get_observations`` computes the observation."""

    # -- reset -----------------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> OrderedDict:
        """Reset; a ``seed`` reseeds ``self.rng`` in place (robot noise and object placement use it)."""
        if seed is not None:
            self.rng.bit_generator.state = np.random.default_rng(seed).bit_generator.state
        return super().reset()

    def _reset_internal(self) -> None:
        super()._reset_internal()
        self.terminated = False
        self._success = False
        self._action_size = len(self.action_spec[0])

    def reset_info(self) -> dict[str, Any]:
        """``info`` of a fresh episode, as the gymnasium adapter's ``reset`` returns it."""
        return {"is_success": False, **self.task_state()}

    # -- step ------------------------------------------------------------------------------------
    def step(self, action: np.ndarray) -> tuple[OrderedDict, float, bool, dict]:
        """One control step (robosuite's), after :meth:`check_action`: an action with the wrong size or a
        non-finite value raises :class:`ActionError` and leaves the episode as it was, to go on."""
        self.check_action(action)
        return super().step(action)

    def check_action(self, action: np.ndarray) -> None:
        """:class:`ActionError` unless ``action`` is a flat vector of the action size, every value finite."""
        try:
            a = np.asarray(action, dtype=float)
        except (TypeError, ValueError):
            raise ActionError(f"action: expected {self._action_size} numbers, got {action!r}") from None
        if a.shape != (self._action_size,):
            raise ActionError(f"action: expected {self._action_size} values, got shape {a.shape}")
        finite = np.isfinite(a)
        if not finite.all():
            bad = np.flatnonzero(~finite)
            where = f"index {bad[0]}" if len(bad) == 1 else f"indices {', '.join(map(str, bad))}"
            raise ActionError(f"action: non-finite value at {where} ({', '.join(str(v) for v in a[bad])}); "
                              "the step was not taken")

    def _step_task(self, action: np.ndarray) -> tuple[float, dict[str, Any]]:
        """After the step's physics: the reward and the task's ``info`` entries, each computed once,
        and any task bookkeeping (the success check runs after it)."""
        raise NotImplementedError

    def task_state(self) -> dict[str, float]:
        """Task-object state for ``info`` and evaluation (never part of the observation); its keys are
        :attr:`TASK_STATE_KEYS`."""
        return {}

    def _success_is_final(self) -> bool:
        """Whether a success now may end the episode under ``terminate_on_success`` (always here; a success
        that does not latch can be lost by the steps still to come, see the waypoint envs)."""
        return True

    def success_report(self) -> dict[str, Any]:
        """Which success the env checks, for a run's record: ``{"source": "env"}``, its default."""
        return {"source": "env"}

    # -- task identity (what an evaluation record names) -----------------------------------------
    template_name: str | None = None
    """Name of the template the task executes (None: the task has none)."""
    action_name: str | None = None
    """Name of the template action the task executes (None: the task has none)."""

    def waypoint_labels(self) -> tuple[str, ...]:
        """Labels of this episode's waypoints (none for a task without waypoints)."""
        return ()

    # -- episode metrics (what an evaluation records beyond success and return) ------------------
    @staticmethod
    def episode_metrics(infos: list[dict[str, Any]]) -> dict[str, float]:
        """An episode's task metrics from its steps' ``info``, in order (pure; none by default)."""
        return {}

    @staticmethod
    def summarise_metrics(per_episode: list[dict[str, float]], successes: list[bool]) -> dict[str, float]:
        """The summary over episodes of their :meth:`episode_metrics` and successes (pure; none by default)."""
        return {}

    metric_formats: Mapping[str, tuple] = {}
    """How a metric prints (``at-suite evaluate``): key -> ``(label, format spec[, scale[, unit]])``; a key
    not named here prints as its name (a ``*_rate`` as a percentage); the spec ``"flag"`` prints a 0/1
    outcome as its label when 1 and leaves it out when 0."""

    def _post_action(self, action: np.ndarray) -> tuple[float, bool, dict]:
        reward, info = self._step_task(action)
        horizon_done = self.timestep >= self.horizon and not self.ignore_done
        self._success = next_success(self._check_success(), self._success, self.success_latches)
        self.terminated = self._success and self.terminate_on_success and self._success_is_final()
        self.done = bool(horizon_done or self.terminated)
        info = {
            **info,
            "is_success": self._success,
            "terminated": self.terminated,
            "truncated": bool(horizon_done and not self.terminated),
            **self.task_state(),
        }
        return reward, self.done, info

    # -- rendering -------------------------------------------------------------------------------
    def render_frame(self, width: int = 256, height: int = 256, camera: str = "frontview") -> np.ndarray:
        """RGB frame (H, W, 3, uint8) rendered offscreen; needs ``has_offscreen_renderer=True``."""
        if not self.has_offscreen_renderer:
            raise EnvConfigError("has_offscreen_renderer: pass has_offscreen_renderer=True to render frames")
        img = self.sim.render(width=width, height=height, camera_name=camera)
        return np.ascontiguousarray(img[::-1])
