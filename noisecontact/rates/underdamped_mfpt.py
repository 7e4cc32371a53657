"""Exact mean first-passage time and quasi-stationary rate of the `underdamped` model.

The model (noisecontact/langevin/steppers/underdamped.py, dimensionless: x = a/a2(0),
u = U/U_b, time unit tau0 = gamma a2(0)^2 / U_b, friction 1, eps = tau_L / tau0):

    dx = v dt,    eps dv = -u'(x) dt - v dt + sqrt(2 / beta) dW,

started at the well bottom x2 (a_p for the flat punch) with a Maxwell velocity (the start
of `langevin` with `model: underdamped`, langevin/ensemble.py), absorbed when x <= b =
absorb_at * x1 (in the continuum a walker reaches b only moving inward, v < 0),
reflected elastically (v -> -v) at the punch wall.

Units of the solver.  With the thermal velocity w = v sqrt(beta eps), phi = beta (u - u2)
(kT units, zero at the well bottom) and the time t_a = t / sqrt(beta eps), the backward
(Pontryagin) operator is

    L = w d/dx - phi'(x) d/dw + g (d^2/dw^2 - w d/dw),   g = sqrt(beta / eps),

so omega_b / g = sqrt(eps k1) = omega_b tau_L (the `damping_ratio`), and
T / tau0 = sqrt(beta eps) T_a.

Discretisation (why).  A conservative finite-volume scheme for the forward (Kramers)
operator on a graded (x, w) grid, written for the ratio g = rho / rho_B to the Boltzmann
density rho_B = exp(-phi - w^2/2):

* every face flux is (exact cell integral of the Boltzmann flux) x (g interpolated to the
  face): x-faces  int_cell w M dw * exp(-phi(x_f)) * g_f,  w-faces  -int_cell phi' e^-phi dx
  * M(w_f) * g_f, and the Ornstein-Uhlenbeck flux -g int_cell e^-phi dx * M(w_f) dg/dw.
  With g = 1 the x- and w-face fluxes of each cell cancel identically (the two cell
  integrals are the same differences of exp(-phi) and M), so the discrete Boltzmann
  density is stationary to round-off (tests/unit/test_underdamped_mfpt.py checks it):
  no effective-temperature error for exp(-barrier/kT) to magnify.  Mass is conserved
  exactly (fluxes are antisymmetric), so the absorbing face is the only sink.
* the face values of g are upwind-biased quadratic (QUICK, third-order face values):
  little numerical diffusion across energy shells, which is what smears the
  energy-diffusion layer in first-order upwinding; the scheme is second order overall.
* the x-face values blend centred and upwind-biased interpolation by the ratio of the
  mean free path to the cell (see `_assemble`): the overdamped limit is kept (plain
  upwinding adds a numerical diffusion that swamps the physical one at strong friction).
* the grid in x is graded by sqrt(phi'^2 + |phi''|) (energy resolution along the orbit,
  the thermal width at the barrier) plus one mean free path at the absorbing face (the
  kinetic boundary layer); the w grid is uniform with no node at w = 0, so the
  half-range absorbing condition (no inflow through x = b for w > 0) is imposed exactly.
  The Ornstein-Uhlenbeck conductances make the discrete diffusion constant kT/gamma exact.

Conditioning.  exp(-barrier/kT) makes the absorbing operator nearly singular, and round-off
in any stored operator leaks mass at a relative rate ~1e-16 x (local rates), which beats
the escape rate above ~20 kT.  Two solves avoid this:

* `full` (barrier <= CORE_BARRIER): the steady state with the start distribution as
  source; MFPT = its total mass (the mass functional equals T(x2, w) averaged over the
  Maxwell distribution).  The quasi-stationary rate is the smallest eigenvalue (shift-invert
  with the same LU; ARPACK with a 6-vector Krylov basis, EIGS_NCV: 7-10 back-substitutions).
* `core` (higher barriers): g = 1 is imposed on the deep well (energies below
  barrier - CORE_DEPTH kT), which removes the near-null mode; the outflux over the
  population is the quasi-stationary rate, and MFPT = 1/rate, both to a relative
  ~exp(-CORE_DEPTH) and exp(-barrier) (the difference of MFPT and 1/lambda).

Far downhill past the barrier the walker only slides: when the drop from the barrier top to
b exceeds SLIDE_DEPTH kT the grid stops where it is SLIDE_DEPTH and the walkers leaving
there are followed to b along the damped deterministic trajectory (their return needs
SLIDE_DEPTH kT against the force: probability ~exp(-SLIDE_DEPTH); neglecting the noise on
the slide errs by ~phi''/phi'^2 of the slide time).

Strong-friction limit.  As omega_b tau_L -> 0 the MFPT tends to the overdamped quadrature
(rates/mfpt.py), but the leading correction is O(omega_b tau_L), not O((omega_b tau_L)^2):
a kinetic (Milne) layer one mean free path thick at the absorbing point moves it outward
by ~1.46 mean free paths (measured +1.45e-3 in ln T at omega_b tau_L = 0.01, sphere,
P/Pc = 0.5, 5 kT, linear in omega_b tau_L; tests/unit/test_underdamped_mfpt.py).

Energy grid (weak friction, omega_b tau_L >= WEAK_FRICTION).  At weak friction the density
is nearly a function of the energy E = phi + w^2/2 and the rate is set by a thin layer at
the separatrix E = E_b; a tensor (x, w) grid cuts that curved layer obliquely and smears it.
There the cells are [x_i, x_i+1] x [E_j, E_j+1] x {w > 0, w < 0}, with x-faces at x1 and x2
so that phi is monotone in every column (each cell's phase-space region is connected):

* the x-flux of the Boltzmann density through a face over a band is int e^-E dE over the
  band's part above phi(x_f): the same at every face where the band is full, so transport
  along a band moves no mass across energy levels (no numerical diffusion across the
  layer); the band's turning points (w = 0) take the difference of the face fluxes to the
  other sheet, the punch wall reflects the face flux into it.  g at the faces: linear
  upwind along the band (second order) where both upwind cells are full, the cell value
  next to turning points and the absorbing face; at a turning segment the mean of the two
  sheets' values (g is continuous at w = 0), extrapolated along the band to the segment's
  flux centroid.
* the Ornstein-Uhlenbeck flux across an energy level at fixed x is -gamma e^-E |w| dg/dE:
  conductance gamma e^-E_j int sqrt(2 (E_j - phi)) dx over the column, over the spacing of
  the cells' measure centroids; between the sheets across w = 0, gamma int e^-phi dx over
  twice the cell's mean speed.  All symmetric: with g = 1 every cell balances exactly, the
  discrete Boltzmann density is stationary to round-off (tested), mass is conserved and the
  absorbing face is the only sink.  Cell measures int int e^-E / |w| dE dx are exact in E
  (erfcx) and Gauss-Legendre in x with the square-root ends mapped out.
* near the saddle (x1, E_b) the layer is a function of (E - E_b) / |x - x1| (its width
  grows with the time along the orbit from the saddle, where the speed vanishes): the
  level spacing grows geometrically from EGRID_FINE at E_b (ratio 1 + growth, capped at
  EGRID_COARSE x growth / EGRID_GROWTH, so that halving the growth halves every spacing)
  and the x-cells are graded geometrically toward x1.
* the start energy phi(x2) = 0 (the well bottom; the punch wall): the levels are also graded
  geometrically toward it, from EGRID_FINE_START (the spacing is the smallest of the two
  geometric laws and the cap), in the full solve only (above CORE_BARRIER the core solve
  imposes g = 1 there and the start does not enter).  The start's Maxwell density
  e^-E / |w| is singular where the bands turn, and T varies fastest with E at the bottom;
  with the levels graded toward E_b only, the few coarse bottom levels carried most of the
  growth error at low barriers and the growth order was 1.0-1.7 and irregular (punch,
  omega_b tau_L = 100, 1 kT, 240 x-cells, changes per halving 0.16 -> 0.02: 1.2e-2, 7.2e-3,
  2.9e-3; graded: 3.2e-3, 1.0e-3, 2.1e-4), so the four solves now meet 1e-3 at 1 and 5 kT
  at weak friction without growth halvings (docs/rates.md, "Start grading").
* the start (x2, Maxwell velocities): per band the Maxwell probability of its energies at
  x2, on the band's cells in the two columns around x2 with the linear weights of the
  cells' own measure centroids (x2 is a face; at the punch wall, extrapolated from the last
  two columns).  Weights from the column midpoints were first order in the cells cut by
  phi next to x2: that was the MFPT's dominant x error at low barriers (sphere, 1 kT,
  omega_b tau_L = 100: the x-halving change fell from 2.5e-3 to 2.4e-4).
* measured orders: x second order or better (ratios 4.4-9 per halving; 2.9 at the punch
  wall); growth ~2 at weak friction and low barriers with the start grading (ratios 3.1-5.7
  per halving), lower and irregular at omega_b tau_L = 3 (the first-order cut cells next to
  the turning points, where g varies along the column at fixed E) and at 20-40 kT (the
  saddle corner): not a fixed power, so the growth order is measured per point
  (`_energy_grid_extrapolation`).

Accuracy (rate error estimate `rel_error`, checked against solves at 2x resolution in
scripts/bench_underdamped.py; CPU seconds per point on one core at the default
resolution): see docs/rates.md for the measured table.
* omega_b tau_L < WEAK_FRICTION, (x, w) grid, 1-40 kT, sphere, flat punch, cone: estimate
  <= ~3e-4 at omega_b tau_L <= 1 (measured errors a few 1e-6), 4-10 CPU s; between 1 and 3
  the estimate's floor rises to the whole Richardson step (`xw_floor`; at r = 3, 40 kT the
  extrapolated value is 1.0e-3 off, the raw 480 x 112 solve 2e-5).
* omega_b tau_L >= WEAK_FRICTION, energy grid: four solves (nx, g), (nx, 2g), (nx, 4g),
  (nx/2, g) at nx = EGRID_NX, g = 0.04 up to 10 kT and 0.08 above; where that estimate
  exceeds EGRID_ADAPT_TOL (its x part alone does not), the growth is halved (one more solve,
  (nx, g/2), and (nx/2, g/2) at the growth where the rule may stop) while the next solve stays
  within EGRID_ADAPT_CELLS cells
  (x resolution^2 at resolution >= 1; below, no halvings): the low-barrier points, whose solves are small
  (`_energy_grid_adaptive`).  docs/rates.md has the measured errors against 2x resolution
  and against much finer reference solves.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.special import erfcx, ndtr

from ..contact.base import reduced_curvature, reduced_energy, reduced_force

WEAK_FRICTION = 3.0  # omega_b tau_L from which the energy grid is used (see `uses_energy_grid`)
CORE_BARRIER = 16.0  # above this barrier (kT) the core solve is used
CORE_DEPTH = 14.0  # kT below the barrier where g = 1 is imposed
EGRID_FINE = 1e-4  # energy grid: finest level spacing at E_b (kT) and x-grading scale at x1
EGRID_FINE_START = 1e-3  # energy grid: finest level spacing at the start energy phi(x2) = 0 (kT; full solve)
EGRID_COARSE = 0.3  # energy grid: largest level spacing (kT) at growth EGRID_GROWTH (scales with it)
EGRID_NX = 240  # energy grid: x-cells at resolution 1
EGRID_GROWTH = 0.08  # energy grid: geometric growth of the level spacing away from E_b
EGRID_GROWTH_LOW = 0.04  # ... at barriers <= EGRID_LOW_BARRIER kT (the growth error dominates there)
EGRID_LOW_BARRIER = 10.0
EGRID_ADAPT_TOL = 1e-3  # energy grid: halve the growth while the estimate (not its x part alone) exceeds this ...
EGRID_ADAPT_CELLS = 700_000  # ... and the next solve has at most this many cells (x resolution^2; none below 1)
SLIDE_DEPTH = 30.0  # kT below the barrier top where the grid may stop (deterministic slide beyond)
X_MARGIN = 22.0  # kT above max(barrier, 0) where the x-domain ends (sphere, cone)
W_MARGIN = 12.0  # kT of kinetic energy above the barrier energy at the grid's w edge
EIGS_NCV = 6  # Krylov basis of the quasi-stationary eigenvalue (shift-invert on the MFPT's LU):
# 7-10 back-substitutions instead of ARPACK's default 20-21, the same eigenvalue to <= 2e-13 in ln

_SQRT2PI = math.sqrt(2.0 * math.pi)
_GL_T, _GL_W = np.polynomial.legendre.leggauss(8)


@dataclass(frozen=True)
class UnderdampedPoint:
    """One solve at one resolution (a-time units t_a = t / sqrt(beta eps))."""

    log_mfpt: float  # log T_a, start x2 with Maxwell velocities
    log_rate_qs: float  # log lambda_a, the smallest eigenvalue of -L
    nx: int
    nw: int
    solve: str  # "full" | "core"


def _lagrange(nodes, t):
    """Weights of the Lagrange interpolant through `nodes` evaluated at t."""
    nodes = np.asarray(nodes, dtype=float)
    w = np.ones(nodes.size)
    for k in range(nodes.size):
        for m in range(nodes.size):
            if m != k:
                w[k] *= (t - nodes[m]) / (nodes[k] - nodes[m])
    return w


def _graded_edges(lo, hi, density, n, samples=20001):
    """n cells on [lo, hi] with equal integrals of density(x) each.

    The map from the uniform index to x must be smooth: a piecewise-linear inverse (or a
    density with kinks) makes the cell-size ratio jump, and the quadratic face
    interpolation then errs at first order with an erratic dependence on n (seen at weak
    friction).  Hence a smooth density and a monotone cubic (PCHIP) inverse."""
    from scipy.interpolate import PchipInterpolator

    x = np.linspace(lo, hi, samples)
    d = density(x)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (d[1:] + d[:-1]) * np.diff(x))])
    edges = PchipInterpolator(cum, x)(np.linspace(0.0, cum[-1], n + 1))
    edges[0], edges[-1] = lo, hi
    return edges


def _solve_energy(phi, lo, hi, target):
    """x in [lo, hi] with phi(x) = target (phi monotone on the bracket; bisection)."""
    flo = phi(lo) - target
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        fm = phi(mid) - target
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


class _Grid:
    """The phase-space grid and the exact Boltzmann cell integrals of one problem."""

    def __init__(self, c, x1, x2, b, x_wall, beta, eps, nx, nw):
        self.c = np.asarray(c, dtype=float)
        self.beta, self.eps = float(beta), float(eps)
        self.gamma = math.sqrt(beta / eps)
        u2 = float(reduced_energy(self.c, x2))
        self.phi = lambda x: beta * (reduced_energy(self.c, x) - u2)  # noqa: E731
        self.dphi = lambda x: beta * reduced_force(self.c, x)  # noqa: E731
        self.d2phi = lambda x: beta * reduced_curvature(self.c, x)  # noqa: E731
        self.x1, self.x2, self.b = float(x1), float(x2), float(b)
        self.wall = math.isfinite(x_wall)
        self.barrier = float(self.phi(x1))
        top = self.barrier
        # left end: b, or where the slide below the barrier top reaches SLIDE_DEPTH kT
        if top - self.phi(self.b) > SLIDE_DEPTH:
            self.x_lo = _solve_energy(self.phi, self.b, self.x1, top - SLIDE_DEPTH)
        else:
            self.x_lo = self.b
        if self.wall:
            self.x_hi = float(x_wall)
        else:
            target = max(top, 0.0) + X_MARGIN
            hi = self.x2 + 0.05
            while self.phi(hi) < target:
                hi = self.x2 + 1.5 * (hi - self.x2)
            self.x_hi = _solve_energy(self.phi, self.x2, hi, target)
        phi_min = min(float(self.phi(self.x_lo)), 0.0)
        self.W = math.sqrt(2.0 * (max(top, 0.0) - phi_min + W_MARGIN))
        scale = 1.0 / (self.x_hi - self.x_lo) ** 2

        def base(x):
            # ~ |phi'| + sqrt|phi''|, without the kinks of an absolute value
            return (self.dphi(x) ** 4 + self.d2phi(x) ** 2 + (25.0 * scale) ** 2) ** 0.25

        # the kinetic (Milne) boundary layer at the absorbing face: one mean free path
        # 1/gamma thick; 10% of the cells go there when it is thin
        mfp = 1.0 / self.gamma
        xs = np.linspace(self.x_lo, self.x_hi, 4001)
        total = float(np.sum(base(xs)) * (xs[1] - xs[0]))
        layer = 0.2 * total / math.pi if mfp < 0.05 * (self.x_hi - self.x_lo) else 0.0

        def xdens(x):
            return base(x) + layer / (mfp * (1.0 + ((x - self.x_lo) / mfp) ** 2))

        self.xe = _graded_edges(self.x_lo, self.x_hi, xdens, nx)
        # uniform in w: grading toward high speed (energy shells) was measured to be worse
        half = np.linspace(0.0, self.W, nw // 2 + 1)
        self.we = np.concatenate([-half[::-1], half[1:]])
        self.nx, self.nw = nx, 2 * (nw // 2)
        self.xc = 0.5 * (self.xe[1:] + self.xe[:-1])
        self.wc = 0.5 * (self.we[1:] + self.we[:-1])
        # exact cell integrals of the Boltzmann density (phi >= phi_min: no overflow)
        self.ex_f = np.exp(-self.phi(self.xe))  # e^-phi at x-faces
        h = 0.5 * np.diff(self.xe)
        xq = self.xc[:, None] + h[:, None] * _GL_T
        bq = np.exp(-self.phi(xq)) * _GL_W
        self.Ex = h * np.sum(bq, axis=1)  # int e^-phi over a cell
        # nodes: Boltzmann-weighted centroids (the cell average of g is g there to O(h^2))
        self.xn = np.sum(bq * xq, axis=1) / np.sum(bq, axis=1)
        self.A = self.ex_f[:-1] - self.ex_f[1:]  # int phi' e^-phi over a cell
        if not self.wall:
            self.A[-1] = self.ex_f[-2]  # reflecting truncation: as if phi -> inf beyond
        m = np.exp(-0.5 * self.we**2) / _SQRT2PI
        m[0] = m[-1] = 0.0  # zero flux through the velocity edges
        self.m_f = m
        # int M over a cell, from the near tail on each side (no cancellation near 1)
        self.Mw = np.where(self.we[1:] <= 0, ndtr(self.we[1:]) - ndtr(self.we[:-1]),
                           ndtr(-self.we[:-1]) - ndtr(-self.we[1:]))
        self.WM = m[:-1] - m[1:]  # int w M over a cell (exact; = 0 net with the w-edges)
        self.pi = (self.Ex[:, None] * self.Mw[None, :]).ravel()
        self.wn = self.WM / self.Mw  # mean velocity of a cell

    def index(self, i, j):
        return i * self.nw + j


def _assemble(G: _Grid):
    """Forward operator K (d/dt (pi g) = K g) in CSR form, and the outflux functional
    (rows: w-cells; out @ g = the flux leaving through the absorbing face per w-cell)."""
    nx, nw = G.nx, G.nw
    R, C, V = [], [], []
    jj = np.arange(nw)
    pos = G.WM > 0

    def add(r, c, v):
        R.append(np.asarray(r).ravel())
        C.append(np.asarray(c).ravel())
        V.append(np.asarray(v, dtype=float).ravel())

    o_r, o_c, o_v = [], [], []
    # ---- x-faces: flux WM_j e^-phi(x_f) g_f.  g_f blends the centred cubic and the
    # upwind-biased quadratic: theta = |w| / (|w| + gamma h), i.e. the upwind dissipation
    # is scaled by the mean free path over the cell size.  Plain upwinding would add a
    # numerical diffusion ~|w| h^3 that swamps the physical one ~w^2/gamma at strong
    # friction (the overdamped limit would be lost); theta -> 1 where the mean free path
    # exceeds the cell (weak friction: QUICK, little diffusion across energy shells), and
    # the centred scheme's odd-even mode stays damped at the physical diffusion's scale.
    absw = np.abs(G.wn)
    for f in range(nx + 1):
        coef = G.WM * G.ex_f[f]
        for sign in (True, False):
            js = jj[pos == sign]
            if 0 < f < nx:
                if sign:
                    up = [f - 2, f - 1, f] if f >= 2 else [f - 1, f]
                else:
                    up = [f - 1, f, f + 1] if f + 1 <= nx - 1 else [f - 1, f]
                cen = [f - 2, f - 1, f, f + 1] if 2 <= f <= nx - 2 else [f - 1, f]
                st = sorted(set(up) | set(cen))
                wu = dict(zip(up, _lagrange(G.xn[up], G.xe[f])))
                wc = dict(zip(cen, _lagrange(G.xn[cen], G.xe[f])))
                theta = absw[js] / (absw[js] + G.gamma * (G.xn[f] - G.xn[f - 1]))
                wts = [wc.get(i, 0.0) + theta * (wu.get(i, 0.0) - wc.get(i, 0.0)) for i in st]
            elif f == 0:
                if sign:
                    continue  # absorbing: nothing enters through x = b
                st = [0, 1]
                wts = _lagrange(G.xn[st], G.xe[f])
            else:
                if not G.wall or not sign:
                    continue  # reflecting truncation; punch inflow added with its mirror
                st = [nx - 1, nx - 2]
                wts = _lagrange(G.xn[st], G.xe[f])
            for i, wt in zip(st, wts):
                col = i * nw + js
                v = coef[js] * wt
                if f > 0:
                    add((f - 1) * nw + js, col, -v)  # leaves the left cell
                if f < nx:
                    add(f * nw + js, col, v)  # enters the right cell
                if f == 0:
                    o_r.append(js)
                    o_c.append(col)
                    o_v.append(-v)
                if f == nx:  # specular reflection: re-enters at -w with the same g
                    add((nx - 1) * nw + (nw - 1 - js), col, v)
    # ---- w-faces: force flux -A_i M(w_f) g_f (upwind-biased quadratic in w) and the
    # Ornstein-Uhlenbeck flux -gamma E_i M(w_f) dg/dw
    ii = np.arange(nx)
    down = G.A > 0  # drift -phi' < 0: toward -w, the upper cell is upwind
    for f in range(1, nw):
        mf = G.m_f[f]
        lo, hi = ii * nw + f - 1, ii * nw + f
        for sign in (True, False):
            sel = ii[down == sign]
            if sel.size == 0:
                continue
            if sign:
                st = [f - 1, f, f + 1] if f + 1 <= nw - 1 else [f - 1, f]
            else:
                st = [f - 2, f - 1, f] if f >= 2 else [f - 1, f]
            wts = _lagrange(G.wn[st], G.we[f])
            for j, wt in zip(st, wts):
                v = -G.A[sel] * mf * wt
                add(lo[sel], sel * nw + j, -v)
                add(hi[sel], sel * nw + j, v)
        # conductance with the spacing (Mw_lo + Mw_hi) / (2 M(w_f)): then sum_f M(w_f) dw_f = 1
        # exactly, i.e. the discrete overdamped diffusion constant is exactly kT/gamma
        d = G.gamma * G.Ex * mf * mf / (0.5 * (G.Mw[f - 1] + G.Mw[f]))
        add(lo, hi, d)
        add(lo, lo, -d)
        add(hi, hi, -d)
        add(hi, lo, d)
    N = nx * nw
    K = sp.csr_matrix((np.concatenate(V), (np.concatenate(R), np.concatenate(C))), shape=(N, N))
    out = sp.csr_matrix((np.concatenate(o_v), (np.concatenate(o_r), np.concatenate(o_c))), shape=(nw, N))
    return K, out


def _start_weights(G: _Grid) -> np.ndarray:
    """Source s: the start x2 (quadratic Lagrange weights of the nearest cell centres) times
    the Maxwell cell probabilities."""
    k = int(np.clip(np.searchsorted(G.xn, G.x2) - 1, 0, G.nx - 3))
    st = [k, k + 1, k + 2]
    if G.wall:
        st = [G.nx - 3, G.nx - 2, G.nx - 1]
    wx = _lagrange(G.xn[st], G.x2)
    s = np.zeros(G.nx * G.nw)
    pw = G.Mw / G.Mw.sum()
    for i, wt in zip(st, wx):
        s[i * G.nw:(i + 1) * G.nw] += wt * pw
    return s


def _slide_times(G: _Grid, w0: np.ndarray) -> np.ndarray:
    """Time (a-units) of the damped deterministic slide from (x_lo, w0 < 0) to b."""
    if G.x_lo <= G.b:
        return np.zeros_like(w0)
    from scipy.integrate import solve_ivp

    n = w0.size
    gam = G.gamma

    def rhs(x, y):  # y = (t, w) per trajectory, x decreasing
        w = y[n:]
        return np.concatenate([1.0 / w, (-G.dphi(x) - gam * w) / w])

    def jac(x, y):
        w = y[n:]
        d1 = -1.0 / w**2
        d2 = G.dphi(x) / w**2
        return sp.bmat([[sp.csr_matrix((n, n)), sp.diags(d1)], [None, sp.diags(d2)]], format="csc")

    sol = solve_ivp(rhs, (G.x_lo, G.b), np.concatenate([np.zeros(n), w0]), method="Radau", jac=jac,
                    rtol=1e-8, atol=1e-12)
    return sol.y[:n, -1]


def _nested_dissection(nx: int, nw: int, sep: int = 2, leaf: int = 64) -> np.ndarray:
    """Nested-dissection order of the cells (index i nw + j) of the nx x nw grid, separators
    `sep` lines wide (the stencil reaches two cells): LU fill ~N log N instead of the
    ~N^1.5 of a banded order (measured ~2x faster than SuperLU's COLAMD here)."""
    out = []

    def block(i0, i1, j0, j1):
        ii, jj = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="ij")
        out.append((ii * nw + jj).ravel())

    def rec(i0, i1, j0, j1):
        ni, nj = i1 - i0, j1 - j0
        if ni * nj <= leaf or (ni <= 2 * sep + 1 and nj <= 2 * sep + 1):
            block(i0, i1, j0, j1)
            return
        if ni >= nj:
            m = i0 + ni // 2
            rec(i0, m, j0, j1)
            rec(m + sep, i1, j0, j1)
            block(m, min(m + sep, i1), j0, j1)
        else:
            m = j0 + nj // 2
            rec(i0, i1, j0, m)
            rec(i0, i1, m + sep, j1)
            block(i0, i1, m, min(m + sep, j1))

    rec(0, nx, 0, nw)
    return np.concatenate(out)


