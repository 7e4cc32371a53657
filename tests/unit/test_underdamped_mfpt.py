"""The exact underdamped solver (rates/underdamped_mfpt.py): discrete structure, limits,
convergence, error estimate, and brute-force Langevin ensembles."""
import math

import numpy as np
import pytest

from noisecontact.contact.cone import Cone
from noisecontact.contact.flat import FlatPunch
from noisecontact.contact.sphere import Sphere
from noisecontact.rates import underdamped_mfpt as U
from noisecontact.rates.mfpt import contact_log_mfpt

LANDSCAPES = {"sphere": Sphere(100e-6, 1e6, 0.04), "flat": FlatPunch(20e-6, 1e6, 0.04),
              "cone": Cone(10.0, 1e6, 0.04)}


def _problem(geo, s, barrier, r):
    ls = LANDSCAPES[geo]
    a = ls.analyze(np.array([s]))
    beta = barrier / float(a.barrier[0])
    eps = r * r / float(a.k1[0])  # omega_b tau_L = sqrt(eps k1)
    return ls, a, beta, eps


def _grid(geo, s, barrier, r, nx=40, nw=16):
    ls, a, beta, eps = _problem(geo, s, barrier, r)
    return U._Grid(a.coeffs[0], a.x1[0], a.x2[0], 0.5 * a.x1[0], ls.x_wall, beta, eps, nx, nw)


@pytest.mark.parametrize("geo,s", [("sphere", 0.5), ("flat", 0.5), ("flat", 0.9), ("cone", 0.3)])
@pytest.mark.parametrize("barrier,r", [(3.0, 0.01), (20.0, 1.0), (40.0, 100.0)])
def test_boltzmann_density_is_stationary_to_roundoff(geo, s, barrier, r):
    # K g is the net inflow of each cell for rho = pi g; g = 1 is the discrete Boltzmann
    # density.  Only the cells next to the absorbing face may lose mass; everywhere else the
    # residual must be round-off of the row's entries (not a truncation error).
    G = _grid(geo, s, barrier, r)
    K, out = U._assemble(G)
    one = np.ones(K.shape[0])
    resid = K @ one
    scale = abs(K) @ one
    inner = np.arange(K.shape[0]) >= G.nw  # cells not touching x = b
    assert np.max(np.abs(resid[inner]) / scale[inner]) < 1e-13
    # mass: the only sink is the outflux through x = b (column sums of K + out vanish)
    col = one @ K + np.ones(G.nw) @ out
    assert np.max(np.abs(col) / (one @ abs(K))) < 1e-13
    assert np.all(G.pi > 0)


def test_solver_switch_at_weak_friction_is_robust_to_rounding():
    # omega_b tau_L = 3 from a config arrives as 2.9999999999999996 for the sphere (unit
    # conversions); it got the (x, w) grid while the flat punch's 3.0 got the energy grid,
    # and the quick benchmark's "40 kT miss" was the (x, w) grid's.  One switch, to 1e-9.
    for r in (3.0, 2.9999999999999996, 3.0000000000000004, 30.0):
        assert U.uses_energy_grid(r) and U.grid_sizes(r) == (U.EGRID_NX, 0)
    assert not U.uses_energy_grid(2.99) and U.grid_sizes(2.99)[1] > 0
    # the (x, w) estimate's floor: 0.1 of the Richardson steps up to r = 1, all of them at 3
    assert U.xw_floor(0.01) == U.xw_floor(1.0) == 0.1 and U.xw_floor(2.9999999) == 1.0
    assert 0.1 < U.xw_floor(2.0) < 1.0


def test_overdamped_limit_matches_exact_quadrature():
    # omega_b tau_L -> 0: T -> the overdamped MFPT (rates/mfpt.py, ~1e-10 accurate).  The
    # leading correction is the kinetic boundary layer at the absorbing point, O(r) (measured
    # +1.45e-3 in ln T at r = 0.01, 5 kT, i.e. ~0.15 r): at r = 0.002 it is below 5e-4, so
    # the tolerance 2e-3 is mostly the solver's own accuracy budget.  Half the default
    # resolution (4x cheaper; its estimate must still be below 2e-3); the sphere at 5 kT
    # through the method's SI adapter is test_methods_underdamped.py's.
    for geo, barrier in (("sphere", 20.0), ("flat", 5.0)):
        ls, a, beta, eps = _problem(geo, 0.5, barrier, 0.002)
        o = U.underdamped_log_rates(ls, np.array([0.5]), beta, eps, 0.5, resolution=0.5, quasi_stationary=False)
        od = contact_log_mfpt(ls, np.array([0.5]), np.array([beta]), 0.5)[0]
        assert abs(o["log_mfpt"][0] - od) < 2e-3, (geo, barrier, o["log_mfpt"][0] - od)
        assert o["rel_error"][0] < 2e-3


