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
  with the same LU).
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

Accuracy (rate error estimate `rel_error`, checked against solves at 1.5x resolution in
scripts/bench_underdamped.py; CPU seconds per point on one core at the default
resolution):
* omega_b tau_L <= ~1, 1-40 kT, sphere, flat punch, cone: estimate <= ~1e-4 (measured
  errors a few 1e-6), 4-10 CPU s: the 1e-3 target is met.
* omega_b tau_L ~ 10-100 (weak friction): the energy-diffusion layer along the barrier
  orbit is a thin curved band in (x, w) that a tensor grid resolves slowly (at 20 kT,
  omega_b tau_L = 100 the cells are ~0.3-0.5 kT of energy wide for a layer ~1 kT wide).
  Measured: ~1e-3 at 5 kT (estimate 1.3e-2: the estimate is deliberately conservative
  there), ~1e-2 at 20 kT and omega_b tau_L = 10, and ~5-10% at 20-40 kT and 100: the 1e-3
  target is NOT met there.  Energy-adapted coordinates (cells bounded by energy levels,
  along which the Hamiltonian flux of the Boltzmann density is exactly constant) are the
  way forward; not done.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.special import ndtr

from ..contact.base import reduced_curvature, reduced_energy, reduced_force

WEAK_FRICTION = 3.0  # omega_b tau_L from which the fine solve is not extrapolated
CORE_BARRIER = 16.0  # above this barrier (kT) the core solve is used
CORE_DEPTH = 14.0  # kT below the barrier where g = 1 is imposed
SLIDE_DEPTH = 30.0  # kT below the barrier top where the grid may stop (deterministic slide beyond)
X_MARGIN = 22.0  # kT above max(barrier, 0) where the x-domain ends (sphere, cone)
W_MARGIN = 12.0  # kT of kinetic energy above the barrier energy at the grid's w edge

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
            mu = spla.eigs(op, k=1, which="LM", tol=1e-12, maxiter=5000,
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


def solve_point(c, x1, x2, b, x_wall, beta, eps, nx, nw, want_qs=True) -> UnderdampedPoint:
    """One solve of the discretised problem (a-time units); see the module docstring."""
    return _solve_grid(_Grid(c, x1, x2, b, x_wall, beta, eps, nx, nw), want_qs)


def grid_sizes(damping_ratio: float, resolution: float = 1.0) -> tuple[int, int]:
    """(nx, nw) of the fine solve: strong friction needs x cells (the thermal width at the
    barrier, the kinetic layer at b), weak friction velocity cells (energy shells at high
    speed); measured in scripts/bench_underdamped.py."""
    if damping_ratio < 0.3:
        nx, nw = 960, 48
    elif damping_ratio < WEAK_FRICTION:
        nx, nw = 480, 112
    else:
        nx, nw = 240, 192
    return 4 * round(nx * resolution / 4), 4 * round(nw * resolution / 4)


def underdamped_log_rates(landscape, s, beta, eps, absorb_at: float, resolution: float = 1.0,
                          quasi_stationary: bool = True) -> dict:
    """Exact MFPT and quasi-stationary rate of the `underdamped` model, in model units.

    s: reduced loads, beta = U_b/kT_eff, eps = tau_L/tau0 (arrays broadcast together).
    Returns arrays: log_mfpt = ln(T/tau0) (start x2, Maxwell velocities), log_rate_qs =
    ln(lambda tau0), rel_error and qs_rel_error (error estimates of the rates), and
    damping_ratio = omega_b tau_L.

    Error estimate and extrapolation: besides the solve f at (nx, nw), solves hx at
    (nx/2, nw), hw at (nx, nw/2) and j at (nx/2, nw/2).  The second-order Richardson
    corrections (f - hx)/3 and (f - hw)/3 are added to the returned values (the directions
    separately: a joint halving alone can hide the error by a coincidental cancellation of
    the x and w errors, seen at weak friction).  For errors additive in the two directions,
    j = hx + hw - f; the mismatch |j - (hx + hw - f)| measures what the extrapolation
    leaves (higher-order and mixed terms, at the coarser level, so it overstates them at
    the fine one) and is the estimate, floored at a tenth of the corrections' sum.

    At weak friction (omega_b tau_L >= WEAK_FRICTION) the x-convergence was measured not
    to be monotone on affordable grids (errors ~1e-3 that change sign with nx): there the
    fine solve is returned unextrapolated and the estimate is the sum of the two halvings'
    full changes (three times the second-order estimate of the fine solve's error).
    """
    s = np.atleast_1d(np.asarray(s, dtype=float))
    beta, eps = (np.broadcast_to(np.asarray(v, dtype=float), s.shape) for v in (beta, eps))
    a = landscape.analyze(s)
    out = {k: np.full(s.shape, np.nan) for k in ("log_mfpt", "log_rate_qs", "rel_error", "qs_rel_error")}
    out["damping_ratio"] = np.sqrt(eps * a.k1)
    for k in np.ndindex(s.shape):
        c, x1, x2 = a.coeffs[k], float(a.x1[k]), float(a.x2[k])
        nx, nw = grid_sizes(float(out["damping_ratio"][k]), resolution)
        shift = 0.5 * math.log(beta[k] * eps[k])  # t / tau0 = sqrt(beta eps) t_a
        weak = out["damping_ratio"][k] >= WEAK_FRICTION
        sizes = ((nx, nw), (nx // 2, nw), (nx, nw // 2)) + (() if weak else ((nx // 2, nw // 2),))
        pts = [solve_point(c, x1, x2, absorb_at * x1, landscape.x_wall, beta[k], eps[k], n1, n2,
                           quasi_stationary) for n1, n2 in sizes]
        for key, err, sign in (("log_mfpt", "rel_error", 1.0), ("log_rate_qs", "qs_rel_error", -1.0)):
            vals = [getattr(p, key) for p in pts]
            fine, half_x, half_w = vals[:3]
            if weak:
                out[key][k] = fine + sign * shift
                left = abs(fine - half_x) + abs(fine - half_w)
            else:
                cx, cw = (fine - half_x) / 3.0, (fine - half_w) / 3.0
                out[key][k] = fine + cx + cw + sign * shift
                left = max(abs(vals[3] - (half_x + half_w - fine)), 0.1 * (abs(cx) + abs(cw)))
            out[err][k] = math.expm1(left) if math.isfinite(left) else math.nan
    return out


def contact_underdamped_rates(setup, rows, resolution: float = 1.0, quasi_stationary: bool = True) -> dict:
    """SI columns of `method: mfpt_underdamped` for grid rows of a contact setup.

    setup: ContactSetup (landscape, m, tau_L, absorb_at, kT_eff); rows: TaskRows
    (reduced_load, K).  Returns log_rate (1/MFPT, 1/s), log_rate_qs (smallest eigenvalue,
    1/s), rate_error_estimate and rate_qs_error_estimate (relative), damping_ratio.
    """
    ls = setup.landscape
    s = np.asarray(rows.reduced_load, dtype=float)
    beta = ls.energy_scale / np.asarray(setup.kT_eff(rows.K), dtype=float)
    eps = np.full(s.shape, setup.tau_L / setup.time_scale)
    o = underdamped_log_rates(ls, s, beta, eps, setup.absorb_at, resolution, quasi_stationary)
    log_tau0 = math.log(setup.time_scale)
    return {"log_rate": -(o["log_mfpt"] + log_tau0), "log_rate_qs": o["log_rate_qs"] - log_tau0,
            "rate_error_estimate": o["rel_error"], "rate_qs_error_estimate": o["qs_rel_error"],
            "damping_ratio": o["damping_ratio"]}


def underdamped_cpu_seconds(damping_ratio) -> np.ndarray:
    """CPU seconds per grid row at resolution 1 (for `cost`): measured 4-10 s for
    omega_b tau_L < 3 (four solves) and 3-6 s above (three), scripts/bench_underdamped.py."""
    r = np.asarray(damping_ratio, dtype=float)
    return np.where(r < WEAK_FRICTION, 8.0, 6.0)
