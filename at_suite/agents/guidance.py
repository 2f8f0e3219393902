"""Servo-guided off-policy learning: the guide acts, the actor clones it, then (optionally) SAC takes over.

An off-policy algorithm (SAC, TD3) learns from whatever fills its replay buffer. By default its first
``learning_starts`` steps act uniformly at random: on a 7-D pose-reaching task random actions almost
never hold the end effector within 2 cm and 5 deg of a goal, so the critic sees little of the reward's
sharp peak. Here the first ``steps`` transitions are chosen by a *behaviour policy* (the scripted
:class:`~at_suite.agents.servo.ServoPolicy`, which reads the same observation) plus Gaussian noise of
standard deviation ``noise`` in action units, clipped to the action bounds. They are ordinary
transitions with the env's own rewards; gradient steps still start at ``learning_starts``.

The actor, three ways (``bc_learning_rate``, ``advantage_beta``; evidence in
``benchmarks/results/agent_v9_probes/``):

* no cloning (``bc_learning_rate: 0``): the algorithm's own actor loss on the guided data. The actor
  chases the critic's errors on actions the data never tried (the extrapolation problem of offline
  RL): 20k guided steps into a WaypointReach run it drove the arm 1.2 m from the goal.
* cloning (``bc_learning_rate > 0``): while the guide acts, the actor learns *only* by cloning (its
  own Adam at that rate, one step per gradient step, a batch of guided transitions: the
  log-likelihood of their actions for SAC's stochastic actor, their squared error for TD3's); the
  algorithm's own actor step (and SAC's entropy tuner: with the actor deaf to it, the coefficient
  grew without bound and took the critic with it) runs at learning rate 0, so the critic's TD
  targets query actions near the data and the critic is calibrated on the clone's behaviour. After ``steps`` the learner's
  own policy acts and its actor follows the algorithm's loss plus TD3+BC's cloning term
  ``(mean |Q| / bc_alpha) * MSE(mean action, guided action)`` in the same step, at
  ``actor_learning_rate`` if set; SAC's entropy coefficient stays where it was. At TD3+BC's own
  weight (``bc_alpha`` 2.5) the actor found actions the critic over-values and collapsed within 10k
  steps; 0.25 held (``benchmarks/results/agent_v11_probes/``).
* advantage-weighted cloning (``advantage_beta > 0``, AWAC): every stored action is cloned with weight
  ``exp(beta A / std A)``, ``A = Q(s, a) - Q(s, mean action)``, clipped at 20; the actor never
  follows the algorithm's loss.

What cloning imitates (``labels``): by default the guided transitions' own actions (``stored``:
noise included), read from the guided rows of the replay buffer while they are there (until it
wraps); with ``labels: guide`` the guide's noise-free action at every stored observation, the
learner's own states included, so the clone learns what to do where it goes itself (DAgger), and
the TD3+BC term pulls towards the guide there too. With ``after: clone`` the actor keeps cloning
alone once the learner acts (DAgger proper); the critic still learns. The saved
model is a plain zip of the base algorithm: the behaviour policy and the cloning optimiser are not
saved with it.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

__all__ = ["guided", "attach_guide"]

_ACTION_CLIP = 0.999
"""Cloned actions are clipped inside (-1, 1): the servo's gripper command is exactly +-1, where the
tanh-squashed likelihood is unbounded."""
_MAX_WEIGHT = 20.0

BehaviourPolicy = Callable[[np.ndarray], np.ndarray]
"""A batch of observations -> a batch of actions in the action space's units."""