class _Factor:
    """Sparse LU of A in a given symmetric order; solve() in the original order."""

    def __init__(self, A, order):
        self.p = order
        self.lu = spla.splu(A[order][:, order].tocsc(), permc_spec="NATURAL")

    def solve(self, b):
        x = np.empty_like(b)
        x[self.p] = self.lu.solve(b[self.p])
        return x


def _solve_grid(G: _Grid, want_qs: bool = True) -> UnderdampedPoint:
    K, out = _assemble(G)
    pi = G.pi
    S = sp.diags(1.0 / pi) @ K
    w_out = G.WM / G.Mw  # mean velocity of each w-cell
    tau = _slide_times(G, w_out[w_out < 0]) if G.x_lo > G.b else None
    if G.barrier <= CORE_BARRIER:
        s = _start_weights(G)
        lu = _Factor(S.tocsr(), _nested_dissection(G.nx, G.nw))
        g = lu.solve(-s / pi)
        mass = float(pi @ g)
        if tau is not None:
            mass += float((out @ g)[w_out < 0] @ tau)
        if not mass > 0:
            raise FloatingPointError(f"underdamped MFPT solve gave a non-positive mass {mass!r} on the "
                                     f"{G.nx} x {G.nw} grid; raise the resolution")
        log_T = math.log(mass)
        log_qs = math.nan
        if want_qs:
            op = spla.LinearOperator(S.shape, matvec=lu.solve, dtype=float)
            mu = spla.eigs(op, k=1, which="LM", tol=1e-12, maxiter=5000, ncv=EIGS_NCV,
                           v0=np.ones(S.shape[0]), return_eigenvectors=False)
            lam = -1.0 / float(mu[0].real)
            log_qs = math.log(lam)
        return UnderdampedPoint(log_T, log_qs, G.nx, G.nw, "full")
    # core solve: g = 1 on the deep well
    E = (G.phi(G.xn)[:, None] + 0.5 * G.wn[None, :] ** 2).ravel()
    xin = np.repeat(G.xn > G.x1, G.nw)
    core = xin & (E < G.barrier - CORE_DEPTH)
    free = ~core
    Sc = S.tocsc()
    Srr = Sc[free][:, free]
    rhs = -np.asarray(Sc[free][:, core].sum(axis=1)).ravel()
    order = _nested_dissection(G.nx, G.nw)
    where = np.full(S.shape[0], -1)
    where[free] = np.arange(int(free.sum()))
    lu = _Factor(Srr.tocsr(), where[order[free[order]]])
    g = np.ones(S.shape[0])
    g[free] = lu.solve(rhs)
    flux_j = out @ g
    F = float(flux_j.sum())
    Z = float(pi @ g)
    if tau is not None:
        Z += float(flux_j[w_out < 0] @ tau)
    if not (F > 0 and Z > 0):
        raise FloatingPointError(f"underdamped core solve gave flux {F!r}, population {Z!r} on the "
                                 f"{G.nx} x {G.nw} grid; raise the resolution")
    log_rate = math.log(F) - math.log(Z)
    return UnderdampedPoint(-log_rate, log_rate, G.nx, G.nw, "core")


