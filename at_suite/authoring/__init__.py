"""Tools for template authors: the scene's frames (:mod:`.scene`), reachability (:mod:`.reach`).

No re-exports: import the modules by name (``from at_suite.authoring import scene``).
"""
