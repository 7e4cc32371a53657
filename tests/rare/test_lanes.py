"""AMS replicas in lanes: a replica's numbers are those of the one-replica algorithm run
step by step (the scalar reference `ams_reference`), whatever the lanes, the kernel-call
budgets or the pool that ran it (langevin/ams/kernels.py)."""
import numpy as np
import pytest

from ams_reference import run_replica as reference_replica

from noisecontact import rowstate
from noisecontact.langevin.ams import driver
from noisecontact.sweep.executors import ProcessPool
from noisecontact.testing import build_config

CASES = [
    ("overdamped", {}, {}),
    ("contact_overdamped", {"friction_length": 1.2e-8}, {}),
    ("underdamped", {}, {}),
    ("contact", {"friction_length": 1.2e-8}, {}),
    ("contact", {"friction_length": 1.2e-8}, {"score": "energy"}),
]


def _row(model, lextra, aextra, bkt=4.0, geometry="sphere"):
    cfg = build_config(geometry, load=[0.5], noise={"barrier_over_kT": [bkt]}, method=["ams"], seed=4,
                       langevin={"model": model, **lextra}, ams={"particles": 20, "flux_cycles": 30, **aextra})
    lo, ao = cfg.section("langevin"), cfg.section("ams")
    return cfg, driver.prepare_ams_row(cfg.setup, lo, ao, 0.5, float(cfg.grid().K[0])), ao


@pytest.mark.parametrize("model, lextra, aextra", CASES)
def test_replicas_in_lanes_are_the_replicas_run_alone(model, lextra, aextra):
    _cfg, row, ao = _row(model, lextra, aextra)
    seqs = [np.random.SeedSequence([5, r]) for r in range(6)]
    alone = [driver.run_replica(row, ao, 1e9, ss, N=20, nc=30) for ss in seqs]
    assert alone[0] == reference_replica(row, ao, 1e9, seqs[0], 20, 30)  # the step-by-step algorithm
    lanes = driver.run_replicas(row, ao, 1e9, seqs, 20, 30, lanes=4)  # lanes refill
    calls = []
    chunked = driver.run_replicas(row, ao, 1e9, seqs, 20, 30, lanes=16, budget=200,
                                  between=lambda done: calls.append(sum(d is not None for d in done)))
    assert lanes == alone
    assert chunked == alone
    assert len(calls) > 5 and calls == sorted(calls)  # bounded calls; finished replicas show up
    # a small record buffer overflows: the replica is rerun with a larger one, same numbers
    old = driver.RECORDS_PER_PARTICLE
    try:
        driver.RECORDS_PER_PARTICLE = 2
        assert driver.run_replicas(row, ao, 1e9, seqs, 20, 30, lanes=3) == alone
    finally:
        driver.RECORDS_PER_PARTICLE = old


def test_step_budget_cuts_a_replica_as_when_run_alone():
    """A replica whose budget binds inside its AMS run: the lanes stop it at the same step."""
    _cfg, row, ao = _row("overdamped", {}, {})
    seqs = [np.random.SeedSequence([7, r]) for r in range(3)]
    full = [driver.run_replica(row, ao, 1e9, ss, N=20, nc=30) for ss in seqs]
    B = [f["flux_steps"] + 0.5 * f["ams_steps"] for f in full]
    cut = driver.run_replicas(row, ao, B, seqs, 20, 30, lanes=3)
    assert cut == [driver.run_replica(row, ao, b, ss, N=20, nc=30) for b, ss in zip(B, seqs)]
    assert all(c["code"] == 2 for c in cut)


class _Chunks:
    """A pool with .map only that runs tasks here (in order)."""

    workers = 3

    def __init__(self):
        self.tasks = 0

    def map(self, fn, items):
        items = list(items)
        self.tasks += len(items)
        return [fn(x) for x in items]


def test_row_over_a_pool_is_bit_identical_to_the_serial_row():
    cfg, _row_, _ao = _row("underdamped", {"target_rel_error": 0.1}, {})
    lo, ao = cfg.section("langevin"), cfg.section("ams")
    K = float(cfg.grid().K[0])
    serial = driver.run_ams_row(cfg.setup, lo, ao, 3, 0, 0.5, K)
    fake = rowstate.RowControl()
    fake.pool = _Chunks()
    over_fake = driver.run_ams_row(cfg.setup, lo, ao, 3, 0, 0.5, K, control=fake)
    assert fake.pool.tasks >= 3
    real = rowstate.RowControl()
    with ProcessPool(2) as pool:
        real.pool = pool
        over_pool = driver.run_ams_row(cfg.setup, lo, ao, 3, 0, 0.5, K, control=real)
    for r in (over_fake, over_pool):
        for k in serial:
            if k != "wall_time":
                assert r[k] == serial[k] or (r[k] != r[k] and serial[k] != serial[k]), k