def test_kinetic_boundary_layer_correction_grows_linearly():
    # the O(r) Milne-layer correction to the overdamped MFPT: about r * 0.15 at 5 kT here
    # (T longer: the absorbing face is effectively moved outward by ~1.46 mean free paths)
    ls, a, beta, eps1 = _problem("sphere", 0.5, 5.0, 0.01)
    od = contact_log_mfpt(ls, np.array([0.5]), np.array([beta]), 0.5)[0]
    d = []
    for r in (0.01, 0.02):  # half the default resolution: estimates ~1e-5, far below d
        eps = r * r / float(a.k1[0])
        o = U.underdamped_log_rates(ls, np.array([0.5]), beta, eps, 0.5, resolution=0.5, quasi_stationary=False)
        assert o["rel_error"][0] < 1e-4
        d.append(o["log_mfpt"][0] - od)
    assert 0 < d[0] < d[1]
    assert 1.6 < d[1] / d[0] < 2.4  # linear in r (plus the O(r^2) term)


def test_grid_convergence_is_second_order():
    ls, a, beta, eps = _problem("sphere", 0.5, 5.0, 1.0)
    vals = [U.solve_point(a.coeffs[0], a.x1[0], a.x2[0], 0.5 * a.x1[0], ls.x_wall, beta, eps,
                          60 * f, 24 * f, want_qs=False).log_mfpt for f in (1, 2, 4)]
    ratio = (vals[1] - vals[0]) / (vals[2] - vals[1])
    assert 3.0 < ratio < 6.5, ratio  # 4 for second order


def test_error_estimate_covers_the_error_of_a_coarser_solve():
    ls, a, beta, eps = _problem("sphere", 0.5, 5.0, 1.0)
    lo = U.underdamped_log_rates(ls, np.array([0.5]), beta, eps, 0.5, resolution=0.5, quasi_stationary=False)
    hi = U.underdamped_log_rates(ls, np.array([0.5]), beta, eps, 0.5, resolution=1.0, quasi_stationary=False)
    true = abs(math.expm1(lo["log_mfpt"][0] - hi["log_mfpt"][0]))
    assert true <= lo["rel_error"][0] + hi["rel_error"][0]
    assert hi["rel_error"][0] < 1e-3  # the default resolution meets the target here


def test_full_and_core_solves_agree_where_both_apply(monkeypatch):
    ls, a, beta, eps = _problem("sphere", 0.5, 17.0, 1.0)
    args = (a.coeffs[0], a.x1[0], a.x2[0], 0.5 * a.x1[0], ls.x_wall, beta, eps, 120, 48)
    monkeypatch.setattr(U, "CORE_BARRIER", 100.0)
    full = U.solve_point(*args)
    monkeypatch.setattr(U, "CORE_BARRIER", 0.0)
    core = U.solve_point(*args)
    assert full.solve == "full" and core.solve == "core"
    assert abs(full.log_mfpt - core.log_mfpt) < 1e-5
    assert abs(full.log_rate_qs - core.log_rate_qs) < 1e-5


def test_quasi_stationary_rate_differs_from_mfpt_at_low_barrier_only():
    ls, a, beta, eps = _problem("sphere", 0.5, 1.0, 1.0)
    p = U.solve_point(a.coeffs[0], a.x1[0], a.x2[0], 0.5 * a.x1[0], ls.x_wall, beta, eps, 120, 48)
    assert abs(p.log_mfpt + p.log_rate_qs) > 0.02  # lambda T != 1 at 1 kT
    ls, a, beta, eps = _problem("sphere", 0.5, 12.0, 1.0)
    p = U.solve_point(a.coeffs[0], a.x1[0], a.x2[0], 0.5 * a.x1[0], ls.x_wall, beta, eps, 120, 48)
    assert abs(p.log_mfpt + p.log_rate_qs) < 1e-4  # ... and = 1 to ~exp(-barrier) at 12 kT


