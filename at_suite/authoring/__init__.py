"""Tools for template authors: the scene's frames (:mod:`.scene`), reachability (:mod:`.reach`),
recording a template action by moving the arm (:mod:`.recorder`).

No re-exports: import the modules by name (``from at_suite.authoring import scene``).
"""
