"""Scenes run by the two solvers, and the task functions of the study cases.

* :mod:`.run_hmps` / :mod:`.run_fem` - one scene on the particle solver / the FEM reference
* :mod:`.tasks`           - task functions (static solves, FEM references, fields, load paths)
* :mod:`.tasks_stability` - task functions of the stability studies (limits, modes, outcomes)
"""
