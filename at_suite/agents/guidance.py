"""Servo-guided off-policy learning: the guide acts, the actor clones it, then (optionally) SAC takes over.

An off-policy algorithm (SAC, TD3) learns from whatever fills its replay buffer. By default its first
``learning_starts`` steps act uniformly at random: on a 7-D pose-reaching task random actions almost
never hold the end effector within 2 cm and 5 deg of a goal, so the critic sees little of the reward's
sharp peak. :class:`GuidedSAC` and :class:`GuidedTD3` choose their first ``guide.steps`` transitions
with a *behaviour policy* (the scripted :class:`~at_suite.agents.servo.ServoPolicy`, which reads the
same observation) plus Gaussian noise of standard deviation ``guide.noise`` in action units, clipped
to the action bounds. They are ordinary transitions with the env's own rewards; gradient steps still
start at ``learning_starts``. The options are those of :class:`~at_suite.agents.config.GuideConfig`.

The actor, three ways (``bc_learning_rate``, ``advantage_beta``):

* no cloning (``bc_learning_rate: 0``): the algorithm's own actor loss on the guided data. The actor
  chases the critic's errors on actions the data never tried (the extrapolation problem of offline
  RL), which drives the arm away from the goals.
* cloning (``bc_learning_rate > 0``): while the guide acts, the actor learns *only* by cloning (its
  own Adam at that rate, one step per gradient step, a batch of guided transitions: the
  log-likelihood of their actions for SAC's stochastic actor, their squared error for TD3's). The
  algorithm's own actor step runs at learning rate 0, so the critic's TD targets query actions near
  the data and the critic is calibrated on the clone's behaviour. After ``steps`` the learner's own
  policy acts and its actor follows the algorithm's loss plus TD3+BC's cloning term
  ``(mean |Q| / bc_alpha) * MSE(mean action, guided action)`` in the same step, at
  ``actor_learning_rate`` if set. A small ``bc_alpha`` keeps the actor near the guide, where the
  critic's values are backed by data; a large one lets it chase the critic's over-valued actions.
  With ``q_filter`` the term counts only the samples where the critic values the guide's action above
  the actor's (:func:`q_filter_mask`): where the guide fails (a wrist driven into its limit) and the
  actor found better, the term lets it go. An actor that ascends the critic sits near a maximum of
  ``Q(s, .)``, so the filter may keep few samples (``train/q_filter_kept`` logs the fraction).
* advantage-weighted cloning (``advantage_beta > 0``, AWAC): every stored action is cloned with weight
  ``exp(beta A / std A)``, ``A = Q(s, a) - Q(s, mean action)``, clipped at 20; the actor never
  follows the algorithm's loss.

With cloning, SAC's entropy tuner never runs: while the actor only clones it ignores the entropy
coefficient, which would grow without bound; once the learner acts, the clone's entropy is far below
the tuner's target, which would raise the coefficient quickly. The coefficient stays the one the
critic learned with.

What cloning imitates (``labels``): by default the guided transitions' own actions (``stored``:
noise included), read from the guided rows of the replay buffer while they are there (until it
wraps); with ``labels: guide`` the guide's noise-free action at every stored observation, the
learner's own states included, so the clone learns what to do where it goes itself (DAgger), and
the TD3+BC term pulls towards the guide there too. With ``after: clone`` the actor keeps cloning
alone once the learner acts (DAgger proper); the critic still learns.

The saved model is a plain zip of the base algorithm (``SAC.load`` reads it): the guide, the behaviour
policy and the cloning optimiser are not saved with it. To continue a guided run, pass them to
``load`` again: ``GuidedSAC.load(path, env=venv, guide=..., behaviour_policy=..., guide_seed=...)``.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
import torch as th
from stable_baselines3 import SAC, TD3

from .config import GuideConfig
from .exploration import ExplorationMixin
from .overlap import OverlapMixin
from .warm_start import CriticWarmupMixin

__all__ = ["BehaviourPolicy", "Guidance", "GuidedMixin", "GuidedSAC", "GuidedTD3", "q_filter_mask"]

_ACTION_CLIP = 0.999
"""Cloned actions are clipped inside (-1, 1): the servo's gripper command is exactly +-1, where the
tanh-squashed likelihood is unbounded."""
_MAX_WEIGHT = 20.0

BehaviourPolicy = Callable[[np.ndarray], np.ndarray]
"""A batch of observations -> a batch of actions in the action space's units."""