# ---------------------------------------------------------------------------------------
# Weak friction: cells bounded by energy levels (see the module docstring, "Energy grid")
# ---------------------------------------------------------------------------------------
_GE_T, _GE_W = np.polynomial.legendre.leggauss(12)


def _levels_between(phi, lo, hi, levels):
    """x in [lo, hi] with phi(x) = level for each level (phi monotone on [lo, hi]; levels
    inside [min, max] of phi there): vectorised bisection (lo, hi scalars or arrays like
    levels: every column's crossings in one pass)."""
    levels = np.asarray(levels, dtype=float)
    a = np.broadcast_to(np.asarray(lo, dtype=float), levels.shape).copy()
    b = np.broadcast_to(np.asarray(hi, dtype=float), levels.shape).copy()
    fa = phi(a) - levels
    for _ in range(64):
        m = 0.5 * (a + b)
        fm = phi(m) - levels
        left = (fm > 0) == (fa > 0)
        a = np.where(left, m, a)
        fa = np.where(left, fm, fa)
        b = np.where(left, b, m)
    return 0.5 * (a + b)


def _sqrt_end_quad(f, xa, xb):
    """int_xa^xb f(x) dx for f with square-root behaviour at either end (x = xa + (xb - xa)
    (1 - cos t)/2 makes it smooth); xa, xb arrays (equal lengths), f vectorised."""
    return _sqrt_end_quads(lambda x: (f(x),), xa, xb)[0]


