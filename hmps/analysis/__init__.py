"""What is read off a particle model or its answer.

* :mod:`.readout` - read-outs (monitors) of regions, evaluated by the solvers
* :mod:`.fields`  - stresses per particle and ``.vtu`` output
* :mod:`.modes`   - modal analysis of the linearized system and its spurious modes
"""
