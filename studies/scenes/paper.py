"""The paper's scenes as parameterised functions (seed paper, Tables 1-2).

Each docstring states the claim the case checks and its reference; the defaults are
the paper's where it gives them and a documented choice where it does not.
"""
import math
from dataclasses import replace

from continuum.errors import InputError
from continuum.material import STEEL, Material
from continuum.regions import Region, slab
from continuum.scene import Load, Readout, Scene, Support


def layer(axis: int, index: int, l0: float, count: int = 1) -> Region:
    """Slab holding particle layers ``index .. index+count-1`` along ``axis``."""
    return slab(axis, index * l0, (index + count) * l0)


def axial_bar(l0: float = 1e-3, length: float = 0.04, width: float = 0.01, force: float = 5000.0,
              material: Material = STEEL) -> Scene:
    """Axial bar (paper Fig. 1, Table 1).

    Claim: the elongation between the first and last particle layers equals
    ``delta_e = P L / (E A)`` with ``L = length - l0`` (centre to centre, 39 l0 in the
    paper) and the axial stress ``sigma_e = P / A``.
    Set-up: the first particle layer held in x only (lateral contraction free, so no
    Poisson restraint), the total force P in +x spread over the last layer.
    Read-outs: ``delta`` = mean u_x of the last layer minus that of the first (zero,
    it is held); ``sigma`` = mean Cauchy sigma_xx over the layer at mid-length.
    FEM: the lateral rigid-body modes left free by an x-only support are removed by the
    symmetry planes y = width/2 (u_y = 0) and z = width/2 (u_z = 0), exact for this load.
    On the same boundary-value problem the continuum elongation is P (L - 5/3 l0)/(E A)
    (held slab [0, l0], load spread over the slab [L - l0, L] and read as its volume
    average), 0.983 delta_e at l0 = 1 mm: the reason the paper's ratio is below 1.
    Reference: Table 1 of the seed paper, delta/delta_e = 0.9838 (DR), 0.9835 (DLI).
    """
    n = round(length / l0)
    A = width * width
    end = layer(0, n - 1, l0)
    start = layer(0, 0, l0)
    return Scene(
        name="axial", size=(length, width, width), l0=l0, material=material,
        supports=(Support(start, "x"),), loads=(Load(end, (force, 0.0, 0.0)),),
        readouts={"delta": Readout(end, "x", relative_to=start),
                  "sigma": Readout(layer(0, n // 2, l0), (0, 0), "stress")},
        theory={"delta": force * (length - l0) / (material.E * A), "sigma": force / A},
        claim="elongation P L/(E A) and stress P/A of a bar in uniaxial tension",
        monitor="delta",
        fem_supports=(Support(slab(1, width / 2, width / 2), "y"), Support(slab(2, width / 2, width / 2), "z")))


def shear_block(l0: float = 1e-3, size: float = 0.02, force: float = 2000.0, clamp_layers: int = 4,
                guided: bool = True, material: Material = STEEL) -> Scene:
    """Shear block (paper Fig. 2, Table 2).

    Claim: the loaded end slides by ``delta_e = P L / (G A)`` with ``L = size`` and
    ``A = size^2`` (the paper's definition), under the shear stress ``tau_e = P / A``.
    Set-up: ``clamp_layers`` particle layers at x = 0 held in x, y, z; the total force P
    in +y spread over the last layer.  The paper does not say how the loaded end is
    held: ``guided=True`` holds the last layer in x and z (it slides in y without
    rotating), ``guided=False`` leaves it free, which adds bending (about 1.8 delta_e).
    Read-outs: ``delta`` = mean u_y of the last layer; ``tau`` = mean Cauchy sigma_xy
    over the layer at mid-length.
    Reference: Table 2 of the seed paper, delta/delta_e = 1.0092 (DR), 1.0088 (DLI).
    """
    n = round(size / l0)
    end = layer(0, n - 1, l0)
    supports = [Support(layer(0, 0, l0, clamp_layers), "xyz")]
    if guided:
        supports.append(Support(end, "xz"))
    A = size * size
    return Scene(
        name="shear_guided" if guided else "shear_free", size=(size, size, size), l0=l0,
        material=material, supports=tuple(supports), loads=(Load(end, (0.0, force, 0.0)),),
        readouts={"delta": Readout(end, "y"),
                  "tau": Readout(layer(0, (n + clamp_layers) // 2, l0), (0, 1), "stress")},
        theory={"delta": force * size / (material.mu * A), "tau": force / A},
        claim="shear slip P L/(G A) and shear stress P/A of a block loaded on its end",
        monitor="delta")


def cantilever(l0: float = 1e-3, length: float = 0.16, depth: float = 0.02, force: float = 5e-3,
               clamp_layers: int = 4, material: Material = STEEL, nonlinear: bool = False) -> Scene:
    """Cantilever under a tip load (paper Fig. 4, Table 3, Fig. 3).

    Claim: the tip deflection of a clamped beam of square section; the paper compares it
    with ``delta_EB = P L^3 / (3 E I)`` (its "theory" column reproduces this with L the
    span and P = 5 mN, the load its numbers imply; the load is not stated).
    Set-up: ``clamp_layers`` particle layers held in x, y, z *behind* the span: the body
    is ``length + clamp_layers l0`` long, clamped over ``[0, clamp_layers l0]``, and the
    total force P in -z is spread over the last layer.  The paper does not say where its
    clamped layers lie; with them inside the span, FEM of the same problem gives only
    0.70 x theory at l0 = 4 mm and L = 0.16 m (the clamp is 16 mm long), while the paper's
    HMPS is 1.42 x theory there.  Behind the span, FEM is ~1.0 x theory and the paper's
    1.42 is HMPS's own softness, which is what this harness measures.
    Read-out: ``tip`` = mean u_z of the last layer, sign flipped (downward positive).
    Theory: Euler–Bernoulli and Timoshenko (shear coefficient 5/6) with L = ``length``.
    ``nonlinear=True`` makes the FEM reference geometrically nonlinear (SVK; HMPS always is).
    Reference: Table 3 of the seed paper.
    """
    n = round(length / l0) + clamp_layers
    tip = layer(0, n - 1, l0)
    I = depth ** 4 / 12
    A = depth * depth
    eb = force * length ** 3 / (3 * material.E * I)
    return Scene(
        name="cantilever", size=(n * l0, depth, depth), l0=l0, material=material,
        supports=(Support(layer(0, 0, l0, clamp_layers), "xyz"),), loads=(Load(tip, (0.0, 0.0, -force)),),
        readouts={"tip": Readout(tip, "z", scale=-1.0)},
        theory={"tip": eb, "tip_timoshenko": eb + force * length / (5 / 6 * material.mu * A)},
        claim="tip deflection of a clamped beam under a tip load", monitor="tip", nonlinear=nonlinear)


def elastica_cantilever(l0: float = 4e-3, length: float = 0.16, depth: float = 0.02, alpha: float = 2.0,
                        clamp_layers: int = 4, material: Material = STEEL) -> Scene:
    """Cantilever under a tip load of large rotation, against the elastica (geometric nonlinearity).

    Claim: the tip deflection ``v`` and the tip's axial shortening ``u`` of the cantilever of
    :func:`cantilever` under the dead tip load ``P = alpha E I / L^2`` follow the inextensible
    elastica, ``v/L`` and ``u/L`` as functions of ``alpha`` alone (0.4935 and 0.1606 at
    alpha = 2: tip rotation 45 deg).  The 3-D beam adds shear, Poisson and finite-strain
    effects the elastica ignores (its peak bending strain at alpha = 2 is about 10 %, where
    SVK is a few per cent softer in compression than linear), so the tight reference is the
    SVK FEM of the same scene and the elastica a check that needs no FEM.
    Read-outs: ``tip`` = -u_z and ``shortening`` = -u_x of the last layer.
    Reference: Bisshopp & Drucker (1945), Mattiasson (1981);
    :func:`continuum.closed_form.elastica_cantilever`.
    """
    from continuum.closed_form import elastica_cantilever as elastica

    I = depth ** 4 / 12
    force = alpha * material.E * I / length ** 2
    base = cantilever(l0, length, depth, force, clamp_layers, material, nonlinear=True)
    v, u, _ = elastica(alpha)
    tip = base.readouts["tip"].region
    return replace(
        base, name="elastica", readouts={"tip": base.readouts["tip"], "shortening": Readout(tip, "x", scale=-1.0)},
        theory={"tip": v * length, "shortening": u * length, "tip_linear": base.theory["tip"]},
        claim="tip deflection and shortening of a cantilever at large rotation (elastica)")


def midspan_beam(l0: float = 1e-3, span: float = 0.16, depth: float = 0.02, force: float = 210e3,
                 supports: str = "fixed-fixed", support_layers: int = 4, material: Material = STEEL) -> Scene:
    """Large-deformation beams of the paper's Fig. 5.

    Claim: the mid-span deflection of a beam under a large mid-span load, where membrane
    action of axially held supports stiffens the response (geometric nonlinearity).
    The paper gives neither dimensions nor supports; defaults: the cantilever's section
    and span 0.16 m between the support slabs, which lie *outside* the span (the body is
    ``span + 2 support_layers l0`` long), the load P in -z spread over the two particle
    layers at mid-span.  ``supports``:
    ``"fixed-fixed"`` (paper: P = 210 kN) holds both end slabs in x, y, z;
    ``"pin-pin"`` (paper's simply supported beam, P = 420 kN, axially held) holds, at each
    end, the line along y through the particle centres of the layer next to the span at
    (or just above) mid-depth, in x, y, z: a line hinge, free to rotate; the rest of the end
    slab is free.  FEM holds the nodes on the same line.  A line support is singular in
    3-D (the local indentation grows like log(1/h)), but here its share of the deflection
    is ~1e-3 per halving of h (line force 1e7 N/m over pi E); any support of finite size
    instead acts as a near-clamp at the ~14 deg end rotations of this load.
    ``"pin-roller"`` is the same with the second line free in x (axially free).
    The pin lines are ``span + l0`` apart (the linear theory uses that length).  They lie
    at mid-depth when the depth holds an odd number of particle rows (l0 = 4 mm) and l0/2
    above it otherwise (1 mm at l0 = 2 mm, 0.5 mm at 1 mm): with the membrane force of the
    axially held beam this eccentricity moves the pin-pin deflection by a few per cent, so
    each spacing is compared with the FEM of its own scene, not with the other spacings.
    Read-out: ``mid`` = mean u_z of the loaded layers, sign flipped (downward positive).
    Reference: Fig. 5 of the seed paper (no numbers given); SVK FEM of the same problem.
    """
    if supports not in ("fixed-fixed", "pin-pin", "pin-roller"):
        raise InputError("supports", f"choose 'fixed-fixed', 'pin-pin' or 'pin-roller', got {supports!r}")
    n_span = round(span / l0)
    n = n_span + 2 * support_layers
    if supports == "fixed-fixed":
        held = (Support(layer(0, 0, l0, support_layers), "xyz"),
                Support(layer(0, n - support_layers, l0, support_layers), "xyz"))
    else:
        zc = (round(depth / l0) // 2 + 0.5) * l0  # the particle row at (or just above) mid-depth

        def pin(index):
            xc = (index + 0.5) * l0
            return Region((xc, -math.inf, zc), (xc, math.inf, zc))

        held = (Support(pin(support_layers - 1), "xyz"),
                Support(pin(n - support_layers), "yz" if supports == "pin-roller" else "xyz"))
    loaded = layer(0, n // 2 - 1, l0, 2)
    I = depth ** 4 / 12
    if supports == "fixed-fixed":
        linear = force * span ** 3 / (192 * material.E * I)
    else:
        linear = force * (span + l0) ** 3 / (48 * material.E * I)
    return Scene(
        name=f"beam_{supports}", size=(n * l0, depth, depth), l0=l0, material=material,
        supports=held, loads=(Load(loaded, (0.0, 0.0, -force)),),
        readouts={"mid": Readout(loaded, "z", scale=-1.0)}, theory={"mid": linear},
        claim="mid-span deflection of a beam under a large mid-span load", nonlinear=True, monitor="mid")