def test_kramers_turnover_shape():
    # at fixed barrier frequency, rate / omega_b rises with friction (energy diffusion),
    # peaks near omega_b tau_L ~ 1 and falls as 1/friction (spatial diffusion)
    ls, a, beta, _ = _problem("cone", 0.5, 5.0, 1.0)
    k1 = float(a.k1[0])
    log_T_omega = []
    for r in (0.1, 1.0, 30.0):
        eps = r * r / k1
        log_T = U.solve_point(a.coeffs[0], a.x1[0], a.x2[0], 0.5 * a.x1[0], ls.x_wall, beta, eps, 80, 32,
                              want_qs=False).log_mfpt + 0.5 * math.log(beta * eps)
        log_T_omega.append(log_T + 0.5 * math.log(k1 / eps))  # omega_b tau0 = sqrt(k1 / eps)
    assert log_T_omega[1] < log_T_omega[0] and log_T_omega[1] < log_T_omega[2]


def _langevin_config(geo, s, barrier, r):
    from noisecontact import parse_config

    geos = {"sphere": "{geometry: sphere, E_star: 1.0e6, W: 0.04, R: 100.0e-6}",
            "flat": "{geometry: flat, E_star: 1.0e6, W: 0.04, punch_radius: 20.0e-6}",
            "cone": "{geometry: cone, E_star: 1.0e6, W: 0.04, beta_deg: 10}"}

    def cfg(tau_L):
        return parse_config(f"""
contact: {geos[geo]}
particle: {{m: 4.2e-9, tau_L: {tau_L}}}
sweep: {{load: {{reduced: [{s}]}}, noise: {{barrier_over_kT: [{barrier}]}}}}
method: [mfpt]
""")

    ls = cfg(0.01).setup.landscape
    k1 = float(ls.analyze(np.array([s])).k1[0])
    omega_b = math.sqrt(k1 * ls.energy_scale / (ls.length_scale**2 * 4.2e-9))
    return cfg(r / omega_b)


@pytest.mark.slow
@pytest.mark.parametrize("geo,r", [("sphere", 1.0), ("sphere", 10.0), ("sphere", 100.0), ("cone", 10.0),
                                   ("flat", 3.0)])
def test_agrees_with_brute_force_langevin(geo, r):
    # BAOAB ensembles of the same model (`langevin`, model: underdamped; start x2 with Maxwell
    # velocities, absorbed at x <= b): within 3 standard errors at 4 kT (its dt bias is
    # below 0.5% by construction; the exact solver's error is far below the 3% standard error)
    from noisecontact.langevin import ensemble
    from noisecontact.langevin.options import parse_langevin

    cfg = _langevin_config(geo, 0.5, 4.0, r)
    setup = cfg.setup
    K = float(cfg.grid().K[0])
    opts = parse_langevin({"model": "underdamped", "target_rel_error": 0.03, "store_waiting_times": False})
    L = ensemble.run_langevin_row(setup, opts, 7, 0, 0.5, K)
    assert L["stop_reason"] == "target"
    beta = setup.landscape.energy_scale / float(setup.kT_eff(K))
    eps = setup.tau_L / setup.time_scale
    o = U.underdamped_log_rates(setup.landscape, np.array([0.5]), beta, eps, setup.absorb_at,
                                resolution=0.5, quasi_stationary=False)
    exact = math.exp(-o["log_mfpt"][0]) / setup.time_scale
    assert abs(L["rate"] - exact) < 3 * L["rate_stderr"], (L["rate"], L["rate_stderr"], exact)


# ---- the energy grid (weak friction, omega_b tau_L >= WEAK_FRICTION) ----

def _egrid(geo, s, barrier, r, nx=24, growth=0.32):
    ls, a, beta, eps = _problem(geo, s, barrier, r)
    return U._EnergyGrid(a.coeffs[0], a.x1[0], a.x2[0], 0.5 * a.x1[0], ls.x_wall, beta, eps, nx, growth)


@pytest.mark.parametrize("geo,s", [("sphere", 0.5), ("flat", 0.5), ("cone", 0.3)])
@pytest.mark.parametrize("barrier,r", [(3.0, 10.0), (40.0, 100.0)])
def test_energy_grid_boltzmann_density_is_stationary_to_roundoff(geo, s, barrier, r):
    # cells bounded by energy levels: the Hamiltonian flux of the Boltzmann density along a
    # band is the same at every x-face (int e^-E dE over the band), the turning and wall
    # fluxes are the differences, and the energy and w = 0 conductances are symmetric, so
    # g = 1 is stationary to round-off everywhere except the column at the absorbing face
    G = _egrid(geo, s, barrier, r)
    K, out = G.assemble()
    one = np.ones(G.N)
    resid = K @ one
    scale = abs(K) @ one
    k0 = G.idx[0]
    inner = np.ones(G.N, bool)
    inner[k0[k0 >= 0]] = False
    assert np.max(np.abs(resid[inner]) / scale[inner]) < 1e-13
    col = one @ K + np.ones(G.ne) @ out  # the only sink is the outflux through x = b
    assert np.max(np.abs(col) / (one @ abs(K))) < 1e-13
    assert np.all(G.cell_pi() > 0)
    assert np.isclose(G.start_weights().sum(), 1.0, rtol=0, atol=1e-12)