class Guidance:
    """The guide's part of an off-policy learner ``model``: guided actions, cloning, the TD3+BC term and
    the learning rates it holds. Built by :class:`GuidedMixin`; ``config.steps`` must be > 0.

    :param model: the learner (a :class:`GuidedMixin` algorithm, set up: it has its replay buffer and actor)
    :param config: the guide's options
    :param behaviour_policy: the guide
    :param seed: seed of the guide's noise and of the cloning batches
    """

    def __init__(self, model: Any, config: GuideConfig, behaviour_policy: BehaviourPolicy,
                 seed: int | None = None) -> None:
        self.model = model
        self.config = config
        self.behaviour_policy = behaviour_policy
        self.rng = np.random.default_rng(seed)
        self.bc_optimizer: Any = None
        self.buffer_origin = 0
        """The step count at the replay buffer's first row (a run resumed without its buffer starts one afresh)."""
        self.reset_buffer_origin()

    def reset_buffer_origin(self) -> None:
        """Recount :attr:`buffer_origin` from the model's step count and its replay buffer's fill."""
        model = self.model
        rb = model.replay_buffer
        self.buffer_origin = int(model.num_timesteps - (rb.pos if not rb.full else 0) * model.n_envs)

    # -------------------------------------------------------------------------------- phases

    @property
    def guiding(self) -> bool:
        """The guide chooses the actions (the step count is below ``steps``)."""
        return self.model.num_timesteps < self.config.steps

    @property
    def cloning(self) -> bool:
        return self.config.bc_learning_rate > 0

    @property
    def actor_clones_only(self) -> bool:
        """The actor learns by cloning alone: AWAC, ``after: clone``, or plain cloning while the guide acts."""
        c = self.config
        return self.cloning and (c.advantage_beta > 0 or c.after == "clone" or self.guiding)

    @property
    def finetuning(self) -> bool:
        """The actor follows the algorithm's loss plus the TD3+BC term (cloning, after the guide)."""
        return self.cloning and not self.actor_clones_only

    # -------------------------------------------------------------------------------- hooks

    def action(self, n_envs: int) -> tuple[np.ndarray, np.ndarray]:
        """The guide's (noisy, clipped) action at the model's last observation, and its scaled form."""
        model = self.model
        action = np.asarray(self.behaviour_policy(model._last_obs), dtype=np.float32).reshape(n_envs, -1)
        if self.config.noise > 0:
            action = action + self.rng.normal(0.0, self.config.noise, size=action.shape)
        low, high = model.action_space.low, model.action_space.high
        action = np.clip(action, low, high).astype(model.action_space.dtype)
        return action, model.policy.scale_action(action)

    def after_gradient_steps(self, gradient_steps: int, batch_size: int) -> None:
        """The cloning steps that follow the algorithm's ``gradient_steps`` (one each)."""
        if self.actor_clones_only:
            for _ in range(max(gradient_steps, 0)):
                self.clone_step(batch_size)

    def before_actor_step(self) -> None:
        """Before each step of the actor's optimiser: add the TD3+BC gradient while fine-tuning."""
        if self.finetuning:
            self.td3bc_gradient(self.model.batch_size)

    def hold_learning_rates(self) -> None:
        """After the algorithm set its learning rates: the actor's and the entropy tuner's, with cloning."""
        model = self.model
        if not self.cloning:
            return
        if self.actor_clones_only:  # the actor is not following the algorithm's loss
            _set_learning_rate(model.actor.optimizer, 0.0)
        elif self.config.actor_learning_rate > 0:
            _set_learning_rate(model.actor.optimizer, self.config.actor_learning_rate)
        if getattr(model, "ent_coef_optimizer", None) is not None:  # SAC's entropy tuner never runs
            _set_learning_rate(model.ent_coef_optimizer, 0.0)

    # -------------------------------------------------------------------------------- cloning

    def filled_rows(self) -> int:
        rb = self.model.replay_buffer
        return rb.buffer_size if rb.full else rb.pos

    def clone_rows(self) -> int:
        """Replay-buffer rows (one transition per env each) that cloning reads, from the first: every
        filled row when the guide labels them, else the rows that hold guided transitions."""
        rb = self.model.replay_buffer
        if self.config.labels == "guide":
            return self.filled_rows()
        if rb.full:  # wrapped: the oldest rows, the guided ones, are being overwritten
            return 0
        guided_after_origin = max(0, self.config.steps - self.buffer_origin)
        return min(-(-guided_after_origin // self.model.n_envs), rb.pos)

    def batch(self, rows: int, batch_size: int) -> tuple[Any, Any]:
        """Observations and (scaled) cloning targets of ``batch_size`` transitions from the first
        ``rows`` rows: their stored actions, or the guide's action at each observation."""
        model = self.model
        rb = model.replay_buffer
        i = self.rng.integers(0, rows, size=batch_size)
        j = self.rng.integers(0, rb.n_envs, size=batch_size)
        obs = rb.observations[i, j]
        if self.config.labels == "guide":
            low, high = model.action_space.low, model.action_space.high
            actions = model.policy.scale_action(np.clip(np.asarray(self.behaviour_policy(obs)), low, high))
            actions = actions.astype(np.float32)
        else:
            actions = rb.actions[i, j]
        return th.as_tensor(obs, device=model.device), th.as_tensor(actions, device=model.device)

    def clone_step(self, batch_size: int) -> None:
        """One step of the cloning optimiser (``bc_learning_rate``) on a batch; advantage-weighted with
        ``advantage_beta > 0``."""
        model = self.model
        weighted = self.config.advantage_beta > 0
        rows = self.filled_rows() if weighted else self.clone_rows()
        if rows == 0:
            return
        if self.bc_optimizer is None:
            self.bc_optimizer = th.optim.Adam(model.actor.parameters(), lr=self.config.bc_learning_rate)
        obs, actions = self.batch(rows, batch_size)
        actions = actions.clamp(-_ACTION_CLIP, _ACTION_CLIP)
        model.policy.set_training_mode(True)
        weights = self.advantage_weights(obs, actions) if weighted else None
        actor = model.actor
        if hasattr(actor, "action_dist"):  # stochastic actor (SAC): log-likelihood of the actions
            mean, log_std, kwargs = actor.get_action_dist_params(obs)
            dist = actor.action_dist.proba_distribution(mean, log_std, **kwargs)
            per_sample = -dist.log_prob(actions)
        else:  # deterministic actor (TD3)
            per_sample = ((actor(obs) - actions) ** 2).sum(dim=1)
        loss = (per_sample * weights).mean() if weights is not None else per_sample.mean()
        self.bc_optimizer.zero_grad()
        loss.backward()
        self.bc_optimizer.step()
        model.logger.record("train/bc_loss", float(loss.item()))

    def advantage_weights(self, obs: Any, actions: Any) -> Any:
        """AWAC weights exp(beta A / std A), A = Q(s, a) - Q(s, mean action), clipped at 20."""
        model = self.model
        with th.no_grad():
            q_data = th.min(th.cat(model.critic(obs, actions), dim=1), dim=1).values
            mean_action = model.policy._predict(obs, deterministic=True)
            q_pi = th.min(th.cat(model.critic(obs, mean_action), dim=1), dim=1).values
            adv = q_data - q_pi
            w = th.exp(self.config.advantage_beta * adv / (adv.std() + 1e-6)).clamp(max=_MAX_WEIGHT)
            model.logger.record("train/awac_weight_mean", float(w.mean().item()))
        return w

    def td3bc_gradient(self, batch_size: int) -> None:
        """Add the gradient of (mean |Q| / bc_alpha) * MSE(mean action, guided action) to the actor's."""
        model = self.model
        rows = self.clone_rows()
        if rows == 0:
            return
        obs, target = self.batch(rows, batch_size)
        mean_action = model.policy._predict(obs, deterministic=True)
        with th.no_grad():
            q_pi = th.min(th.cat(model.critic(obs, mean_action), dim=1), dim=1).values
            q_scale = q_pi.abs().mean()
            if self.config.q_filter:
                q_guide = th.min(th.cat(model.critic(obs, target), dim=1), dim=1).values
                keep = q_filter_mask(q_guide, q_pi)
                model.logger.record_mean("train/q_filter_kept", float(keep.mean().item()))
            else:
                keep = None
        per_sample = ((mean_action - target) ** 2).mean(dim=1)
        # filtered: the batch mean with the dropped samples as zeros, so the pull weakens with the kept fraction
        loss = (per_sample * keep).mean() if keep is not None else per_sample.mean()
        (q_scale / self.config.bc_alpha * loss).backward()
        model.logger.record_mean("train/td3bc_mse", float(per_sample.mean().item()))  # unfiltered: comparable across runs


def q_filter_mask(q_guide: Any, q_actor: Any) -> Any:
    """1.0 where the critic values the guide's action above the actor's (the samples the filtered
    TD3+BC term clones), else 0.0; ties count as the actor's."""
    return (q_guide > q_actor).to(q_guide.dtype)


def _set_learning_rate(optimizer: Any, lr: float) -> None:
    for group in optimizer.param_groups:
        group["lr"] = lr


class GuidedMixin:
    """Mixin for an off-policy sb3 algorithm: its first ``guide.steps`` transitions act with a
    behaviour policy, and its actor may clone it (:class:`Guidance`, the module docstring).

    :param guide: the guide's options; ``None`` or ``steps: 0``: the plain algorithm
    :param behaviour_policy: the guide, a batch of observations -> a batch of actions in the action
        space's units (needed when ``guide.steps > 0``)
    :param guide_seed: seed of the guide's noise and of the cloning batches

    None of the three is saved; ``cls.load(path, env=..., guide=..., behaviour_policy=...,
    guide_seed=...)`` sets them again. The guidance state (:attr:`guidance`, a :class:`Guidance`, or
    ``None``) is built in ``_setup_model``, which construction and ``load`` both run;
    :meth:`load_replay_buffer` recounts its buffer origin.
    """

    def __init__(self, *args: Any, guide: GuideConfig | None = None, behaviour_policy: BehaviourPolicy | None = None,
                 guide_seed: int | None = None, **kwargs: Any) -> None:
        self.guide = guide
        self.behaviour_policy = behaviour_policy
        self.guide_seed = guide_seed
        self.guidance: Guidance | None = None
        super().__init__(*args, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        self.guidance = None
        if self.guide is None or self.guide.steps == 0:
            return
        if self.behaviour_policy is None:
            raise ValueError("behaviour_policy: guide.steps > 0 needs a behaviour policy")
        guidance = self.guidance = Guidance(self, self.guide, self.behaviour_policy, self.guide_seed)
        # the TD3+BC term joins the algorithm's own actor step (a plain function: the optimiser still copies)
        self.actor.optimizer.register_step_pre_hook(lambda optimizer, args, kwargs: guidance.before_actor_step())

    def load_replay_buffer(self, *args: Any, **kwargs: Any) -> None:
        super().load_replay_buffer(*args, **kwargs)
        if self.guidance is not None:
            self.guidance.reset_buffer_origin()

    def _sample_action(self, learning_starts: int, action_noise: Any = None, n_envs: int = 1):
        if self.guidance is None or not self.guidance.guiding:
            return super()._sample_action(learning_starts, action_noise, n_envs)
        return self.guidance.action(n_envs)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        super().train(gradient_steps=gradient_steps, batch_size=batch_size)
        if self.guidance is not None:
            self.guidance.after_gradient_steps(gradient_steps, batch_size)

    def _update_learning_rate(self, optimizers: Any) -> None:
        super()._update_learning_rate(optimizers)
        if self.guidance is not None:
            self.guidance.hold_learning_rates()

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "guide", "behaviour_policy", "guide_seed", "guidance"]


class GuidedSAC(OverlapMixin, ExplorationMixin, CriticWarmupMixin, GuidedMixin, SAC):
    """SAC with guided first steps (:class:`GuidedMixin`: ``guide``, ``behaviour_policy``,
    ``guide_seed``), the exploration options (:class:`~at_suite.agents.exploration.ExplorationMixin`:
    ``exploration``, ``exploration_seed``, ``observation_spec``) and overlapped gradient steps
    (:class:`~at_suite.agents.overlap.OverlapMixin`: ``overlap``) and a critic-only start
    (:class:`~at_suite.agents.warm_start.CriticWarmupMixin`: ``critic_warmup_steps``); every other argument is SAC's. Its
    zips are plain SAC zips."""


class GuidedTD3(OverlapMixin, ExplorationMixin, CriticWarmupMixin, GuidedMixin, TD3):
    """TD3 with guided first steps (:class:`GuidedMixin`), the exploration options
    (:class:`~at_suite.agents.exploration.ExplorationMixin`) and overlapped gradient steps
    (:class:`~at_suite.agents.overlap.OverlapMixin`) and a critic-only start
    (:class:`~at_suite.agents.warm_start.CriticWarmupMixin`); every other argument is TD3's. Its zips are plain TD3 zips."""
