"""Ramp rows like clamp rows (docs/ramps.md, "Long rows"): bounded kernel calls give the
numbers of one call bit for bit, a row stopped between calls resumes bit-identically from its
checkpoint, max_wall_s stops a row with its pulls so far (the ones in flight censored), and
t_max censors the pulls still intact after t_max; the Kaplan-Meier statistics of censored
pulls, and fit-events on them."""
from __future__ import annotations

import numpy as np
import pytest

from _rowstop import StopAfter

from noisecontact import rowstate
from noisecontact.config import parse_config
from noisecontact.langevin.ramp import run_ramp_row
from noisecontact.methods.ramp import kaplan_meier_moments, ramp_summary, run_ramp_langevin
from noisecontact.testing import ramp_yaml


def _cfg(model="overdamped", **lv):
    opts = dict(dict(model=model, target_rel_error=0.1, batch_trajectories=40, lanes=16), **lv)
    start = {"reduced": 0.5} if model == "underdamped" else None
    extra = {"particle": {"tau_L": 0.01 * (0.1 / 134.0)}} if model == "underdamped" else {}  # omega_b tau_L ~ 0.1
    rate = 3e-3 if model == "contact" else 3e-2  # contact: tau_c = 16 tau0; ~3000 steps per pull
    return parse_config(ramp_yaml(rates=[rate], noise={"barrier_over_kT": [8.0]}, start=start, method=["langevin"],
                                  seed=4, langevin=opts, **extra))


def _row(cfg, control=None):
    g = cfg.grid()
    r = run_ramp_row(cfg.setup, cfg.section("langevin"), cfg.seed, 2, float(g.reduced_load[0]), float(g.K[0]),
                     float(g.loading_rate[0]), control=control)
    r.pop("wall_time")
    return r


def _same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), k


@pytest.mark.parametrize("model", ["overdamped", "underdamped", "contact"])
def test_ramp_row_in_bounded_calls_stops_and_resumes_bit_identically(tmp_path, model):
    cfg = _cfg(model)
    ref = _row(cfg)  # one kernel call per batch (the first budget covers it)
    assert ref["stop_reason"] == "complete" and ref["n_trajectories"] == 100 and not ref["censored"].any()
    _same(ref, _row(cfg, rowstate.RowControl(chunk_s=1e-9)))  # calls of 1e4 lane-steps
    for k in (2, 7):  # stop twice: inside the first batch, then inside a later one
        with pytest.raises(rowstate.RowStopped):
            _row(cfg, StopAfter(tmp_path, k))
        assert len(list((tmp_path / "rows").glob("*.npz"))) == 1
    _same(ref, _row(cfg, StopAfter(tmp_path, 10**9)))
    # a checkpoint of another config is ignored (the row starts over: also identical)
    _same(ref, _row(cfg, rowstate.RowControl(tmp_path, "another config", chunk_s=1e-9)))


@pytest.mark.parametrize("model", ["overdamped", "underdamped", "contact"])
def test_max_wall_s_keeps_the_pulls_so_far_and_censors_those_in_flight(model):
    cfg = _cfg(model, max_wall_s=1e-9, target_rel_error=0.02)  # 2500 pulls; stop at the first kernel return
    r = _row(cfg, rowstate.RowControl(chunk_s=1e-9))
    assert r["stop_reason"] == "max_wall_s"
    n = r["n_trajectories"]
    assert 16 <= n < 2500 and r["censored"].sum() >= 1  # the 16 lanes' pulls, in flight ones censored
    assert np.all(r["s"][r["censored"]] < 1.0) and np.all(np.isfinite(r["t"]))
    res = run_ramp_langevin(cfg, cfg.grid())  # default calls (~0.2 s): may stop at a batch boundary
    c = res.columns
    assert c["stop_reason"][0] == b"max_wall_s" and c["n_trajectories"][0] < 2500
    assert np.isfinite(c["mean_rupture_load_stderr"][0]) and c["mean_rupture_load_stderr"][0] > 0
    assert res.ragged["rupture_loads"][0]["censored"].sum() == c["n_censored"][0]
    assert any("max_wall_s" in w for w in res.warnings)


def test_t_max_censors_the_pulls_intact_at_the_stop_load():
    """t_max = 40% of the ramp time from P0 = 0: pulls intact at s = 0.4 are censored there
    (rupture_load = 0.4 Pc, time = t_max); the rest are unchanged draws of the same streams."""
    cfg0 = _cfg()
    ramp_time = float((1.0 - 0.0) / (3e-2 / cfg0.setup.time_scale))
    cfg = _cfg(t_max=0.4 * ramp_time)
    full, cut = _row(cfg0), _row(cfg)
    cens = cut["censored"]
    assert 0 < cens.sum() < cens.size and not cut["at_pc"].any()
    np.testing.assert_allclose(cut["s"][cens], 0.4, rtol=1e-3)
    np.testing.assert_allclose(cut["t"][cens], 0.4 * ramp_time, rtol=1e-3)
    # each batch's first pulls (one per lane: 16 of every 40) are the same draws as in the full run
    # (later ones are not: a lane takes the next trajectory when its pull ends, and t_max ends it early)
    first = (np.arange(cens.size) % 40) < 16
    early = full["s"] < cut["s"][cens][0]  # ruptured before the stop step in the full run
    assert np.array_equal(~cens[first], early[first])
    assert np.array_equal(cut["s"][first & ~cens], full["s"][first & ~cens])


def test_kaplan_meier_moments():
    rng = np.random.default_rng(3)
    s = rng.uniform(0.2, 0.9, 500)
    at = np.zeros(500, bool)
    at[:50] = True
    s[at] = 1.0
    m, sd, p, _ = kaplan_meier_moments(s, ~at, at)
    assert abs(m - s.mean()) < 1e-12 and abs(sd - s.std(ddof=1)) < 1e-12 and abs(p - 0.1) < 1e-12  # no censoring: the sample's
    # censored at an independent uniform load: the KM mean of exponential loads (mean 0.25 above 0)
    x = rng.exponential(0.25, 20000)
    c = rng.uniform(0, 1.5, x.size)
    obs, ev = np.minimum(x, c), x <= c
    m, sd, p, _ = kaplan_meier_moments(obs, ev, np.zeros(x.size, bool))
    # mean 0.25 (the restriction to the largest load observed, ~1.5 = 6 means, costs < 0.001):
    # measured 0.2473 (SE ~0.002); the std's KM tail has few pulls at risk: measured 0.241
    assert abs(m - 0.25) < 0.008 and abs(sd - 0.25) < 0.02
    # ramp_summary: without censored pulls the old statistics bit for bit
    a = ramp_summary(s, at, -2.0, [1, 2])
    b = ramp_summary(s, at, -2.0, [1, 2], censored=np.zeros(500, bool))
    assert a == b
