"""system: rolling config, the drift_exact method and rolling_langevin (eq. A5)."""
import math

import numpy as np
import pytest

from noisecontact.config import parse_config
from noisecontact.errors import ConfigError
from noisecontact.methods import get_method
from noisecontact.systems.rolling_kernel import advance, lane_states, maxwell

TWO_PI2 = 2 * math.pi**2


def _lang(rolling_cfg, zeta, mu=1.4, s=0.6, bar=1.5, tre=0.03, dtf=0.05, walkers=256):
    """rolling_langevin at damping ratio zeta = omega mu tau_L (units: lambda = 1 um,
    U_b = 1e-18 J, tau_L = 1 s; the mass sets eps = U_b tau^2 / (m lambda^2))."""
    eps = zeta**2 / (TWO_PI2 * mu)
    c = rolling_cfg(m=1e-6 / eps, mu=mu, bias=f"reduced: [{s}]", noise=f"barrier_over_kT: [{bar}]",
                    method="[rolling_langevin]",
                    extra=f"rolling_langevin: {{walkers: {walkers}, target_rel_error: {tre}, "
                          f"dt_fraction: {dtf}}}\n")
    assert c.setup.omega_tau == pytest.approx(zeta)
    return c, get_method("rolling_langevin").run(c, c.grid())


@pytest.mark.slow
def test_overdamped_langevin_matches_drift_exact(rolling_cfg):
    """zeta = 0.1: the inertial correction is O(zeta^2) ~ 1%, the BAOAB step bias at
    dt = 0.05 mu tau_L is below that; tolerance 4 sigma + 2%."""
    c, r = _lang(rolling_cfg, 0.1)
    col = r.columns
    assert col["converged"][0] == 1
    v, err, ex = col["velocity"][0], col["velocity_stderr"][0], col["velocity_overdamped_exact"][0]
    assert err / v <= 0.03
    assert abs(v - ex) < 4 * err + 0.02 * ex
    assert col["rate"][0] == pytest.approx(v / 1e-6)


def test_inertia_lowers_the_drift(rolling_cfg):
    """At fixed friction a heavier sphere (larger damping ratio) crosses less often
    (Kramers' spatial-diffusion factor < 1; no running state below the retrapping force)."""
    out = []
    for zeta in (0.37, 0.74, 1.2):
        _c, r = _lang(rolling_cfg, zeta, s=0.5, bar=2.0, tre=0.02)
        col = r.columns
        out.append((col["velocity"][0], col["velocity_stderr"][0], col["velocity_overdamped_exact"][0]))
    v, e, ex = map(np.array, zip(*out))
    r, re = v / ex, e / ex  # drift over the overdamped exact drift (the masses differ)
    assert np.all(r < 1 + 3 * re)
    assert r[1] < r[0] - 3 * math.hypot(re[0], re[1])
    assert r[2] < r[1] - 3 * math.hypot(re[1], re[2])
    assert r[2] < 0.8


def test_dimensionless_scaling_and_determinism(rolling_cfg):
    """Only the damping ratio matters at fixed (F/Fc, barrier/kT): two masses and inertia
    factors with equal mu * eps give bit-identical trajectories (the auto step scales too)."""
    _c1, r1 = _lang(rolling_cfg, 0.5, mu=1.4, s=0.5, bar=2.0, tre=0.05)
    _c2, r2 = _lang(rolling_cfg, 0.5, mu=0.35, s=0.5, bar=2.0, tre=0.05)
    # time runs 4x slower for mu = 1.4 (eps 4x smaller): v1 = v2 / 4
    assert r1.columns["velocity"][0] * 4 == pytest.approx(r2.columns["velocity"][0], rel=1e-9)
    _c3, r3 = _lang(rolling_cfg, 0.5, mu=1.4, s=0.5, bar=2.0, tre=0.05)
    assert r3.columns["velocity"][0] == r1.columns["velocity"][0]


def test_initial_velocities_and_streams():
    """Maxwell draws at the requested scale from per-row lane streams; rows differ, a row
    repeats bit for bit."""
    g = maxwell(lane_states(200_000, 0, 1, 5), 200_000, 2.0) / 2.0
    se = 1 / math.sqrt(g.size)
    assert abs(g.mean()) < 5 * se
    assert abs(g.var() - 1) < 5 * math.sqrt(2) * se
    assert not np.array_equal(lane_states(4, 0, 1, 5), lane_states(4, 1, 1, 5))
    np.testing.assert_array_equal(lane_states(4, 3, 1, 5), lane_states(4, 3, 1, 5))


def test_free_particle_kernel_exact_statistics():
    """eps = 0: BAOAB's O step is exact, so the velocity stays Maxwellian at T / mu and the
    mean displacement is zero (and v_x(t) decorrelates with time mu)."""
    n, T, mu = 20_000, 0.3, 1.4
    st = lane_states(n, 0, 2, 9)
    x = np.zeros(n)
    v = maxwell(st, n, math.sqrt(T / mu))
    advance(x, v, st, 400, 0.05, mu, 0.0, 0.0, T)
    assert np.var(v) == pytest.approx(T / mu, rel=5 * math.sqrt(2 / n))
    # <x^2> of an Ornstein-Uhlenbeck velocity process, t = 20: 2 T (t - mu (1 - e^{-t/mu}))
    t = 400 * 0.05
    msd = 2 * T * (t - mu * (1 - math.exp(-t / mu)))
    assert np.mean(x**2) == pytest.approx(msd, rel=6 * math.sqrt(2 / n) + 0.01)  # + O(h^2) splitting