def _egrid_log_mfpt(geo, barrier, r, nx, growth):
    ls, a, beta, eps = _problem(geo, 0.5, barrier, r)
    return U.solve_point_energy(a.coeffs[0], a.x1[0], a.x2[0], 0.5 * a.x1[0], ls.x_wall, beta, eps, nx, growth,
                                want_qs=False).log_mfpt


def test_energy_grid_x_convergence_is_second_order():
    # x-cells graded geometrically toward the saddle x1 (the separatrix layer spreads like
    # |x - x1| from it): second order in x (measured ratio 3.5 here, 4.0 for the cone at 30)
    vals = [_egrid_log_mfpt("sphere", 20.0, 100.0, nx, 0.16) for nx in (30, 60, 120)]
    ratio = (vals[1] - vals[0]) / (vals[2] - vals[1])
    assert 2.5 < ratio < 6.5, (vals, ratio)  # 4 for second order


def test_energy_grid_start_is_second_order_at_low_barrier():
    # the start at x2 interpolates each band's cells by their own measure centroids: at 1 kT
    # (where the MFPT depends most on the start) the change from 120 to 240 x-cells at growth
    # 0.04 is 2.4e-4 in ln T (it was 2.5e-3 with weights from the column midpoints, first
    # order in the cells cut by phi next to x2)
    d = _egrid_log_mfpt("sphere", 1.0, 100.0, 240, 0.04) - _egrid_log_mfpt("sphere", 1.0, 100.0, 120, 0.04)
    assert abs(d) < 6e-4, d


def test_energy_grid_error_estimate_covers_the_error_of_a_coarser_solve():
    ls, a, beta, eps = _problem("sphere", 0.5, 20.0, 100.0)
    # the coarser solve (no growth halvings below resolution 1)
    lo = U.underdamped_log_rates(ls, np.array([0.5]), beta, eps, 0.5, resolution=0.5, quasi_stationary=False)
    assert lo["growth"][0] == 0.16
    hi = U.underdamped_log_rates(ls, np.array([0.5]), beta, eps, 0.5, resolution=1.0, quasi_stationary=False)
    true = abs(math.expm1(lo["log_mfpt"][0] - hi["log_mfpt"][0]))
    assert true <= lo["rel_error"][0] + hi["rel_error"][0], (true, lo["rel_error"][0], hi["rel_error"][0])
    assert hi["rel_error"][0] < 2e-3


@pytest.mark.slow
@pytest.mark.parametrize("geo", ["sphere", "flat"])
def test_energy_grid_agrees_with_phase_space_grid_at_moderate_friction(geo):
    # at omega_b tau_L = 3 both discretisations apply: the energy grid (the method's choice
    # there) and the (x, w) grid, extrapolated in both directions from its default
    # 480 x 112 cells (hx, hw: halved in x, in w; the raw solve's w error is 4e-3 at the
    # punch, so a raw (x, w) solve is no yardstick: that was the strict xfail of the
    # previous session, 9.9e-4 against a raw 360 x 288 solve with its x change only).
    # Tolerance: the energy grid's estimate plus 0.1 of the (x, w) Richardson steps (the
    # (x, w) estimate below r = 1; at 5 kT it holds at r = 3: measured, punch, the
    # extrapolations from 480 x 112 and 960 x 224 agree within 1e-4, the steps are 4e-3)
    ls, a, beta, eps = _problem(geo, 0.5, 5.0, 3.0)
    new = U.underdamped_log_rates(ls, np.array([0.5]), beta, eps, 0.5, quasi_stationary=False)
    args = (a.coeffs[0], a.x1[0], a.x2[0], 0.5 * a.x1[0], ls.x_wall, beta, eps)
    f, hx, hw = (U.solve_point(*args, nx, nw, want_qs=False).log_mfpt for nx, nw in ((480, 112), (240, 112), (480, 56)))
    cx, cw = (f - hx) / 3.0, (f - hw) / 3.0
    shift = 0.5 * math.log(beta * eps)
    diff = abs(new["log_mfpt"][0] - (f + cx + cw + shift))
    assert diff < new["rel_error"][0] + 0.1 * (abs(cx) + abs(cw)), (diff, new["rel_error"][0], cx, cw)