def _sqrt_end_quads(fs, xa, xb):
    """`_sqrt_end_quad` of several integrands at once: fs(x) returns a tuple of arrays on the
    same nodes (shared work such as phi(x) is done once; each sum is formed exactly as in
    `_sqrt_end_quad`, so the results are the same to the last bit)."""
    t = 0.5 * math.pi * (_GE_T + 1.0)
    xa, xb = np.asarray(xa, dtype=float)[:, None], np.asarray(xb, dtype=float)[:, None]
    x = xa + (xb - xa) * 0.5 * (1.0 - np.cos(t))
    dx = (xb - xa) * 0.5 * np.sin(t) * 0.5 * math.pi
    return [np.sum(f * dx * _GE_W, axis=1) for f in fs(x)]


class _EnergyGrid:
    """Cells [x_i, x_i+1] x [E_j, E_j+1] x {w > 0, w < 0} of the phase space (x, w), E = phi(x)
    + w^2/2 (kT units), with x-faces at the barrier top x1 and the well bottom x2 so that
    phi is monotone in every x-cell (each cell's phase-space region is connected)."""

    def __init__(self, c, x1, x2, b, x_wall, beta, eps, nx, growth=0.08):
        # the cap refines with the growth, so that halving the growth halves every spacing
        # (with a fixed cap the deep-well levels never refined: measured order 0.4 at the
        # punch, 5 kT, 1.3 with the cap scaled)
        fine, coarse = EGRID_FINE, EGRID_COARSE * growth / EGRID_GROWTH
        self.sep_d0 = EGRID_FINE
        # the domain and the potential exactly as the (x, w) grid
        base = _Grid(c, x1, x2, b, x_wall, beta, eps, 8, 4)
        self.phi, self.dphi, self.gamma = base.phi, base.dphi, base.gamma
        self.x1, self.x2, self.b, self.wall = base.x1, base.x2, base.b, base.wall
        self.x_lo, self.barrier = base.x_lo, base.barrier
        top = self.barrier
        self.E_hi = max(top, 0.0) + W_MARGIN
        # x_hi: all orbits turn before it (phi(x_hi) = E_hi), or the punch wall
        if self.wall:
            self.x_hi = float(x_wall)
        else:
            hi = self.x2 + 0.05
            while self.phi(hi) < self.E_hi + 1.0:
                hi = self.x2 + 1.5 * (hi - self.x2)
            self.x_hi = _solve_energy(self.phi, self.x2, hi, self.E_hi + 1.0)
        # x-faces: segments [x_lo, x1], [x1, x2], [x2, x_hi], cells by the (x, w) grid's density
        xs = np.linspace(self.x_lo, self.x_hi, 4001)
        scale = 1.0 / (self.x_hi - self.x_lo) ** 2

        def dens0(x):
            return (self.dphi(x) ** 4 + base.d2phi(x) ** 2 + (25.0 * scale) ** 2) ** 0.25

        # the separatrix layer spreads linearly in |x - x1| from the saddle (its width in E
        # grows with the time along the orbit while the speed vanishes there), so g varies
        # at fixed E like 1 / |x - x1|: cells graded geometrically toward x1
        xs0 = np.linspace(self.x_lo, self.x_hi, 4001)
        tot0 = float(np.sum(dens0(xs0)) * (xs0[1] - xs0[0]))
        d0 = self.sep_d0 * (self.x2 - self.x1 if not self.wall else self.x_hi - self.x1)

        dw = 0.01 * (self.x_hi - self.x1)

        def dens(x):  # about half of the cells in the geometric part at x1
            d = dens0(x) + tot0 / (np.log1p(1.0 / self.sep_d0) * (np.abs(x - self.x1) + d0))
            if self.wall:  # the start at the punch wall, where T varies steeply with x (phi' != 0)
                d = d + 0.3 * tot0 / (np.log1p(100.0) * (self.x_hi - x + dw))
            return d

        bounds = [self.x_lo, self.x1] + ([] if self.wall else [self.x2]) + [self.x_hi]
        tot = float(np.sum(dens(xs)) * (xs[1] - xs[0]))
        edges = [np.array([self.x_lo])]
        for lo, hi in zip(bounds[:-1], bounds[1:]):
            xx = np.linspace(lo, hi, 2001)
            part = float(np.sum(dens(xx)) * (xx[1] - xx[0]))
            n = max(4, int(round(nx * part / tot)))
            edges.append(_graded_edges(lo, hi, dens, n)[1:])
        self.xe = np.concatenate(edges)
        self.i1 = int(np.argmin(np.abs(self.xe - self.x1)))  # face index of x1
        self.nx = self.xe.size - 1
        # E-levels: a face at the barrier energy; spacing fine + growth |E - E_b|, capped
        phi_e = self.phi(self.xe)
        xq = np.linspace(self.x_lo, self.x_hi, 20001)
        self.E_lo = float(min(np.min(self.phi(xq)), np.min(phi_e))) - 1e-9
        # geometric toward E_b (ratio 1 + growth) from EGRID_FINE, capped at EGRID_COARSE:
        # near the saddle the separatrix layer is a function of (E - E_b) / |x - x1|

        # ... and geometric toward the start energy phi(x2) = 0, where the start's Maxwell density
        # (e^-E / |w|) is singular at the turning points and T varies fastest with E; only where
        # the start enters the solve (the full solve: at higher barriers the core solve imposes
        # g = 1 there and those levels would only add cells)
        fine_start = EGRID_FINE_START if top <= CORE_BARRIER else math.inf

        def step(E):
            return min(coarse, fine + growth * abs(E - top), fine_start + growth * abs(E))

        up, E = [top], top
        while E < self.E_hi:
            E += step(E)
            up.append(E)
        up[-1] = max(up[-1], self.E_hi)
        down, E = [], top
        while E > self.E_lo:
            E -= step(E)
            down.append(E)
        down[-1] = min(down[-1], self.E_lo)
        self.Ee = np.array(down[::-1] + up)
        self.ne = self.Ee.size - 1
        self.jb = len(down)  # level index of E_b
        self._geometry()

    def _geometry(self):
        nx, ne, xe, Ee, phi = self.nx, self.ne, self.xe, self.Ee, self.phi
        pf = phi(xe)
        # x-face fluxes of the Boltzmann density per band: int_{max(E_j, phi_f)}^{E_j+1} e^-E dE
        lo = np.maximum(Ee[None, :-1], pf[:, None])
        self.F = np.where(pf[:, None] < Ee[None, 1:], np.exp(-lo) - np.exp(-Ee[None, 1:]), 0.0)
        if not self.wall:
            self.F[-1] = 0.0  # nothing reaches x_hi (every orbit turns before it)
        self.pi = np.zeros((nx, ne))
        self.flow = np.zeros((nx, ne))  # int int e^-E dE dx over the cell (mean-speed numerator)
        self.xm = np.zeros((nx, ne))  # int x over the cell's measure (centroid numerator)
        self.em = np.zeros((nx, ne))  # int E over the cell's measure
        self.xturn = np.full((nx, ne), np.nan)  # flux centroid of the cell's turning segment
        self.W = np.zeros((nx, ne + 1))  # int sqrt(2 (E_j - phi)) dx over the column at level j
        self.seg = np.zeros((nx, ne))  # int e^-phi dx over the cell's part of w = 0
        self.xn = 0.5 * (xe[1:] + xe[:-1])
        sq = math.sqrt(0.5 * math.pi)
        # x where phi crosses each level inside each column (one bisection for all columns)
        lo_c, hi_c = np.minimum(pf[:-1], pf[1:])[:, None], np.maximum(pf[:-1], pf[1:])[:, None]
        cross = (Ee[None, :] > lo_c) & (Ee[None, :] < hi_c)
        xc_all = np.full(cross.shape, np.nan)
        ci, cj = np.nonzero(cross)
        if ci.size:
            xc_all[ci, cj] = _levels_between(phi, xe[ci], xe[ci + 1], Ee[cj])
        for i in range(nx):
            a, b_ = xe[i], xe[i + 1]
            pa, pb = pf[i], pf[i + 1]
            pmin, pmax = min(pa, pb), max(pa, pb)
            inc = pb > pa
            xc = xc_all[i]
            # support of level j in the column: phi < E_j
            sa = np.where(Ee >= pmax, a, np.where(Ee <= pmin, np.nan, a if inc else xc))
            sb = np.where(Ee >= pmax, b_, np.where(Ee <= pmin, np.nan, xc if inc else b_))
            ok = np.isfinite(sa)
            if np.any(ok):
                Ej = Ee[ok]
                self.W[i, ok] = _sqrt_end_quad(
                    lambda x, E=Ej: np.sqrt(2.0 * np.maximum(E[:, None] - phi(x), 0.0)), sa[ok], sb[ok])
            # cells: band j has support where phi < E_j+1, split where phi crosses E_j
            # (the integrands' square-root kinks), all bands of the column at once
            j = np.nonzero(Ee[1:] > pmin)[0]
            if j.size == 0:
                continue
            E0, E1 = Ee[j], Ee[j + 1]
            full = E1 >= pmax
            xcut1 = np.where(full, np.nan, xc[j + 1])
            xa = np.where(full | inc, a, xcut1)
            xb = np.where(full | ~inc, b_, xcut1)
            mid = np.where((E0 > pmin) & (E0 < pmax), xc[j], 0.5 * (xa + xb))
            E0c, E1c = E0[:, None], E1[:, None]

            e1c = np.exp(-E1c)

            def cell_integrands(x):
                # (E, pi, x pi, flow) integrands on shared nodes: phi, the exponentials and
                # erfcx once (the same expressions as one integrand at a time, to the bit)
                p = phi(x)
                ua, ub = np.maximum(E0c - p, 0.0), np.maximum(E1c - p, 0.0)
                e0 = np.exp(-np.maximum(E0c, p))
                ra, rb = np.sqrt(ua), np.sqrt(ub)
                ea, eb = erfcx(ra), erfcx(rb)
                cp = sq * (e0 * ea - e1c * eb)  # int e^-E / |w| dE over the band at x

                # int E e^-E / sqrt(2 (E - phi)) dE = phi * (pi integrand) + int (u e^-E / sqrt(2u)) du;
                # int_u^inf sqrt(u'/2) e^-(phi + u') du' = e^-E (sqrt(u/2) + sq/2 erfcx(sqrt u))
                ce = p * cp + e0 * (np.sqrt(0.5 * ua) + 0.5 * sq * ea) - e1c * (np.sqrt(0.5 * ub) + 0.5 * sq * eb)
                return ce, cp, x * cp, e0 - e1c

            for s0, s1 in ((xa, mid), (mid, xb)):
                q_e, q_pi, q_x, q_f = _sqrt_end_quads(cell_integrands, s0, s1)
                self.em[i, j] += q_e
                self.pi[i, j] += q_pi
                self.xm[i, j] += q_x
                self.flow[i, j] += q_f
            # the part of w = 0 in the cell: phi in [E0, E1]
            ga, gb = np.maximum(pmin, E0), np.minimum(pmax, E1)
            has = gb > ga
            xs0 = np.where(ga <= pmin, a if inc else b_, xc[j])
            xs1 = np.where(gb >= pmax, b_ if inc else a, xc[j + 1])
            lo_, hi_ = np.minimum(xs0, xs1), np.maximum(xs0, xs1)
            if np.any(has):
                def seg_integrands(x):
                    ep, ad = np.exp(-phi(x)), np.abs(self.dphi(x))
                    return ep, ad * ep, x * ad * ep

                self.seg[i, j[has]], tw, tx = _sqrt_end_quads(seg_integrands, lo_[has], hi_[has])
                self.xturn[i, j[has]] = np.where(tw > 0, tx / np.where(tw > 0, tw, 1.0), 0.5 * (lo_[has] + hi_[has]))
        self.exists = self.pi > 0
        self.ebar = np.where(self.exists, self.em / np.where(self.exists, self.pi, 1.0), np.nan)
        self.xbar = np.where(self.exists, self.xm / np.where(self.exists, self.pi, 1.0), np.nan)
        self.wbar = np.where(self.exists, self.flow / np.where(self.exists, self.pi, 1.0), 0.0)
        # global index: (i, j, sheet) -> k, sheets adjacent, existing cells only
        idx = np.full((nx, ne, 2), -1)
        ex = np.repeat(self.exists[:, :, None], 2, axis=2)
        idx[ex] = np.arange(int(ex.sum()))
        self.idx = idx
        self.N = int(ex.sum())
        # band node energies (Boltzmann-weighted mean E of the band, full cells)
        e0, e1 = Ee[:-1], Ee[1:]
        d = e1 - e0
        self.En = e0 + 1.0 - d * np.exp(-d) / -np.expm1(-d)

    def assemble(self):
        nx, ne, F, idx = self.nx, self.ne, self.F, self.idx
        R, C, V = [], [], []

        def add(r, c, v):
            m = (r >= 0) & (c >= 0) & (v != 0)
            R.append(r[m])
            C.append(c[m])
            V.append(v[m])

        jj = np.arange(ne)
        o_r, o_c, o_v = [], [], []
        # x-faces, first-order upwind along each band (g interpolated at fixed E: no
        # numerical flux across energy levels)
        xb = self.xbar
        for f in range(nx + 1):
            Ff = F[f]
            for sh, up, up2, dn in ((0, f - 1, f - 2, f), (1, f, f + 1, f - 1)):
                if not 0 <= up < nx or (f == nx and self.wall):
                    continue
                src = idx[up, :, sh]
                wts = [(src, np.ones(ne))]
                if 0 <= up2 < nx and 0 < f < nx:
                    # linear upwind (second order) where both upwind cells of the band are
                    # full and their face neighbour carries the same flux
                    s2 = idx[up2, :, sh]
                    far = up2 if sh == 0 else up2 + 1  # the upwind cells' outer faces
                    mid = up if sh == 0 else up + 1
                    ok = (s2 >= 0) & (src >= 0) & (Ff > 0)
                    ok &= (F[far] == Ff) & (F[mid] == Ff)
                    t = np.where(ok, (self.xe[f] - xb[up]) / np.where(ok, xb[up] - xb[up2], 1.0), 0.0)
                    wts = [(src, 1.0 + t), (np.where(ok, s2, -1), -t)]
                for col, wt in wts:
                    add(src, col, -Ff * wt)
                    if 0 <= dn < nx:
                        add(idx[dn, :, sh], col, Ff * wt)
            if f == nx and self.wall:
                # specular reflection at the punch wall: the + flux re-enters the - sheet; g at
                # the wall is mirror symmetric, so the face value is the sheets' mean
                p, m = idx[nx - 1, :, 0], idx[nx - 1, :, 1]
                for col in (p, m):
                    add(p, col, -0.5 * Ff)
                    add(m, col, 0.5 * Ff)
            if f < nx:
                src = idx[f, :, 1]
                if f == 0:
                    m = (src >= 0) & (Ff > 0)
                    o_r.append(jj[m])
                    o_c.append(src[m])
                    o_v.append(Ff[m])
        # turning points: T = F_i - F_i+1 leaves the + sheet (phi rising) or enters it
        for i in range(nx):
            T = F[i] - F[i + 1]
            p, m = idx[i, :, 0], idx[i, :, 1]
            # g is continuous at w = 0: the value at the turning curve is the mean of the
            # mirror cells' values (second order; upwinding it is first order in dE)
            # ... extrapolated along the band to the turning segment's flux centroid
            # from the neighbour on the band's open side (i - 1 where phi rises)
            nb = i - 1 if self.phi(self.xe[i + 1]) > self.phi(self.xe[i]) else i + 1
            t = np.zeros(ne)
            if 0 <= nb < nx:
                okn = (idx[nb, :, 0] >= 0) & (idx[i, :, 0] >= 0) & np.isfinite(self.xturn[i]) & (T != 0)
                xbi, xbn = self.xbar[i], self.xbar[nb]
                t = np.where(okn, (np.nan_to_num(self.xturn[i]) - np.nan_to_num(xbi))
                             / np.where(okn, xbi - xbn, 1.0), 0.0)
            for sh in (p, m):
                other = idx[nb, :, 0 if sh is p else 1] if 0 <= nb < nx else np.full(ne, -1)
                for col, wt in ((sh, 0.5 * (1.0 + t)), (np.where(t != 0, other, -1), -0.5 * t)):
                    add(p, col, -T * wt)
                    add(m, col, T * wt)
        # energy diffusion (the Ornstein-Uhlenbeck flux across energy levels): conductance
        # gamma e^-E_j int sqrt(2 (E_j - phi)) dx / (E node spacing), symmetric
        dEn = np.diff(self.ebar, axis=1)  # measure centroids of the cells (per column)
        for j in range(1, ne):
            ok_ = np.isfinite(dEn[:, j - 1])
            cond = self.gamma * math.exp(-self.Ee[j]) * self.W[:, j] / np.where(ok_, dEn[:, j - 1], 1.0)
            for s in (0, 1):
                lo, hi = idx[:, j - 1, s], idx[:, j, s]
                ok = (lo >= 0) & (hi >= 0)
                lo, hi, cd = lo[ok], hi[ok], cond[ok]
                add(lo, hi, cd)
                add(lo, lo, -cd)
                add(hi, hi, -cd)
                add(hi, lo, cd)
        # across w = 0 between the sheets: gamma int e^-phi dx / (2 mean |w|)
        for i in range(nx):
            p, m = idx[i, :, 0], idx[i, :, 1]
            ok = (self.seg[i] > 0) & (p >= 0)
            cd = self.gamma * self.seg[i][ok] / (2.0 * self.wbar[i][ok])
            p, m = p[ok], m[ok]
            add(p, m, cd)
            add(p, p, -cd)
            add(m, m, -cd)
            add(m, p, cd)
        N = self.N
        K = sp.csr_matrix((np.concatenate(V), (np.concatenate(R), np.concatenate(C))), shape=(N, N))
        out = sp.csr_matrix((np.concatenate(o_v), (np.concatenate(o_r), np.concatenate(o_c))), shape=(ne, N))
        return K, out

    def cell_pi(self):
        p = np.zeros(self.N)
        for s in (0, 1):
            k = self.idx[:, :, s]
            p[k[k >= 0]] = self.pi[k >= 0]
        return p

    def start_weights(self):
        """x2 with Maxwell velocities: per band the Maxwell probability at x2 of the band's
        energies (both sheets alike), spread over the band's cells in the two columns around
        x2 (the last two at the punch wall) by the linear weights of the cells' own measure
        centroids xbar (so each band's weights interpolate that band's cell averages of T to
        x2 at second order; interpolating from the column midpoints instead was first order
        in the cells cut by phi next to x2 and dominated the MFPT's x error at low barriers).
        A band present in one of the two columns only takes that column's cell."""
        if self.wall:  # the punch wall: extrapolated from the last two columns (graded there)
            st = [self.nx - 2, self.nx - 1]
        else:
            k = int(np.searchsorted(self.xe, self.x2))  # x2 is a face: columns k - 1 and k
            k = min(max(k, 1), self.nx - 1)
            st = [k - 1, k]
        p2 = float(self.phi(self.x2))
        wl = np.sqrt(2.0 * np.maximum(self.Ee - p2, 0.0))
        pw = ndtr(-wl[:-1]) - ndtr(-wl[1:])
        both = self.exists[st[0]] & self.exists[st[1]]
        one = self.exists[st[0]] | self.exists[st[1]]
        pw = np.where(one, pw, 0.0)
        pw = pw / (2.0 * pw.sum())
        s = np.zeros(self.N)
        xa, xb = self.xbar[st[0]], self.xbar[st[1]]
        wb = np.where(both, (self.x2 - np.nan_to_num(xa)) / np.where(both, np.nan_to_num(xb) - np.nan_to_num(xa), 1.0),
                      np.where(self.exists[st[1]], 1.0, 0.0))
        for i, wt in zip(st, (1.0 - wb, wb)):
            for sh in (0, 1):
                k = self.idx[i, :, sh]
                ok = (k >= 0) & one
                s[k[ok]] += (wt * pw)[ok]
        return s


