"""Pure task logic of the ported tasks: geometry, validity, rewards and resets, with no simulator.

One module a task, imported by its own name: :mod:`at_suite.tasks.push` holds the Push task (a disc
pushed to a target by a (θ, l) push primitive); the robosuite environment builds on it.
"""