def test_energy_grid_adaptive_growth_halving():
    # the growth halvings (`_energy_grid_adaptive`) on a synthetic error model ln T(nx, g) =
    # 1 + a g^p + b (30/nx)^2, cells ~ nx / g: halves g while the estimate is above the
    # tolerance, stops at the cell cap, never where the x part alone exceeds it, and
    # keeps the first four solves (the same value and estimate) when it does not refine
    from types import SimpleNamespace

    def fake(a, p, b):
        calls = []

        def solve(nx, g):
            calls.append((nx, g))
            v = 1.0 + a * g**p + b * (30.0 / nx) ** 2
            return SimpleNamespace(log_mfpt=v), int(nx / g)

        return solve, calls

    solve, calls = fake(0.05, 1.2, 1e-4)
    base, _ = U._energy_grid_adaptive(solve, 240, 0.04, False, ("log_mfpt",), None, 10**9)
    assert len(calls) == 4
    solve, calls = fake(0.05, 1.2, 1e-4)
    res, g = U._energy_grid_adaptive(solve, 240, 0.04, False, ("log_mfpt",), 1e-3, 10**9)
    v, est = res["log_mfpt"]
    assert est <= math.log1p(1e-3) < base["log_mfpt"][1]
    h = round(math.log2(0.04 / g))  # halvings; the half-x solve only where the rule may stop
    assert g < 0.04 and 4 + h + 1 <= len(calls) <= 4 + 2 * h
    assert abs(v - 1.0) < 1e-10  # pure powers: both extrapolations exact (the g -> 0, nx -> inf limit is 1)
    # the cell cap: nx / g = 240 / 0.02 = 12000 cells would be next
    solve, calls = fake(0.05, 1.2, 1e-4)
    res, g = U._energy_grid_adaptive(solve, 240, 0.04, False, ("log_mfpt",), 1e-3, 11999)
    assert g == 0.04 and len(calls) == 4 and res == base
    # the x change alone above the tolerance: no growth halving
    solve, calls = fake(1e-4, 1.2, 0.3)
    res, g = U._energy_grid_adaptive(solve, 240, 0.04, False, ("log_mfpt",), 1e-3, 10**9)
    assert g == 0.04 and len(calls) == 4 and res["log_mfpt"][1] > math.log1p(1e-3)


