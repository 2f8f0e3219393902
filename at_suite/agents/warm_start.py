"""Starting a run from a trained model: its weights, optionally its optimiser states, and a critic
warm-up before the actor moves.

* :func:`init_weights` loads every network of a model zip's policy (actor, critics, target critics)
  into a new learner, strictly (``init_from``).
* :func:`init_optimizers` also loads the zip's optimiser states (Adam's moment estimates) and SAC's
  learned entropy coefficient, so that the first updates continue the loaded run's
  instead of Adam's bias-corrected first steps, which move every weight by about the learning rate
  (``init_optimizers``).
* :class:`CriticWarmupMixin` holds the actor (and SAC's entropy coefficient) still for the first
  ``critic_warmup_steps`` gradient steps: their learning rates are 0 (Adam's moments still update),
  so the critic fits the new run's replay buffer before the actor follows it (``critic_warmup_steps``).

Every file is read weights-only (``torch.load(weights_only=True)``): nothing is unpickled.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from .policies import PolicyLoadError, network_model_path, zip_weights

__all__ = ["init_weights", "init_optimizers", "CriticWarmupMixin", "LEARNED_VARIABLES"]


def init_weights(model: Any, spec: str | Path, env: str) -> Path:
    """Load the policy weights of model ``spec`` (a zip or run directory: :func:`~.policies.network_model_path`)
    into ``model``'s policy (every network the policy holds: actor, critics and their target copies),
    strictly; never unpickles anything. Returns the zip's path.
    :class:`ConfigError` naming ``init_from`` when the file is missing or its network does not fit."""
    try:
        path = network_model_path(str(spec), env)
        state = zip_weights(path)
    except PolicyLoadError as e:
        raise ConfigError(f"init_from: {e}") from None
    try:
        model.policy.load_state_dict(state)
    except RuntimeError as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ConfigError(f"init_from: {path}: its network does not fit this run's ({first})") from None
    return Path(path)


#: Torch variables that are learned state (loaded by :func:`init_optimizers`); SAC's fixed
#: ``ent_coef_tensor`` is a setting of the run and keeps the run's value.
LEARNED_VARIABLES = ("log_ent_coef",)

_ENT_COEF_MISMATCH = "the loaded model's ent_coef was set differently (auto or a number)"


def init_optimizers(model: Any, path: str | Path) -> None:
    """Load the optimiser states and learned torch variables of the model zip at ``path`` into
    ``model`` (an sb3 algorithm of the same kind, its policy already loaded by :func:`init_weights`):
    every optimiser sb3 saves (``actor.optimizer``, ``critic.optimizer``, SAC's ``ent_coef_optimizer``,
    each with its moments and its betas, eps and weight decay) and SAC's learned entropy coefficient
    (``log_ent_coef``; a fixed ``ent_coef`` stays the run's). The learning rates the zip recorded are
    replaced by the run's own at its first gradient step (sb3 sets them per update).
    :class:`ConfigError` naming ``init_optimizers`` when the zip lacks one of them or it does not fit."""
    import torch
    from stable_baselines3.common.save_util import recursive_getattr

    path = Path(path)
    state_dicts, variables = model._get_torch_save_params()
    wanted = [name for name in state_dicts if name != "policy"]
    learned = [name for name in variables if name in LEARNED_VARIABLES]

    def bad(message: str) -> ConfigError:
        return ConfigError(f"init_optimizers: {path}: {message}")

    def read(archive: zipfile.ZipFile, entry: str) -> Any:
        if entry not in archive.namelist():
            why = _ENT_COEF_MISMATCH if entry == "ent_coef_optimizer.pth" else "saved without it"
            raise bad(f"no {entry} in the zip ({why}); start with fresh optimisers (init_optimizers: false)")
        try:
            return torch.load(io.BytesIO(archive.read(entry)), map_location=model.device, weights_only=True)
        except Exception as e:  # torch raises assorted errors for a corrupt or non-weights file
            raise bad(f"{entry} is not a weights-only file ({type(e).__name__})") from None

    try:
        with zipfile.ZipFile(path) as archive:
            states = {name: read(archive, f"{name}.pth") for name in wanted}
            saved_variables = read(archive, "pytorch_variables.pth") if learned else {}
    except (zipfile.BadZipFile, OSError) as e:
        raise bad(f"not a readable model zip ({type(e).__name__})") from None
    for name, state in states.items():
        try:
            recursive_getattr(model, name).load_state_dict(state)
        except (ValueError, KeyError, RuntimeError) as e:
            raise bad(f"{name} does not fit this run's ({str(e).strip().splitlines()[0]})") from None
    if not isinstance(saved_variables, dict):
        raise bad("pytorch_variables.pth is not a dict of tensors")
    for name in learned:
        value = saved_variables.get(name)
        if not isinstance(value, torch.Tensor):
            have = ", ".join(sorted(saved_variables)) or "none"
            raise bad(f"no variable {name} in pytorch_variables.pth (it has {have}): {_ENT_COEF_MISMATCH}")
        target = recursive_getattr(model, name)
        if target.shape != value.shape:
            raise bad(f"variable {name} has shape {tuple(value.shape)}, this run's {tuple(target.shape)}")
        with torch.no_grad():
            target.copy_(value)


class CriticWarmupMixin:
    """Mixin for an sb3 off-policy algorithm (before it in the bases): while fewer than
    ``critic_warmup_steps`` gradient steps have run (``_n_updates``, which a resumed model keeps), the
    actor's optimiser and SAC's entropy coefficient's run at learning rate 0, so only the critic learns.
    sb3 sets the learning rates once per ``train()`` call, so a call that crosses the boundary is split
    there. Not for a run whose actor clones a guide (its cloning optimiser is its own).

    :param critic_warmup_steps: the number of critic-only gradient steps (0: none). Not saved with the
        model; pass it to ``load`` as to the constructor.
    """

    def __init__(self, *args: Any, critic_warmup_steps: int = 0, **kwargs: Any) -> None:
        if critic_warmup_steps < 0:
            raise ValueError(f"critic_warmup_steps: expected >= 0, got {critic_warmup_steps}")
        self.critic_warmup_steps = critic_warmup_steps
        super().__init__(*args, **kwargs)

    @property
    def warming_critic(self) -> bool:
        """The next gradient step trains the critic alone."""
        return self._n_updates < self.critic_warmup_steps

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        held = self.critic_warmup_steps - self._n_updates
        if 0 < held < gradient_steps:  # the boundary falls inside this call
            super().train(gradient_steps=held, batch_size=batch_size)
            gradient_steps -= held
        super().train(gradient_steps=gradient_steps, batch_size=batch_size)

    def _update_learning_rate(self, optimizers: Any) -> None:
        super()._update_learning_rate(optimizers)
        if not self.warming_critic:
            return
        held = [self.actor.optimizer]
        if getattr(self, "ent_coef_optimizer", None) is not None:
            held.append(self.ent_coef_optimizer)
        for optimizer in held:
            for group in optimizer.param_groups:
                group["lr"] = 0.0

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "critic_warmup_steps"]
