"""Scenes run by the two solvers, and the task functions of the study cases.

* :mod:`.run_hmps` / :mod:`.run_fem` - one scene on the particle solver (at a spacing) / the FEM reference
* :mod:`.tasks`            - task functions every study uses (static solves, FEM references, fields, load paths)
* :mod:`.tasks_stability`  - the stability studies (time-step limits, modes, outcomes of extreme inputs)
* :mod:`.tasks_contrast`   - the stiffness-contrast study (time step and solver cost across an interface)
* :mod:`.tasks_readings`   - the Table 2 readings (one solve, every candidate read-out)
* :mod:`.tasks_mms`        - the manufactured solutions (FEM and HMPS errors)
* :mod:`.tasks_dynamics`   - dynamics against closed forms (bar mode, pulses, the frequency estimator)
* :mod:`.tasks_spectrum`   - the linearised operator's Fourier symbol and the Kondo convention
* :mod:`.tasks_invariance` - answers on 1 and 2 threads and mirrored
* :mod:`.tasks_buckling`   - linearised buckling of a scene in both solvers (critical factors, modes)
* :mod:`.tasks_paths`      - post-buckling load paths of both solvers with their stability
* :mod:`.tasks_lee`        - Lee's frame: arc-length paths of both solvers, the HMPS dynamic load increment
* :mod:`.path_trace`       - one arc-length path as rows (load factor, arc length, read-outs, stability)

A task may also live beside its study (its cache key follows the code it runs,
:mod:`studies.harness.fingerprint`).
"""
