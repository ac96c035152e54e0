"""The studies of hmps-vv: the paper's tables and figures, sensitivity sweeps, stability.

* :mod:`studies.harness`     - cases, cache, executor, reports, regression, command line
* :mod:`studies.scenes`      - the scenes (one continuum problem each) for both solvers
* :mod:`studies.adapters`    - a scene run by HMPS or FEM, and the task functions of cases
* :mod:`studies.paper`       - the paper's Tables 1-3 and Figs. 1-5
* :mod:`studies.sensitivity` - influence radius, error against run time
* :mod:`studies.stability`   - time-step limit, spurious modes, near-incompressibility, extremes
* :mod:`studies.settings`    - the settings the studies share

Run them with ``python -m studies run [NAME ...] [--quick]``; list them with ``python -m studies list``.
"""
