"""How well a push run's value picks pushes at stuck states it was not fitted on (k-fold cross-validation).

Reads the explored outcomes of an ``at-suite train-pushes`` run directory (the chunks in ``OUT/outcomes/``
of its model's exploration and seeds: every arm's return and success from each stuck state), fits the value (:func:`at_suite.agents.pushes.fit_push_value`,
the run's own fit settings unless overridden) on all folds but one and picks, on the held-out fold,
the arm of highest value. It prints the success of those picks beside the servo alone (arm 0), the
best single arm (chosen on the training folds) and the oracle (some arm succeeds), and how many of
the servo's failures the picks solve and how many servo successes they lose. One pick per stuck
state: the running agent may try further arms when the servo is stuck again (not counted here).

    python benchmarks/push_value_cv.py runs/push_recovery [--folds 5] [--seed 0] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from at_suite.agents.push_training import OUTCOMES_DIR, exploration_key, saved_outcomes
from at_suite.agents.pushes import PushConfig, PushOutcomes, fit_push_value
from at_suite.cli import non_negative_int, positive_int
from at_suite.outputs import write_json_atomic


def load_outcomes(run: Path, model: dict) -> PushOutcomes:
    """The run's explored chunks that match its model's exploration (env, push options) and seeds."""
    record, config = model["record"], PushConfig.from_dict(model["config"], "config")
    key = exploration_key(record["env"], record["env_kwargs"], config)
    seeds = range(record["first_seed"], record["first_seed"] + record["episodes"])
    parts = saved_outcomes(run, key, seeds)
    if not parts:
        raise SystemExit(f"push_value_cv: no explored chunks of this model's exploration in {run / OUTCOMES_DIR}")
    return PushOutcomes.concatenate(parts, config.arms, sum(n for _, n in record["observation_layout"]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="an at-suite train-pushes run directory")
    parser.add_argument("--folds", type=positive_int, default=5, help="folds (default 5)")
    parser.add_argument("--seed", type=non_negative_int, default=0, help="seed of the fold split")
    parser.add_argument("--members", type=positive_int, help="value networks (default: the run's)")
    parser.add_argument("--epochs", type=positive_int, help="fit steps (default: the run's)")
    parser.add_argument("--json", help="write the per-state picks here")
    args = parser.parse_args(argv)
    model = json.loads((args.run / "push_model.json").read_text())
    fit = {**model["record"]["fit"], **{k: v for k, v in (("members", args.members), ("epochs", args.epochs)) if v}}
    lower, upper = model["value"]["lower"], model["value"]["upper"]
    data = load_outcomes(args.run, model)
    n = len(data)
    folds = np.random.default_rng(args.seed).permutation(n) % args.folds
    picks, fixed = np.zeros(n, int), np.zeros(n, int)
    for f in range(args.folds):
        train, test = folds != f, folds == f
        part = PushOutcomes(tuple(np.array(data.seeds)[train]), tuple(np.array(data.steps)[train]),
                            data.observations[train], data.returns[train], data.success[train], int(train.sum()))
        value = fit_push_value(part, lower, upper, hidden=fit["hidden"], members=fit["members"], epochs=fit["epochs"],
                               learning_rate=fit["learning_rate"], weight_decay=fit["weight_decay"], seed=fit["seed"])
        picks[test] = value(data.observations[test]).argmax(axis=1)
        fixed[test] = int(part.returns.mean(axis=0).argmax())
    rows = np.arange(n)
    servo = data.success[:, 0]
    picked, single = data.success[rows, picks], data.success[rows, fixed]
    print(f"\n{n} stuck states in {data.searched} servo episodes; {args.folds}-fold picks of the value "
          f"(fit: {fit['members']} x {fit['hidden']}-unit networks, {fit['epochs']} steps)\n")
    print("| at each stuck state | episodes ending in success | servo failures it solves | servo successes it loses |")
    print("|---|---|---|---|")
    for name, got in (("servo alone (arm 0)", servo), ("best single arm (by mean return)", single),
                      ("the value's pick", picked), ("oracle (some arm succeeds)", data.success.any(axis=1))):
        print(f"| {name} | {int(got.sum())} / {n} | {int(np.sum(got & ~servo))} of {int(np.sum(~servo))} | "
              f"{int(np.sum(~got & servo))} |")
    print(f"\nthe value picked no push at {int(np.sum(picks == 0))} of {n} states")
    if args.json:
        write_json_atomic(args.json, {"run": str(args.run), "folds": args.folds, "seed": args.seed, "fit": fit,
                                      "searched": data.searched, "seeds": list(data.seeds), "picks": picks.tolist(),
                                      "best_single_arm": fixed.tolist(), "success": data.success.tolist(),
                                      "returns": data.returns.round(3).tolist()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
