"""Tools for template authors: reachability of a template's waypoints (:mod:`at_suite.authoring.reach`).

No re-exports: import the modules by name.
"""