def _solve_energy_grid(G: _EnergyGrid, want_qs: bool = True) -> UnderdampedPoint:
    K, out = G.assemble()
    pi = G.cell_pi()
    S = sp.diags(1.0 / pi) @ K
    tau = None
    if G.x_lo > G.b:
        w0 = -np.sqrt(2.0 * np.maximum(G.En - float(G.phi(G.x_lo)), 1e-12))
        tau = _slide_times(G, w0)
    if G.barrier <= CORE_BARRIER:
        s = G.start_weights()
        lu = spla.splu(S.tocsc())
        g = lu.solve(-s / pi)
        mass = float(pi @ g)
        if tau is not None:
            mass += float((out @ g) @ tau)
        log_T = math.log(mass)
        log_qs = math.nan
        if want_qs:
            op = spla.LinearOperator(S.shape, matvec=lu.solve, dtype=float)
            mu = spla.eigs(op, k=1, which="LM", tol=1e-12, maxiter=5000, ncv=EIGS_NCV,
                           v0=np.ones(S.shape[0]), return_eigenvectors=False)
            log_qs = math.log(-1.0 / float(mu[0].real))
        return UnderdampedPoint(log_T, log_qs, G.nx, G.ne, "full")
    core_c = np.zeros((G.nx, G.ne), bool)
    core_c[G.i1:, :] = G.Ee[None, 1:] <= G.barrier - CORE_DEPTH
    core = np.zeros(G.N, bool)
    for sh in (0, 1):
        k = G.idx[:, :, sh]
        core[k[(k >= 0) & core_c]] = True
    free = ~core
    Sc = S.tocsc()
    rhs = -np.asarray(Sc[free][:, core].sum(axis=1)).ravel()
    lu = spla.splu(Sc[free][:, free].tocsc())
    g = np.ones(G.N)
    g[free] = lu.solve(rhs)
    flux_j = out @ g
    F = float(flux_j.sum())
    Z = float(pi @ g)
    if tau is not None:
        Z += float(flux_j @ tau)
    log_rate = math.log(F) - math.log(Z)
    return UnderdampedPoint(-log_rate, log_rate, G.nx, G.ne, "core")