def _adaptive_every_half_x(solve, ex, gr, wall, keys, tolerance, max_cells):
    """The halving rule with the half-x solve at every growth (the rule before the intermediate
    half-x solves were skipped), for the comparison below."""
    g = gr
    pts = {(n, h): solve(n, h) for n, h in ((ex, gr), (ex, 2 * gr), (ex, 4 * gr), (ex // 2, gr))}
    while True:
        parts = {k: U._energy_grid_parts(*(getattr(pts[n, h][0], k) for n, h in
                                           ((ex, g), (ex, 2 * g), (ex, 4 * g), (ex // 2, g))), wall) for k in keys}
        tol = math.log1p(tolerance)
        need = [k for k, (_v, eg, exs) in parts.items() if math.isfinite(eg + exs) and eg + exs > tol and exs < tol]
        n1, n2 = pts[ex, g][1], pts[ex, 2 * g][1]
        if not need or n1 * n1 / n2 > max_cells:
            break
        g = 0.5 * g
        pts[ex, g], pts[ex // 2, g] = solve(ex, g), solve(ex // 2, g)
    return {k: (v, eg + exs) for k, (v, eg, exs) in parts.items()}, g


def test_energy_grid_adaptive_skips_only_unused_half_x_solves():
    # skipping the intermediate half-x solves changes no decision and no value: the same
    # final growth and the same (value, estimate) to the bit as the rule that solves them
    # all, over growth-limited, x-limited, mixed and capped synthetic error models, and one
    # whose x part rises as the growth shrinks (interaction -0.6 g / nx: the x part reaches the
    # tolerance at g = 0.02 after 0.04; skipping on the x part measured at 0.04 halved on to
    # 0.0025 in 9 solves where the rule stops at 0.02 in 6)
    from types import SimpleNamespace

    def fake(a, p, b, q=2.0, c=None):
        c = 0.3 * a * b if c is None else c
        calls = []

        def solve(nx, g):
            calls.append((nx, g))
            return SimpleNamespace(log_mfpt=1.0 + a * g**p + b * (30.0 / nx) ** q + c * g / nx), int(nx / g)

        return solve, calls

    skipped = 0
    for a, p, b, c, cap in ((0.05, 1.2, 1e-4, None, 10**9), (0.2, 0.9, 2e-4, None, 10**9),
                            (0.05, 1.2, 1e-4, None, 30_000), (1e-3, 1.5, 1e-3, None, 10**9),
                            (0.02, 1.6, 5e-4, None, 10**9), (1e-4, 1.2, 0.3, None, 10**9),
                            (0.2, 0.9, 0.0224, -0.6, 10**9)):
        s1, c1 = fake(a, p, b, c=c)
        s2, c2 = fake(a, p, b, c=c)
        new = U._energy_grid_adaptive(s1, 240, 0.04, False, ("log_mfpt",), 1e-3, cap)
        ref = _adaptive_every_half_x(s2, 240, 0.04, False, ("log_mfpt",), 1e-3, cap)
        assert new == ref, (a, p, b, c, cap, new, ref)
        assert set(c1) <= set(c2) and len(c1) <= len(c2)
        skipped += len(c2) - len(c1)
    assert skipped > 0  # at least one model halves more than once


def _egrid_memo(geo, barrier, r):
    ls, a, beta, eps = _problem(geo, 0.5, barrier, r)
    args = (a.coeffs[0], a.x1[0], a.x2[0], 0.5 * a.x1[0], ls.x_wall, beta, eps)
    memo = {}

    def solve(nx, g):
        key = (nx, g, U.EGRID_FINE_START)
        if key not in memo:
            G = U._EnergyGrid(*args, nx, g)
            memo[key] = (U._solve_energy_grid(G, False), G.N)
        return memo[key]

    return solve, memo


def test_energy_grid_meets_its_estimate_at_1kT_without_halvings():
    # sphere, omega_b tau_L = 100, 1 kT, the growth-limited end.  Reference: ln T_a = 3.393806
    # +- 2.2e-4 (extrapolated from 240 x-cells and growth 0.005-0.02 with the levels graded
    # toward E_b only, solves up to 20x the cells of these; docs/rates.md).  With the levels
    # also graded toward the start energy, the four solves from 120 x-cells at growth 0.08
    # (resolution 0.5) give an estimate of 4.0e-4 and a value 1.0e-5 from it (graded toward E_b only:
    # 6.6e-3 and 2.1e-3, and two growth halvings to reach 8.5e-4)
    solve, memo = _egrid_memo("sphere", 1.0, 100.0)
    adapt, g1 = U._energy_grid_adaptive(solve, 120, 0.08, False, ("log_mfpt",), 1e-3, 130_000)
    v, est = adapt["log_mfpt"]
    assert g1 == 0.08 and len(memo) == 4 and est < 1e-3, (g1, est)
    assert abs(v - 3.393806) < est + 2.2e-4, (v - 3.393806, est)


def test_energy_grid_growth_order_at_the_punch_1kT():
    # flat punch, omega_b tau_L = 100, 1 kT (start at the wall, the hardest growth point): the
    # change per growth halving at 120 x-cells, 0.32 -> 0.16 -> 0.08.  Measured: 9.9e-3, 3.0e-3 (ratio 3.3;
    # 240 x-cells, 0.16 -> 0.02: ratios 3.1, 4.9, order ~2).  With the levels graded toward
    # E_b only (EGRID_FINE_START = inf, the previous scheme): 2.5e-2, 1.2e-2 (ratio 2.0; at
    # 240 x-cells 1.7, 2.5)
    solve, _ = _egrid_memo("flat", 1.0, 100.0)
    v = [solve(120, g)[0].log_mfpt for g in (0.32, 0.16, 0.08)]
    d1, d2 = v[1] - v[0], v[2] - v[1]
    assert 2.8 < d1 / d2 < 6.0 and abs(d2) < 4e-3, (d1, d2)
    old = U.EGRID_FINE_START
    try:
        U.EGRID_FINE_START = math.inf
        w = [solve(120, g)[0].log_mfpt for g in (0.16, 0.08)]
    finally:
        U.EGRID_FINE_START = old
    assert abs(w[1] - w[0]) > 2.0 * abs(d2), (w[1] - w[0], d2)