class _GuidedMixin:
    """Off-policy algorithm whose first ``guide_steps`` transitions act with a behaviour policy."""

    guide: BehaviourPolicy | None = None
    guide_steps: int = 0
    guide_noise: float = 0.0
    guide_rng: np.random.Generator | None = None
    guide_bc_learning_rate: float = 0.0
    guide_advantage_beta: float = 0.0
    guide_bc_alpha: float = 2.5
    guide_actor_learning_rate: float = 0.0
    guide_labels: str = "stored"
    guide_after: str = "rl"
    guide_buffer_origin: int = 0
    """The step count at the buffer's first row (a run resumed without its buffer starts one afresh)."""
    _bc_optimizer: Any = None

    def _sample_action(self, learning_starts: int, action_noise: Any = None, n_envs: int = 1):
        if self.guide is None or self.num_timesteps >= self.guide_steps:
            return super()._sample_action(learning_starts, action_noise, n_envs)
        action = np.asarray(self.guide(self._last_obs), dtype=np.float32).reshape(n_envs, -1)
        if self.guide_noise > 0:
            action = action + self.guide_rng.normal(0.0, self.guide_noise, size=action.shape)
        low, high = self.action_space.low, self.action_space.high
        action = np.clip(action, low, high).astype(self.action_space.dtype)
        return action, self.policy.scale_action(action)

    @property
    def _cloning(self) -> bool:
        return self.guide is not None and self.guide_bc_learning_rate > 0

    @property
    def _actor_clones_only(self) -> bool:
        """The actor learns by cloning alone: AWAC, or plain cloning while the guide acts."""
        return self._cloning and (self.guide_advantage_beta > 0 or self.guide_after == "clone"
                                  or self.num_timesteps < self.guide_steps)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        finetuning = self._cloning and not self._actor_clones_only  # after the guide: SAC loss + TD3+BC term
        if finetuning and not isinstance(self.actor.optimizer, _RegularisedOptimizer):
            self.actor.optimizer = _RegularisedOptimizer(self.actor.optimizer, lambda: self._td3bc_gradient(batch_size))
        super().train(gradient_steps=gradient_steps, batch_size=batch_size)
        if self._actor_clones_only:
            for _ in range(max(gradient_steps, 0)):
                self._clone_step(batch_size)

    def _td3bc_gradient(self, batch_size: int) -> None:
        """Add the gradient of (mean |Q| / alpha) * MSE(mean action, guided action) to the actor's."""
        import torch as th

        rows = self._clone_rows()
        if rows == 0:
            return
        obs, target = self._batch(rows, batch_size)
        mean_action = self.policy._predict(obs, deterministic=True)
        with th.no_grad():
            q_scale = th.min(th.cat(self.critic(obs, mean_action), dim=1), dim=1).values.abs().mean()
        mse = th.nn.functional.mse_loss(mean_action, target)
        (q_scale / self.guide_bc_alpha * mse).backward()
        self.logger.record("train/td3bc_mse", float(mse.item()))

    def _update_learning_rate(self, optimizers: Any) -> None:
        super()._update_learning_rate(optimizers)
        if not self._cloning:
            return
        if self._actor_clones_only:  # the actor is not following the algorithm's loss
            _set_learning_rate(self.actor.optimizer, 0.0)
        elif self.guide_actor_learning_rate > 0:
            _set_learning_rate(self.actor.optimizer, self.guide_actor_learning_rate)
        # SAC's entropy tuner never runs with a cloned actor. While the actor only clones it ignores
        # the coefficient, which grew without bound (1e27 after 70k steps); after the hand-over the
        # clone's entropy (about -28 for 7 actions) is far below the tuner's target (-7): it raised
        # the coefficient 20-fold within 2k steps (holding it did not stop the collapse, but the
        # coefficient stays the one the critic learned with)
        if getattr(self, "ent_coef_optimizer", None) is not None:
            _set_learning_rate(self.ent_coef_optimizer, 0.0)

    def _filled_rows(self) -> int:
        rb = self.replay_buffer
        return rb.buffer_size if rb.full else rb.pos

    def _clone_rows(self) -> int:
        """Replay-buffer rows (one transition per env each) that cloning reads, from the first: every
        filled row when the guide labels them, else the rows that hold guided transitions."""
        rb = self.replay_buffer
        if self.guide_labels == "guide":
            return self._filled_rows()
        if rb.full:  # wrapped: the oldest rows, the guided ones, are being overwritten
            return 0
        guided_after_origin = max(0, self.guide_steps - self.guide_buffer_origin)
        return min(-(-guided_after_origin // self.n_envs), rb.pos)

    def _batch(self, rows: int, batch_size: int) -> tuple[Any, Any]:
        """Observations and (scaled) cloning targets of ``batch_size`` transitions from the first
        ``rows`` rows: their stored actions, or the guide's action at each observation."""
        import torch as th

        rb = self.replay_buffer
        i = self.guide_rng.integers(0, rows, size=batch_size)
        j = self.guide_rng.integers(0, rb.n_envs, size=batch_size)
        obs = rb.observations[i, j]
        if self.guide_labels == "guide":
            low, high = self.action_space.low, self.action_space.high
            actions = self.policy.scale_action(np.clip(np.asarray(self.guide(obs)), low, high)).astype(np.float32)
        else:
            actions = rb.actions[i, j]
        return th.as_tensor(obs, device=self.device), th.as_tensor(actions, device=self.device)

    def _clone_step(self, batch_size: int) -> None:
        import torch as th

        rb = self.replay_buffer
        weighted = self.guide_advantage_beta > 0
        rows = self._filled_rows() if weighted else self._clone_rows()
        if rows == 0:
            return
        if self._bc_optimizer is None:
            self._bc_optimizer = th.optim.Adam(self.actor.parameters(), lr=self.guide_bc_learning_rate)
        obs, actions = self._batch(rows, batch_size)
        actions = actions.clamp(-_ACTION_CLIP, _ACTION_CLIP)
        self.policy.set_training_mode(True)
        weights = self._advantage_weights(obs, actions) if weighted else None
        if hasattr(self.actor, "action_dist"):  # stochastic actor (SAC): log-likelihood of the actions
            mean, log_std, kwargs = self.actor.get_action_dist_params(obs)
            dist = self.actor.action_dist.proba_distribution(mean, log_std, **kwargs)
            per_sample = -dist.log_prob(actions)
        else:  # deterministic actor (TD3)
            per_sample = ((self.actor(obs) - actions) ** 2).sum(dim=1)
        loss = (per_sample * weights).mean() if weights is not None else per_sample.mean()
        self._bc_optimizer.zero_grad()
        loss.backward()
        self._bc_optimizer.step()
        self.logger.record("train/bc_loss", float(loss.item()))

    def _advantage_weights(self, obs: Any, actions: Any) -> Any:
        """AWAC weights exp(beta A / std A), A = Q(s, a) - Q(s, mean action), clipped at 20."""
        import torch as th

        with th.no_grad():
            q_data = th.min(th.cat(self.critic(obs, actions), dim=1), dim=1).values
            q_pi = th.min(th.cat(self.critic(obs, self.policy._predict(obs, deterministic=True)), dim=1), dim=1).values
            adv = q_data - q_pi
            w = th.exp(self.guide_advantage_beta * adv / (adv.std() + 1e-6)).clamp(max=_MAX_WEIGHT)
            self.logger.record("train/awac_weight_mean", float(w.mean().item()))
        return w

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "guide", "guide_steps", "guide_noise", "guide_rng",
                "guide_bc_learning_rate", "guide_advantage_beta", "guide_bc_alpha", "guide_actor_learning_rate", "guide_labels", "guide_after", "guide_buffer_origin", "_bc_optimizer"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        if isinstance(self.actor.optimizer, _RegularisedOptimizer):  # save the plain optimiser
            self.actor.optimizer = self.actor.optimizer.optimizer
        return super()._get_torch_save_params()


def _set_learning_rate(optimizer: Any, lr: float) -> None:
    for group in optimizer.param_groups:
        group["lr"] = lr


class _RegularisedOptimizer:
    """An optimiser whose ``step`` first adds a regulariser's gradient (``add_gradient()``)."""

    def __init__(self, optimizer: Any, add_gradient: Callable[[], None]) -> None:
        self.optimizer = optimizer
        self.add_gradient = add_gradient

    def step(self, closure: Any = None) -> Any:
        self.add_gradient()
        return self.optimizer.step(closure)

    def __getattr__(self, name: str) -> Any:
        if name == "optimizer" or name.startswith("__"):  # not set yet (copy, unpickling): no recursion
            raise AttributeError(name)
        return getattr(self.optimizer, name)


def attach_guide(model: Any, guide: BehaviourPolicy, steps: int, noise: float, seed: int | None,
                 bc_learning_rate: float = 0.0, advantage_beta: float = 0.0, bc_alpha: float = 2.5,
                 labels: str = "stored", after: str = "rl", actor_learning_rate: float = 0.0) -> None:
    """Make ``model`` (an instance of a :func:`guided` class) act with ``guide`` until ``steps``, and
    clone the guided actions at ``bc_learning_rate`` (0: no cloning); ``advantage_beta > 0``: clone
    every stored action weighted by its advantage instead (AWAC). ``labels``, ``after``,
    ``actor_learning_rate``: as :class:`~at_suite.agents.config.GuideConfig`."""
    model.guide = guide
    model.guide_steps = int(steps)
    model.guide_noise = float(noise)
    model.guide_rng = np.random.default_rng(seed)
    model.guide_bc_learning_rate = float(bc_learning_rate)
    model.guide_advantage_beta = float(advantage_beta)
    model.guide_bc_alpha = float(bc_alpha)
    model.guide_labels = labels
    model.guide_actor_learning_rate = float(actor_learning_rate)
    model.guide_after = after
    rb = model.replay_buffer
    model.guide_buffer_origin = int(model.num_timesteps - (rb.pos if not rb.full else 0) * model.n_envs)
    model._bc_optimizer = None


_CLASSES: dict[type, type] = {}


def guided(cls: type) -> type:
    """The off-policy algorithm class ``cls`` with guided first steps (:func:`attach_guide`).

    Its saved zips are plain zips of ``cls``'s base algorithm: ``SAC.load`` reads them.
    """
    if cls not in _CLASSES:
        name = f"Guided{cls.__name__}"
        _CLASSES[cls] = type(name, (_GuidedMixin, cls), {"__module__": __name__, "__qualname__": name})
    return _CLASSES[cls]