def solve_point_energy(c, x1, x2, b, x_wall, beta, eps, nx=EGRID_NX, growth=EGRID_GROWTH,
                       want_qs=True) -> UnderdampedPoint:
    """One solve on the energy grid (a-time units); see the module docstring."""
    return _solve_energy_grid(_EnergyGrid(c, x1, x2, b, x_wall, beta, eps, nx, growth), want_qs)


def solve_point(c, x1, x2, b, x_wall, beta, eps, nx, nw, want_qs=True) -> UnderdampedPoint:
    """One solve of the discretised problem (a-time units); see the module docstring."""
    return _solve_grid(_Grid(c, x1, x2, b, x_wall, beta, eps, nx, nw), want_qs)


def uses_energy_grid(damping_ratio) -> bool | np.ndarray:
    """True where the energy grid serves omega_b tau_L (>= WEAK_FRICTION to a relative 1e-9:
    omega_b tau_L = 3 asked for in a config arrives as 2.9999999999999996 or 3.0000000000000004
    by the unit conversions, and both must get the same solver; the (x, w) grid served the
    first, the energy grid the second)."""
    return np.asarray(damping_ratio, dtype=float) >= WEAK_FRICTION * (1.0 - 1e-9)


def xw_floor(damping_ratio: float) -> float:
    """Floor of the (x, w) grid's error estimate as a fraction of its two Richardson steps
    |cx| + |cw|: 0.1 up to omega_b tau_L = 1, rising as r^2.1 to 1 at r = 3.

    Why: above r ~ 1 the single-direction Richardson steps stop being asymptotic while the
    additivity check stays small (measured, sphere, P/Pc = 0.5, 40 kT, 480 x 112 cells: the
    change of the raw solve at 960 x 224 over the one the steps predict, 3/4 (cx + cw), is
    0.97 at r = 1, 0.45 at r = 2 and -0.02 at r = 3, where the steps are 1.4e-3 and -2.4e-3,
    the additivity mismatch 2.4e-4, and the extrapolated value 1.0e-3 from the 960 x 224
    solve and from the energy grid).  Below r = 1 the estimate is as before."""
    r = float(damping_ratio)
    return 0.1 if r <= 1.0 + 1e-9 else min(1.0, 0.1 * r**2.1)  # r = 1 to 1e-9: exactly 0.1


