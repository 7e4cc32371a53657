"""Bounded kernel calls give the numbers of one call bit for bit; a row stopped between
calls and resumed from its checkpoint ends bit-identical; max_wall_s stops inside a batch.

(Signals and the sweep around them: tests/sweep/test_long_rows.py.)
"""
from __future__ import annotations

import numpy as np
import pytest

from _rowstop import StopAfter

from noisecontact import rowstate
from noisecontact.langevin import ensemble, rng
from noisecontact.langevin.ams import driver
from noisecontact.langevin.models import build_problem, choose_dt
from noisecontact.testing import build_config

MODELS = [("overdamped", {}), ("overdamped", {"scheme": "euler"}), ("contact_overdamped", {}),
          ("underdamped", {}), ("contact", {})]


def _config(model, extra, **lv):
    opts = dict(model=model, max_trajectories=300, batch_trajectories=100, lanes=16, target_rel_error=0.15, **extra)
    opts.update(lv)
    # the contact models' own barrier is ~16x barrier_over_kT (docs/langevin.md): ~3 kT_c here
    bk = 0.2 if model.startswith("contact") else 2.5
    return build_config(load=[0.5], noise={"barrier_over_kT": [bk]}, method=["langevin"], seed=9, langevin=opts)


def _row(cfg, control=None):
    o = cfg.section("langevin")
    r = ensemble.run_langevin_row(cfg.setup, o, cfg.seed, 4, 0.5, float(cfg.grid().K[0]), control=control)
    r.pop("wall_time")
    return r


def _same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], dict):  # e.g. _censoring: compare the values (tobytes would compare pointers)
            assert repr(a[k]) == repr(b[k]), k
            continue
        x, y = np.asarray(a[k]), np.asarray(b[k])
        assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), k


@pytest.mark.parametrize("model,extra", MODELS)
def test_chunked_batch_is_bit_identical_to_one_call(model, extra):
    cfg = _config(model, extra)
    o = cfg.section("langevin")
    p = build_problem(cfg.setup, o, 0.5, float(cfg.grid().K[0]))
    dt = choose_dt(p, o)
    run = p.model.runner(p, o)
    n, n_max = 60, int(p.T_pred / dt)  # ~1/3 censored at n_max: both exits are exercised
    seed = np.random.SeedSequence([1, 2, 3])
    s1 = rng.seed_lanes(seed, o.lanes)
    t1, c1 = np.empty(n), np.empty(n, dtype=np.uint8)
    steps1 = run(s1, dt, n_max, n, t1, c1)
    s2 = rng.seed_lanes(seed, o.lanes)
    t2, c2 = np.empty(n), np.empty(n, dtype=np.uint8)
    lanes = run.new_lanes(o.lanes)
    steps2 = calls = 0
    while not run.finished(lanes):
        steps2 += run.chunk(s2, dt, n_max, n, t2, c2, lanes, 37 * 16)  # budget: no multiple of a sweep
        calls += 1
    assert calls > 20
    assert steps1 == steps2
    assert t1.tobytes() == t2.tobytes() and c1.tobytes() == c2.tobytes()
    assert s1.tobytes() == s2.tobytes()  # the generators end in the same state
    assert 0 < c1.sum() < n


@pytest.mark.parametrize("model,extra", [MODELS[0], MODELS[3]])
def test_row_stopped_mid_batch_resumes_bit_identically(tmp_path, model, extra):
    cfg = _config(model, extra)
    ref = _row(cfg)
    for k in (3, 11):  # stop twice: inside the first batch, then inside a later one
        ctrl = StopAfter(tmp_path, k)
        with pytest.raises(rowstate.RowStopped):
            _row(cfg, ctrl)
        saved = list((tmp_path / "rows").glob("*.npz"))
        assert len(saved) == 1
    resumed = _row(cfg, StopAfter(tmp_path, 10**9))
    _same(ref, resumed)
    # a checkpoint of another config is ignored (the row starts over: also identical)
    other = rowstate.RowControl(tmp_path, "another config", chunk_s=1e-9)
    _same(ref, _row(cfg, other))


def test_max_wall_s_stops_inside_a_batch_and_censors_the_trajectories_in_flight():
    # one batch of 4096 long trajectories (dt far below auto) would take minutes
    cfg = build_config(load=[0.5], noise={"barrier_over_kT": [4]}, method=["langevin"], seed=2,
                       langevin={"dt": 1e-10, "max_wall_s": 0.3, "lanes": 64})
    o = cfg.section("langevin")
    r = ensemble.run_langevin_row(cfg.setup, o, cfg.seed, 0, 0.5, float(cfg.grid().K[0]),
                                  control=rowstate.RowControl(chunk_s=0.05))
    assert r["stop_reason"] == "max_wall_s"
    assert r["wall_time"] < 30.0  # 0.3 s plus a kernel call (the first one loads it); the batch: hours
    wt = r["waiting_times"]
    assert r["n_trajectories"] == wt.size and 64 <= wt.size < 4096  # started ones only
    assert wt["censored"].sum() == r["n_censored"] >= 64 - r["n_events"]  # lanes in flight censored
    assert np.all(wt["t"][wt["censored"]] < r["t_max"])  # at their current age, not at t_max


def test_ams_flux_run_in_bounded_calls_is_bit_identical():
    cfg = build_config(load=[0.5], noise={"barrier_over_kT": [4]}, method=["ams"], seed=4,
                       langevin={"model": "underdamped"}, ams={"particles": 20, "flux_cycles": 30})
    lo, ao = cfg.section("langevin"), cfg.section("ams")
    row = driver.prepare_ams_row(cfg.setup, lo, ao, 0.5, float(cfg.grid().K[0]))
    ss = np.random.SeedSequence([5, 6])
    whole = driver.run_replica(row, ao, 1e9, ss, N=20, nc=30)
    calls = []
    chunked = driver.run_replica(row, ao, 1e9, ss, N=20, nc=30, between=lambda: calls.append(1), budget=50)
    assert len(calls) > 5
    assert whole == chunked