def test_config_grid_and_describe(rolling_cfg):
    c = rolling_cfg(wavelength=50e-6, U_b=0.06e-12, m=4.2e-9, tau_L=1e-3,
                    bias="reduced: [0.5, 0.9]", noise="K: [1.0e-3, 2.0e-3]", method="[drift_exact]")
    g = c.grid()
    Fc = math.pi * 0.06e-12 / 50e-6
    np.testing.assert_allclose(g.load, np.repeat([0.5, 0.9], 2) * Fc)
    np.testing.assert_allclose(g.K, [1e-3, 2e-3, 1e-3, 2e-3])
    d = c.setup.describe()
    assert d["Fc"] == pytest.approx(Fc) and d["inertia_factor"] == 1.4
    res = get_method("drift_exact").run(c, g).columns
    np.testing.assert_allclose(res["rate"], res["velocity"] / 50e-6)
    np.testing.assert_allclose(res["log_rate"], np.log(res["rate"]))
    assert np.all(res["velocity"] < res["free_velocity"])
    c2 = rolling_cfg(bias="newton: [1.0e-12]", noise="barrier_over_kT: [3.0]")
    s = c2.grid().reduced_load[0]
    assert s == pytest.approx(1e-12 / (math.pi * 1e-18 / 1e-6))
    kT = c2.setup.kT_eff(c2.grid().K[0])
    assert 1e-18 * c2.setup.reduced_barrier(s) / kT == pytest.approx(3.0)


def test_config_errors(rolling_yaml):
    with pytest.raises(ConfigError, match="rolling.m"):
        parse_config(rolling_yaml().replace("m: 0.001, ", ""))
    with pytest.raises(ConfigError, match="sweep.bias.reduced"):
        parse_config(rolling_yaml(bias="reduced: [-0.1]"))
    with pytest.raises(ConfigError, match="barrier_over_kT"):
        parse_config(rolling_yaml(bias="reduced: [1.2]"))
    with pytest.raises(ConfigError, match="sweep.bias"):
        parse_config(rolling_yaml(bias="reduced: [0.5], newton: [1.0]"))
    with pytest.raises(ConfigError, match="rolling_langevin.walkers"):
        parse_config(rolling_yaml(extra="rolling_langevin: {walkers: 2}\n"))
    with pytest.raises(ConfigError, match="does not apply"):
        parse_config(rolling_yaml(method="[kramers]"))
    with pytest.raises(ConfigError, match="sweep.noise"):  # a nearly deterministic slide
        parse_config(rolling_yaml(bias="reduced: [0.999]", noise="K: [1.0e-21]"))


def test_max_wall_s_stops_a_row_and_says_so(rolling_cfg):
    """rolling_langevin.max_wall_s, as langevin's: checked after every kernel call, the row
    keeps what it measured and records stop_reason = max_wall_s.  A cap the first call
    exceeds stops the burn-in (nothing measured: velocity NaN); with no burn-in and an
    unreachable target the row stops inside its measurement with a finite velocity, within
    a second of the cap (10 kernel calls of 2000 steps x 16 walkers are ~ms each)."""
    def run(extra):
        c = rolling_cfg(bias="reduced: [0.5]", noise="barrier_over_kT: [2.0]", method="[rolling_langevin]",
                        extra="rolling_langevin: {walkers: 16, chunk_steps: 2000, " + extra + "}\n")
        return get_method("rolling_langevin").run(c, c.grid())

    col = run("max_wall_s: 1.0e-9").columns
    assert col["stop_reason"][0] == b"max_wall_s" and col["converged"][0] == 0
    assert math.isnan(col["velocity"][0]) and col["sim_time"][0] == 0
    r = run("max_wall_s: 0.3, burn_in: 0, target_rel_error: 1.0e-4")
    col = r.columns
    assert col["stop_reason"][0] == b"max_wall_s" and col["converged"][0] == 0
    assert np.isfinite(col["velocity"][0]) and col["sim_time"][0] > 0
    assert 0.3 <= col["wall_time"][0] < 1.3
    assert any("max_wall_s reached" in w and "not reproducible" in w for w in r.warnings)
    with pytest.raises(ConfigError, match="rolling_langevin.max_wall_s"):
        rolling_cfg(method="[rolling_langevin]", extra="rolling_langevin: {max_wall_s: 0}\n")


def test_max_wall_s_null_is_the_default(rolling_cfg):
    # `max_wall_s: null` means no cap, as langevin.max_wall_s (it was rejected: "got None")
    c = rolling_cfg(method="[rolling_langevin]", extra="rolling_langevin: {max_wall_s: null}\n")
    assert c.setup.langevin.max_wall_s == math.inf
