"""Policies that execute templates, their evaluation, and the training that makes them.

* :mod:`.servo`: the scripted :class:`ServoPolicy`; :mod:`.policies`: :func:`load_policy` (the servo,
  the shipped agent or a saved model); :mod:`.evaluation`: :func:`evaluate`, :func:`run_episode`.
* :mod:`.training`: ``train`` (``at-suite train``) on a :class:`~.config.TrainConfig` (:mod:`.config`,
  :mod:`.algorithms`); its learners are :mod:`.guidance`'s ``GuidedSAC``/``GuidedTD3`` (servo-guided
  first steps and cloning) with :mod:`.overlap`'s gradient steps overlapped with env steps;
  :mod:`.checkpoints`: the model files of a run directory (units with manifests); :mod:`.run_dir`: its
  lock, the config fields a resume may change, and the repairs a resume makes.
"""

from .evaluation import EpisodeResult, EvaluationResult, evaluate, run_episode
from .policies import SHIPPED_AGENT, PolicyLoadError, load_policy, observation_kwargs
from .servo import ServoPolicy

__all__ = ["ServoPolicy", "load_policy", "observation_kwargs", "PolicyLoadError", "SHIPPED_AGENT", "evaluate", "run_episode",
           "EpisodeResult", "EvaluationResult"]
