"""Pure task logic of the ported tasks: geometry, validity, rewards and resets, with no simulator.

One module a task, imported by its own name: :mod:`at_suite.tasks.push` holds the Push task (a disc
pushed to a target by a (θ, l) push primitive), :mod:`at_suite.tasks.navigation` the Navigation task and
:mod:`at_suite.tasks.sequential_reach` the SequentialReach task (three targets found by touch and visited
in a loop); each robosuite environment builds on its module.
"""