def grid_sizes(damping_ratio: float, resolution: float = 1.0) -> tuple[int, int]:
    """(nx, nw) of the fine (x, w) solve: strong friction needs x cells (the thermal width at
    the barrier, the kinetic layer at b); at weak friction the energy grid's (nx, 0).
    Measured in scripts/bench_underdamped.py."""
    if uses_energy_grid(damping_ratio):  # energy grid: (x-cells, 0); the levels follow EGRID_*
        return round(EGRID_NX * resolution), 0
    if damping_ratio < 0.3:
        nx, nw = 960, 48
    else:
        nx, nw = 480, 112
    return 4 * round(nx * resolution / 4), 4 * round(nw * resolution / 4)


def energy_grid_growth(barrier_kT: float) -> float:
    """Level growth of the energy grid at resolution 1: finer at low barriers, where the
    growth error dominates (measured: sphere 1 kT, omega_b tau_L = 100, 2.7e-3 per halving of
    0.08 at 240 x-cells, against 3e-5 at 40 kT and omega_b tau_L = 3, where the x error
    dominates)."""
    return EGRID_GROWTH_LOW if barrier_kT <= EGRID_LOW_BARRIER else EGRID_GROWTH


def _energy_grid_parts(f, e, e2, c, wall: bool) -> tuple[float, float, float]:
    """(value, growth estimate, x estimate) of `_energy_grid_extrapolation`."""
    d1, d2 = f - e, e - e2
    if d1 * d2 > 0 and abs(d1) > 0:
        p = min(max(math.log2(d2 / d1), 0.5), 3.0)
        step_g = d1 / (2.0**p - 1.0)
        est_g = abs(step_g)
    else:
        step_g = d1
        est_g = abs(d1) + abs(d2)
    q = 1.5 if wall else 2.0
    step_x = (f - c) / (2.0**q - 1.0)
    return f + step_g + step_x, est_g, abs(f - c)


def _energy_grid_extrapolation(f, e, e2, c, wall: bool) -> tuple[float, float]:
    """(value, estimate) from the energy-grid solves f (nx, g), e (nx, 2g), e2 (nx, 4g) and
    c (nx/2, g) of one log quantity.

    Growth: its order p is measured per point from the three growth levels (measured
    0.8-1.7: the saddle corner and the first-order cells next to the turning points; not a
    fixed power), clipped to [0.5, 3]; Richardson step (f - e) / (2^p - 1).  Where the two
    changes disagree in sign (no asymptotic order visible) p = 1 and the estimate takes the
    sum of both changes.  x: second order (measured ratios 4.4-9 per halving; 2.9 at the
    punch wall: order 1.5 there), Richardson step (f - c) / (2^q - 1).  Both steps are
    measured at the finest value of the other parameter: the growth and x errors interact
    (the growth change doubles from nx = 120 to 480 at 1 kT).  The estimate is the whole
    growth step plus the whole x change |f - c| (1.8-3 times the x step): a bound on what
    the extrapolation leaves when it improves on f, as measured."""
    value, est_g, est_x = _energy_grid_parts(f, e, e2, c, wall)
    return value, est_g + est_x


