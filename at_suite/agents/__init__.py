"""Policies that execute templates: the scripted servo, saved or shipped models; evaluation and training."""

from .evaluation import EpisodeResult, EvaluationResult, evaluate, run_episode
from .policies import SHIPPED_AGENT, PolicyLoadError, load_policy, observation_kwargs
from .servo import ServoPolicy

__all__ = ["ServoPolicy", "load_policy", "observation_kwargs", "PolicyLoadError", "SHIPPED_AGENT", "evaluate", "run_episode",
           "EpisodeResult", "EvaluationResult"]
