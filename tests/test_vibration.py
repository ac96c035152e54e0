"""Free bending vibration of a clamped beam against Euler–Bernoulli theory.

Claim: the first bending frequency of an HMPS cantilever (L/h = 8, two clamped layers,
re = 2.1 l0) converges to f1 = (1.8751^2 / 2 pi) sqrt(E I / (rho A L^4)).  HMPS is soft
in bending at coarse spacing (measured f/f1 = 0.635, 0.771, 0.875 at 3, 4, 6 particles
through the depth; the paper's Table 3 shows the same softness), so the test asserts the
convergence: an observed order between 1 and 2.2 (measured ~1.5) and a Richardson limit
within 3 % of f1 (measured 1.00; Timoshenko and root-flexibility corrections at L/h = 8
are of that size).
"""
import numpy as np

from continuum.convergence import richardson
from hmps import ParticleModel, slab
from hmps.dynamics.integrator import Stepper
from hmps.analysis.readout import region_monitor
from hmps.dynamics.limit import cfl_time_step

CLAMP_LAYERS = 2
EB_ROOT = 1.8751040687  # first root of cos(x) cosh(x) = -1


def first_bending_frequency(n_depth: int, slenderness: int = 8, l0: float = 1e-3):
    """(HMPS frequency, Euler–Bernoulli frequency) of a beam n_depth particles deep."""
    h = n_depth * l0
    L = slenderness * h
    model = ParticleModel.box((L + CLAMP_LAYERS * l0, h, h), l0, 2.1)
    model.fix(slab(0, 0, CLAMP_LAYERS * l0))
    tip = region_monitor(model, slab(0, L + (CLAMP_LAYERS - 1) * l0, L + CLAMP_LAYERS * l0), "y")
    s = Stepper(model, cfl_time_step(model), monitor=tip)
    xi = np.clip((model.X0[:, 0] - CLAMP_LAYERS * l0) / L, 0.0, None)
    s.u[:, 1] = 1e-9 * xi ** 2 * (3 - xi)  # static tip-load shape: mostly the first mode
    m = model.material
    f_eb = EB_ROOT ** 2 / (2 * np.pi) * np.sqrt(m.E * h ** 2 / 12 / (m.rho * L ** 4))
    y = s.advance(int(6 / f_eb / s.dt))  # about six periods
    y = (y - y.mean()) * np.hanning(len(y))
    nfft = 16 * len(y)  # zero padding: frequency resolution f_eb / 100
    spectrum = np.abs(np.fft.rfft(y, nfft))
    f = np.fft.rfftfreq(nfft, s.dt)[1 + np.argmax(spectrum[1:])]
    return f, f_eb


def test_first_bending_frequency_converges_to_beam_theory():
    depths = (3, 4, 6)
    ratios = [f / f_eb for f, f_eb in map(first_bending_frequency, depths)]
    assert ratios[0] < ratios[1] < ratios[2] < 1.0  # monotone from the soft side
    fit = richardson([1 / n for n in depths], ratios)
    assert 1.0 < fit.order < 2.2
    assert abs(fit.value - 1.0) < 0.03
