"""Scenes that are one continuum problem each: every support, load and read-out in metres.

Unlike the paper's layer-based set-ups (:mod:`.paper`: "four clamped layers", "the load
on the last layer", whose continuum problem changes with the spacing), these scenes fix
their regions as lengths, so a spacing sweep is a convergence sequence of one problem.

The selection rule (one, for every region; :mod:`continuum.scene`): a particle belongs to
a region when its centre lies in it; the FEM reads the same region as the nodes, elements
or facets in it.  Every region bound is a whole number of cells at every spacing of the
scene, so the particles of a slab of material ``t`` thick are the ``t / l0`` layers that
fill it, and a uniform load or a mean over the slab is its midpoint rule (exact resultant
and first moment, second-order mean).  Rigid clamps are held blocks: the material in them
does not move, whatever its thickness, so they only need to be thicker than the influence
radius (every free particle then has a complete neighbourhood of held or free particles).

``l0`` is only the spacing of the particle model; ``supports``, ``loads`` and ``readouts``
do not depend on it (the tests check that), and the FEM reference of every spacing is the
same problem.
"""
from continuum.material import STEEL, Material
from continuum.regions import slab
from continuum.scene import Load, Readout, Scene, Support

CLAMP = 8e-3
"""Thickness [m] of a held clamp block: >= re at the coarsest spacing (re = 2.1 l0 at 4 mm
reaches 8.4 mm from a free particle's centre at 2 mm beyond the block face, i.e. 6.4 mm into
the block)."""

END_SLAB = 4e-3
"""Thickness [m] of a loaded / read end slab of the beams and the shear block (one layer at 4 mm)."""

BAR_SLAB = 2.5e-3
"""Thickness [m] of the held and loaded end slabs of the bar (one layer at 2.5 mm)."""


def bar(l0: float = 1.25e-3, length: float = 0.04, width: float = 0.01, force: float = 5000.0,
        material: Material = STEEL) -> Scene:
    """Axial bar: the slab ``[0, t]`` held in x (lateral contraction free), the force P in +x
    spread over the slab ``[L - t, L]``, t = 2.5 mm.

    Read-outs: ``delta`` = mean u_x over the loaded slab (the held slab does not move);
    ``sigma`` = mean Cauchy sigma_xx over the middle slab ``[L/2 - 2.5 mm, L/2 + 2.5 mm]``.
    Theory (1-D): ``delta = P (L - 5t/3) / (E A)`` (the axial force falls linearly across the
    loaded slab, whose mean displacement is t/3 short of its far face), ``sigma = P / A``.
    FEM: the lateral rigid-body modes the x-only support leaves free are removed by the
    symmetry planes y = W/2 and z = W/2 (exact for this load).  Spacings: 2.5 mm / 2^k
    (the width 0.01 m holds 4, 8, 16, 32 particles).
    """
    t = BAR_SLAB
    held, loaded = slab(0, 0.0, t), slab(0, length - t, length)
    mid = slab(0, length / 2 - t, length / 2 + t)
    A = width * width
    return Scene(
        name="bar", size=(length, width, width), l0=l0, material=material,
        supports=(Support(held, "x"),), loads=(Load(loaded, (force, 0.0, 0.0)),),
        readouts={"delta": Readout(loaded, "x"), "sigma": Readout(mid, (0, 0), "stress")},
        theory={"delta": force * (length - 5 * t / 3) / (material.E * A), "sigma": force / A},
        claim="elongation and axial stress of a bar in tension (one continuum problem at every spacing)",
        monitor="delta",
        fem_supports=(Support(slab(1, width / 2, width / 2), "y"), Support(slab(2, width / 2, width / 2), "z")))


def shear(l0: float = 1e-3, size: float = 0.02, force: float = 2000.0, guided: bool = True,
          material: Material = STEEL) -> Scene:
    """Shear block 0.02 m cube: the slab ``[0, 4 mm]`` clamped (x, y, z), the force P in +y
    spread over the end slab ``[L - 4 mm, L]``, which is held in x and z when ``guided``
    (slides without rotating) and free otherwise (adds bending).

    Read-outs: ``delta`` = mean u_y over the loaded slab; ``tau`` = mean Cauchy sigma_xy over
    the slab ``[8, 12] mm`` in the middle of the free span.  Theory: ``delta = P L_s / (G A)``
    with the free span ``L_s = L - 4 mm - 2 mm`` (clamp face to the loaded slab's centre)
    and ``tau = P / A`` (guided end; the free end adds bending).  Spacings 4 mm / 2^k.
    """
    c = t = END_SLAB
    clamp, loaded = slab(0, 0.0, c), slab(0, size - t, size)
    mid = slab(0, size / 2 - t / 2, size / 2 + t / 2)
    supports = [Support(clamp, "xyz")] + ([Support(loaded, "xz")] if guided else [])
    A = size * size
    return Scene(
        name="shear_guided" if guided else "shear_free", size=(size, size, size), l0=l0, material=material,
        supports=tuple(supports), loads=(Load(loaded, (0.0, force, 0.0)),),
        readouts={"delta": Readout(loaded, "y"), "tau": Readout(mid, (0, 1), "stress")},
        theory={"delta": force * (size - c - t / 2) / (material.mu * A), "tau": force / A},
        claim="slip and shear stress of a block loaded in shear on its end (one continuum problem)",
        monitor="delta")


def beam(l0: float = 1e-3, length: float = 0.16, depth: float = 0.02, force: float = 5e-3,
         material: Material = STEEL, nonlinear: bool = False) -> Scene:
    """Cantilever of span ``length`` clamped on the face x = 8 mm of a held block ``[0, 8 mm]``,
    the force P in -z spread over the end slab (the last 4 mm of the span).

    Read-out: ``tip`` = -mean u_z over the end slab.  Theory (orientation only; the beam is
    stubby at L = 0.04 m): Euler–Bernoulli with the load at the slab's centre,
    ``P (L - t/2)^3 / (3 E I)`` (``tip``), and Timoshenko (shear coefficient 5/6)
    (``tip_timoshenko``).  Spacings 4 mm / 2^k (the section holds 5, 10, 20, 40 particles).
    """
    c, t = CLAMP, END_SLAB
    total = c + length
    end = slab(0, total - t, total)
    I = depth ** 4 / 12
    A = depth * depth
    arm = length - t / 2
    eb = force * arm ** 3 / (3 * material.E * I)
    return Scene(
        name="beam", size=(total, depth, depth), l0=l0, material=material,
        supports=(Support(slab(0, 0.0, c), "xyz"),), loads=(Load(end, (0.0, 0.0, -force)),),
        readouts={"tip": Readout(end, "z", scale=-1.0)},
        theory={"tip": eb, "tip_timoshenko": eb + force * arm / (5 / 6 * material.mu * A)},
        claim="tip deflection of a clamped beam under an end load (one continuum problem)",
        monitor="tip", nonlinear=nonlinear)
