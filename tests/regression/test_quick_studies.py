"""Second test tier: the quick studies recomputed and compared with their baselines.

Each quick study is recomputed from scratch (cache and reports in temporary folders) and
its regression quantities (each study's ``regression(records)``) compared with the stored
baselines, each with its own tolerance; the baselines say which commit and machine they
came from (:mod:`studies.harness.regression`).
"""
import pytest

from studies.harness import cases, regression
from studies.harness.executor import run_cases

BASELINES = regression.load_baselines()

pytestmark = pytest.mark.regression


@pytest.fixture(autouse=True)
def fresh_folders(tmp_path, monkeypatch):
    monkeypatch.setenv("HMPS_VV_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("HMPS_VV_REPORTS", str(tmp_path / "reports"))


def test_every_regression_study_has_a_baseline():
    assert set(regression.regression_studies()) == set(BASELINES)


@pytest.mark.parametrize("study", sorted(BASELINES))
def test_quick_study_ratios_match_baseline(study):
    base = BASELINES[study]["quantities"]
    got = regression.compute(study)
    assert set(got) == set(base), "the study's quantities changed: regenerate the baselines on purpose"
    moved = {k: (got[k]["value"], base[k]["value"]) for k in base if not regression.check(got[k]["value"], base[k])}
    assert not moved, f"moved beyond tolerance (now, baseline): {moved}"


def test_finished_case_is_not_recomputed_and_dask_gives_the_same_records():
    from studies.adapters.tasks import hmps_static
    sweep = [cases.Case("dask_smoke", hmps_static, dict(scene="axial_bar", scene_args={"l0": 5e-3},
                                                        method="adr", re_factor=re)) for re in (2.1, 2.4)]
    local = run_cases(sweep, progress=False)
    again = run_cases(sweep, progress=False)
    assert [r["wall_time"] for r in again] == [r["wall_time"] for r in local]  # read back, not rerun
    from studies.harness import paths
    for c in sweep:
        c.path(paths.cache()).unlink()
    distributed = run_cases(sweep, scheduler="local", progress=False)
    for a, b in zip(local, distributed):
        assert a["result"]["readouts"] == pytest.approx(b["result"]["readouts"], rel=1e-12)


@pytest.mark.slow
def test_full_table3_hmps_bending_converges_to_fem():
    """Full Table 3 (l0 = 4, 2, 1 mm): HMPS/FEM falls monotonically towards 1 for every
    length, at a fitted order 1.2-2.2 (measured 1.44, 1.59, 1.73), and is within 10 % at
    l0 = 1 mm (measured 1.084, 1.054, 1.037)."""
    from studies.paper import table3_spacing as t3
    df = t3.summarize(run_cases(t3.cases(False), progress=False))
    fast = df[df.method == t3.FAST].sort_values("l0_mm")
    for L, g in fast.groupby("L_m"):
        ratios = g["hmps/FEM"].to_numpy()  # finest spacing first
        assert (ratios > 1).all() and (ratios[1:] > ratios[:-1]).all(), (L, ratios)
        assert ratios[0] < 1.1
    orders = t3.observed_orders(df)
    assert all(1.2 < p < 2.2 for p in orders.values())
