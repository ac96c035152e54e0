"""The scenes of the studies: each a boundary-value problem both solvers run.

* :mod:`.paper` - the paper's cases (Tables 1-3, Figs. 1-5)

:data:`SCENES` names the scene factories, so case parameters stay plain data.
"""
from .paper import axial_bar, cantilever, elastica_cantilever, midspan_beam, shear_block

SCENES = {"axial_bar": axial_bar, "shear_block": shear_block, "cantilever": cantilever,
          "midspan_beam": midspan_beam, "elastica_cantilever": elastica_cantilever}
"""Scene factories by name (case parameters refer to scenes by these names)."""
