"""Second test tier: the quick studies recomputed and compared with their baselines.

Every regression study's quick cases are recomputed from scratch (cache and reports in a
fresh temporary folder), all of them together on every core, longest first (one pool for
the whole tier, :func:`studies.harness.regression.compute_all`); each study's regression
quantities are then compared with the stored baselines, each with its own tolerance
(every quantity of ``tests/baselines/quick_studies.json``); the baselines say which
commit and machine they came from (:mod:`studies.harness.regression`).
"""
import pytest

from studies.harness import regression

BASELINES = regression.load_baselines()

pytestmark = pytest.mark.regression


@pytest.fixture(scope="module")
def quantities(tmp_path_factory):
    """Every regression study's quantities, computed once for the tier in fresh folders."""
    root = tmp_path_factory.mktemp("regression")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("HMPS_VV_CACHE", str(root / "cache"))
        mp.setenv("HMPS_VV_REPORTS", str(root / "reports"))
        yield regression.compute_all(sorted(BASELINES), workers="auto")


def test_every_regression_study_has_a_baseline():
    assert set(regression.regression_studies()) == set(BASELINES)


@pytest.mark.parametrize("study", sorted(BASELINES))
def test_quick_study_ratios_match_baseline(study, quantities):
    problems = regression.compare(study, quantities[study], BASELINES)
    assert not problems, "moved beyond tolerance or changed (regenerate the baselines only on purpose):\n" + \
        "\n".join(problems)


@pytest.mark.slow
def test_full_table3_hmps_bending_converges_to_fem():
    """Full Table 3 (l0 = 4, 2, 1 mm): HMPS/FEM falls monotonically towards 1 for every
    length, at a fitted order 1.2-2.2 (measured 1.44, 1.59, 1.73), and is within 10 % at
    l0 = 1 mm (measured 1.084, 1.054, 1.037)."""
    from studies.harness.executor import run_cases
    from studies.paper import table3_spacing as t3
    df = t3.summarize(run_cases(t3.cases(False), workers="auto", progress=False))
    fast = df[df.method == t3.FAST].sort_values("l0_mm")
    for L, g in fast.groupby("L_m"):
        ratios = g["hmps/FEM"].to_numpy()  # finest spacing first
        assert (ratios > 1).all() and (ratios[1:] > ratios[:-1]).all(), (L, ratios)
        assert ratios[0] < 1.1
    orders = t3.observed_orders(df)
    assert all(1.2 < p < 2.2 for p in orders.values())