def _energy_grid_adaptive(solve, ex: int, gr: float, wall: bool, keys, tolerance, max_cells: int):
    """The energy grid's four solves and, where the estimate is above `tolerance` but its x
    part is not, halvings of the growth while the next solve stays within `max_cells`.

    solve(nx, growth) -> (point, cells).  Returns {key: (value, estimate)} (log quantities)
    and the growth of the finest solve.  One halving adds the solve (nx, g/2), and (nx/2, g/2)
    unless the growth part alone at g/2 still exceeds the tolerance and the x part last measured
    (at a coarser growth) is below half the tolerance (then the rule halves again without it);
    the extrapolation then
    uses the levels g/2, g, 2g and the x change at g/2 (see `_energy_grid_extrapolation`).
    Points whose first estimate meets the tolerance,
    or whose x part alone exceeds it (halving the growth cannot meet it), keep the four
    solves: their values are unchanged."""
    g = gr
    pts = {(ex, gr): solve(ex, gr), (ex, 2 * gr): solve(ex, 2 * gr), (ex, 4 * gr): solve(ex, 4 * gr),
           (ex // 2, gr): solve(ex // 2, gr)}
    while True:
        # the next solve's size: the cell count grows by the same factor as at the last halving
        n1, n2 = pts[ex, g][1], pts[ex, 2 * g][1]
        more = tolerance is not None and n1 * n1 / n2 <= max_cells
        if more and (ex // 2, g) not in pts:
            # after a halving the half-x solve serves only the extrapolation at the last growth
            # and the x part of the rule: where the growth part alone exceeds the tolerance and
            # the x part last measured (at a coarser growth) is below half of it, the rule halves
            # again without it (one solve fewer per intermediate halving).  The rule stops where
            # the x part reaches the tolerance, and the x part can grow as the growth shrinks
            # (the growth and x errors interact), so a stale x part at or above half the
            # tolerance is not trusted: the half-x point is solved and the rule decides on the
            # x part at this growth.  The decisions are the rule's unless the x part more than
            # doubles between two halvings
            tol = math.log1p(tolerance)
            eg_only = {k: _energy_grid_parts(*(getattr(pts[ex, h][0], k) for h in (g, 2 * g, 4 * g)),
                                             math.nan, wall)[1] for k in keys}
            if any(math.isfinite(v) and v > tol and x_part[k] < 0.5 * tol for k, v in eg_only.items()):
                g = 0.5 * g
                pts[ex, g] = solve(ex, g)
                continue
        if (ex // 2, g) not in pts:
            pts[ex // 2, g] = solve(ex // 2, g)
        parts = {k: _energy_grid_parts(*(getattr(pts[n, h][0], k) for n, h in
                                         ((ex, g), (ex, 2 * g), (ex, 4 * g), (ex // 2, g))), wall) for k in keys}
        x_part = {k: exs for k, (_v, _eg, exs) in parts.items()}  # the last measured x part
        if not more:
            break
        tol = math.log1p(tolerance)
        need = [k for k, (_v, eg, exs) in parts.items() if math.isfinite(eg + exs) and eg + exs > tol and exs < tol]
        if not need:
            break
        g = 0.5 * g
        pts[ex, g] = solve(ex, g)
    return {k: (v, eg + exs) for k, (v, eg, exs) in parts.items()}, g


def underdamped_log_rates(landscape, s, beta, eps, absorb_at: float, resolution: float = 1.0,
                          quasi_stationary: bool = True, tolerance: float | None = EGRID_ADAPT_TOL,
                          max_cells: int | None = None) -> dict:
    """Exact MFPT and quasi-stationary rate of the `underdamped` model, in model units.

    s: reduced loads, beta = U_b/kT_eff, eps = tau_L/tau0 (arrays broadcast together).
    Returns arrays: log_mfpt = ln(T/tau0) (start x2, Maxwell velocities), log_rate_qs =
    ln(lambda tau0), rel_error and qs_rel_error (error estimates of the rates), and
    damping_ratio = omega_b tau_L.

    Error estimate and extrapolation, (x, w) grid (omega_b tau_L < WEAK_FRICTION): besides
    the solve f at (nx, nw), solves hx at (nx/2, nw), hw at (nx, nw/2) and j at (nx/2, nw/2).
    The second-order Richardson corrections (f - hx)/3 and (f - hw)/3 are added to the
    returned values (the directions separately: a joint halving alone can hide the error by a
    coincidental cancellation of the x and w errors).  For errors additive in the two
    directions, j = hx + hw - f; the mismatch |j - (hx + hw - f)| measures what the
    extrapolation leaves and is the estimate, floored at `xw_floor` (a tenth up to
    omega_b tau_L = 1, rising to one at 3) of the corrections' sum: above r ~ 1 the steps
    stop being asymptotic while the mismatch stays small (measured at 40 kT, `xw_floor`).

    Energy grid (omega_b tau_L >= WEAK_FRICTION): solves f at (EGRID_NX, growth g from
    `energy_grid_growth`), at 2 g and 4 g, and at half the x-cells and g; returned: the
    Richardson value in both directions with the growth order measured per point, estimate
    the whole growth step plus the whole x change (`_energy_grid_extrapolation`).  Where
    that estimate exceeds `tolerance` (default EGRID_ADAPT_TOL; None: never) and its x
    part does not, the growth is halved while the next solve has at most `max_cells` cells
    (default EGRID_ADAPT_CELLS x resolution^2 at resolution >= 1, none below: coarse quick
    looks keep their fixed grid and cost; `_energy_grid_adaptive`); `growth` in the
    result is the finest growth used (NaN on the (x, w) grid).
    """
    s = np.atleast_1d(np.asarray(s, dtype=float))
    beta, eps = (np.broadcast_to(np.asarray(v, dtype=float), s.shape) for v in (beta, eps))
    a = landscape.analyze(s)
    out = {k: np.full(s.shape, np.nan) for k in ("log_mfpt", "log_rate_qs", "rel_error", "qs_rel_error")}
    out["damping_ratio"] = np.sqrt(eps * a.k1)
    out["growth"] = np.full(s.shape, np.nan)  # the energy grid's finest level growth (NaN: (x, w) grid)
    for k in np.ndindex(s.shape):
        c, x1, x2 = a.coeffs[k], float(a.x1[k]), float(a.x2[k])
        shift = 0.5 * math.log(beta[k] * eps[k])  # t / tau0 = sqrt(beta eps) t_a
        args = (c, x1, x2, absorb_at * x1, landscape.x_wall, beta[k], eps[k])
        if uses_energy_grid(out["damping_ratio"][k]):
            ex, _ = grid_sizes(float(out["damping_ratio"][k]), resolution)
            gr = energy_grid_growth(float(beta[k] * a.barrier[k])) / resolution
            wall = math.isfinite(landscape.x_wall)

            def solve(n1, g1):
                G = _EnergyGrid(*args, n1, g1)
                return _solve_energy_grid(G, quasi_stationary), G.N

            keys = ("log_mfpt", "log_rate_qs") if quasi_stationary else ("log_mfpt",)
            # below resolution 1 (quick looks, tests) the grid stays fixed unless max_cells is given
            cap = (EGRID_ADAPT_CELLS * resolution**2 if resolution >= 1.0 else 0) if max_cells is None else max_cells
            res, g_end = _energy_grid_adaptive(solve, ex, gr, wall, keys, tolerance, cap)
            out["growth"][k] = g_end
            for key, err, sign in (("log_mfpt", "rel_error", 1.0), ("log_rate_qs", "qs_rel_error", -1.0)):
                value, left = res[key] if key in res else (math.nan, math.nan)
                out[key][k] = value + sign * shift
                out[err][k] = math.expm1(left) if math.isfinite(left) else math.nan
            continue
        nx, nw = grid_sizes(float(out["damping_ratio"][k]), resolution)
        sizes = ((nx, nw), (nx // 2, nw), (nx, nw // 2), (nx // 2, nw // 2))
        pts = [solve_point(*args, n1, n2, quasi_stationary) for n1, n2 in sizes]
        for key, err, sign in (("log_mfpt", "rel_error", 1.0), ("log_rate_qs", "qs_rel_error", -1.0)):
            fine, half_x, half_w, joint = (getattr(p, key) for p in pts)
            cx, cw = (fine - half_x) / 3.0, (fine - half_w) / 3.0
            out[key][k] = fine + cx + cw + sign * shift
            left = max(abs(joint - (half_x + half_w - fine)), xw_floor(out["damping_ratio"][k]) * (abs(cx) + abs(cw)))
            out[err][k] = math.expm1(left) if math.isfinite(left) else math.nan
    return out


def contact_underdamped_rates(setup, rows, resolution: float = 1.0, quasi_stationary: bool = True,
                              tolerance: float | None = EGRID_ADAPT_TOL) -> dict:
    """SI columns of `method: mfpt_underdamped` for grid rows of a contact setup.

    setup: ContactSetup (landscape, m, tau_L, absorb_at, kT_eff); rows: TaskRows
    (reduced_load, K).  Returns log_rate (1/MFPT, 1/s), log_rate_qs (smallest eigenvalue,
    1/s), rate_error_estimate and rate_qs_error_estimate (relative), damping_ratio.
    """
    ls = setup.landscape
    s = np.asarray(rows.reduced_load, dtype=float)
    beta = ls.energy_scale / np.asarray(setup.kT_eff(rows.K), dtype=float)
    eps = np.full(s.shape, setup.tau_L / setup.time_scale)
    o = underdamped_log_rates(ls, s, beta, eps, setup.absorb_at, resolution, quasi_stationary, tolerance)
    log_tau0 = math.log(setup.time_scale)
    return {"log_rate": -(o["log_mfpt"] + log_tau0), "log_rate_qs": o["log_rate_qs"] - log_tau0,
            "rate_error_estimate": o["rel_error"], "rate_qs_error_estimate": o["qs_rel_error"],
            "damping_ratio": o["damping_ratio"]}


def underdamped_cpu_seconds(damping_ratio, barrier_kT=None, wall: bool = False) -> np.ndarray:
    """CPU seconds per grid row at resolution 1 (for `cost`: the dry run, auto, ramp_exact),
    the quasi-stationary eigenvalue included, on one quiet core.

    Measured (scripts/bench_underdamped.py; the 84-point table of docs/rates.md at 7bfaf25,
    load 1-2, times the ratio 0.62-0.77 of this solver to that one measured side by side):
    omega_b tau_L < 3, four (x, w) solves: mean 3.0-3.6 s (1.4-6.2) -> 3 s (punch 3.5 s);
    energy grid above 10 kT (growth 0.08, rarely halved): mean 6.2-7.1 s -> 5 s.  At or below
    10 kT (growth 0.04; with the start grading no halvings except at omega_b tau_L = 3 and
    1 kT), measured side by side at load 2.5-4.4 (~1.3-1.5x a quiet core; docs/rates.md,
    "Start grading"): sphere and cone 4.3-6.1 s (12 s for the cone at 3 and 1 kT) -> 6 s,
    the flat punch 6.0-9.7 s (21 s at 3 and 1 kT) -> 9 s (were 11 s and 23 s with the
    halvings).  Without barrier_kT every energy-grid row takes the low-barrier value."""
    r = np.asarray(damping_ratio, dtype=float)
    b = np.broadcast_to(np.asarray(0.0 if barrier_kT is None else barrier_kT, dtype=float), r.shape)
    low = b <= EGRID_LOW_BARRIER
    egrid = np.where(low, 9.0 if wall else 6.0, 5.0)
    return np.where(uses_energy_grid(r), egrid, 3.5 if wall else 3.0)
