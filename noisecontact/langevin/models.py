"""The Langevin models, one descriptor each, and the table MODELS: name -> descriptor.

A descriptor holds everything the brute-force ensemble (`ensemble.py`) and AMS (`ams/`)
need to know about a model: how to build a row's `LangevinProblem` (model coordinate,
start, absorbing point, temperature, time unit, fastest local rate, predicted MFPT), how
dt follows from the dimensionless step k dt, which stepper family runs it (the kernel
of `steppers/` and AMS's kernel family), its AMS scores, whether a deterministic method
gives its exact MFPT, and the stochastic calculus it accepts.

    overdamped           x, additive noise            steppers.overdamped (Euler/Heun)
    contact_overdamped   y = x^2/2 (eq. A4, overdamped limit; Stratonovich or Ito)
    underdamped          x with inertia (the a-coordinate mass)   steppers.underdamped
    contact              eq. A4 with its position-dependent inertia  steppers.contact

Adding a Langevin model: write its `build` function (and a stepper if no family fits),
then add one `LangevinModel(...)` line to MODELS below; options, ensemble, AMS and
`method: auto` read everything else from the descriptor.

Start and absorbing point: every trajectory starts in the well, at x2 (the stable
contact radius a2(P); a_p for the flat punch), with a Maxwell velocity for the inertial
models.  Absorbing point: absorb_at * x1, the same point the `mfpt` quadrature uses, so
`mfpt` is the exact reference of `overdamped` and `mfpt_contact` that of
`contact_overdamped`.

dt: auto picks dt = kdt / k_scale, k_scale the fastest local relaxation rate of the
region a walker visits (barrier curvature |u''(x1)|, well curvature u''(x2), the largest
curvature below beta (u - u2) = 3 above the well (the a^5 wall under strong noise), and
beta F_wall^2 for a well at the punch wall), with kdt calibrated against the exact MFPT
to keep the rate bias below max_bias (docs/langevin.md, scripts/bench_accuracy.py); for
Heun kdt is also capped where the barrier term of its bias (`heun_barrier_bias`, which grows
with the barrier) would pass half of max_bias (scripts/bias_heun.py; only above ~120 kT).
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..contact.base import reduced_curvature, reduced_energy, reduced_force
from ..rates.contact_mfpt import contact_overdamped_log_mfpt, contact_overdamped_scales
from ..rates.mfpt import contact_log_mfpt

THETA = 0.5  # step guard threshold (dt k): never reached where kdt is auto-chosen

#: kdt at max_bias = 0.005 for each scheme (measured: Heun + bridge stays within
#: 0.7% up to kdt = 0.2 and within 0.3% at 0.05; Euler + bridge has bias ~ -0.24 kdt)
KDT = {"heun": 0.05, "euler": 0.02, "baoab": 0.05}

#: `underdamped` at weak friction (dt = KDT_BAOAB_WEAK / omega, omega = sqrt(k_scale / eps)):
#: omega dt at max_bias = 0.005, scaled linearly with max_bias, at most KDT_BAOAB_WEAK_MAX.
#: Measured against mfpt_underdamped (scripts/bias_underdamped.py, docs/langevin.md "Time
#: step of the underdamped model"), sphere P/Pc = 0.5 at omega_b tau_L = 113 and 30, 4 and
#: 6 kT: the rate bias grows about linearly in omega dt, -0.38% / -0.33% (+-0.40%) at 0.1 (4 /
#: 6 kT), -0.8 / -1.0% at 0.2, -1.2 / -1.3% at 0.3, -1.3 / -2.5% at 0.4, -4% at 0.6; the strong-friction side
#: (dt = 2 eps KDT["baoab"], omega_b tau_L < ~0.5) is unchanged.
KDT_BAOAB_WEAK = 0.1
KDT_BAOAB_WEAK_MAX = 0.4

#: the share of max_bias that dt: auto gives the Heun chain's barrier term (`heun_barrier_bias`)
BARRIER_SHARE = 0.5


class Calculus(enum.Enum):
    """How multiplicative noise is read (docs/physics.md, "Stratonovich, not Ito").  Only
    `contact_overdamped` has multiplicative noise; the other models are additive."""

    STRATONOVICH = "stratonovich"
    ITO = "ito"

    @property
    def kernel_flag(self) -> float:
        """The overdamped kernels' `ito` argument (1.0: Ito, 0.0: Stratonovich)."""
        return 1.0 if self is Calculus.ITO else 0.0


class Coordinate(enum.IntEnum):
    """The model coordinate q (the `model` index of `steppers.overdamped`)."""

    X = 0  # q = x, the reduced contact radius
    Y = 1  # q = y = x^2 / 2 (additive noise for eq. A4's overdamped limit)

    def of_x(self, x):
        return 0.5 * x * x if self is Coordinate.Y else x


class Stepper(enum.IntEnum):
    """The stepper family (a module of `steppers/`; AMS's kernel family index)."""

    OVERDAMPED = 0  # additive overdamped in q, Euler or Heun with Brownian bridge
    UNDERDAMPED = 1  # BAOAB in (x, v)
    CONTACT = 2  # BAOAB in (x, p) with the geodesic drift of eq. A4


@dataclass(frozen=True)
class LangevinProblem:
    """One grid row of one model, in the model's coordinate and time unit."""

    model: "LangevinModel"
    c: np.ndarray  # (5,) coefficients of u(x)
    q0: float  # start (model coordinate)
    b: float  # absorbing point (model coordinate)
    qw: float  # reflecting wall (model coordinate; inf if none)
    beta: float  # U_b / kT of the model
    time_unit: float  # seconds per model time unit
    k_scale: float  # fastest local rate, 1 / model time unit
    T_pred: float  # predicted mean waiting time, model time units
    q_barrier: float = 0.0  # barrier top x1 (model coordinate)
    eps: float = 0.0  # underdamped: tau_L / tau0; contact: eps_c = m U_b / (Pc^2 tau_c^2)
    calculus: Calculus = Calculus.STRATONOVICH
    e: np.ndarray | None = None  # contact: dc/ds (the compliance delta = -(U_b/Pc) du/ds)


#: a brute-force batch runner: run(state, dt, n_max, n, out_t, out_c) -> trajectory-steps
BatchRunner = Callable[[np.ndarray, float, int, int, np.ndarray, np.ndarray], int]


@dataclass(frozen=True)
class BatchKernel:
    """A model's compiled batch kernel, whole or in bounded calls.

    `kernel(state, dt, n_max, n, out_t, out_c)` runs a batch to the end (a BatchRunner);
    `kernel.chunk(state, dt, n_max, n, out_t, out_c, lanes, budget)` runs at most
    `budget` lane-steps of it, `lanes = new_lanes(L)` holding the walkers between
    calls (the stepper's `run_chunk`: any sequence of calls gives the numbers of one
    whole call bit for bit; the batch is done when `finished(lanes)`)."""

    run: BatchRunner
    chunk: Callable[..., int]
    n_fields: int

    def __call__(self, state, dt, n_max, n, out_t, out_c) -> int:
        return self.run(state, dt, n_max, n, out_t, out_c)

    def new_lanes(self, L: int) -> tuple:
        """(fields, age, traj, ctl) of a batch not yet started (see `steppers.lanes`)."""
        return (np.zeros((self.n_fields, L)), np.zeros(L, dtype=np.int64), np.full(L, -1, dtype=np.int64),
                np.zeros(4, dtype=np.int64))

    @staticmethod
    def finished(lanes) -> bool:
        ctl = lanes[3]
        return bool(ctl[0]) and ctl[2] == 0


@dataclass(frozen=True)
class LangevinModel:
    name: str
    #: build(setup, opts, s, K) -> LangevinProblem for reduced load s and noise K
    build: Callable[..., LangevinProblem]
    coordinate: Coordinate
    stepper: Stepper
    #: dt (model units) from the dimensionless step kdt
    dt_of_kdt: Callable[[LangevinProblem, float], float]
    #: runner(problem, opts) -> BatchKernel (compiles the model's kernel on first call)
    runner: Callable[..., BatchRunner]
    #: AMS scores this model accepts; the first is what `ams.score: auto` picks
    ams_scores: tuple[str, ...]
    #: deterministic method giving this model's exact MFPT (T_pred is then exact), or None
    exact_method: str | None
    #: measured brute-force trajectory-steps per CPU second (scripts/bench_langevin.py)
    steps_per_cpu_s: float
    calculi: tuple[Calculus, ...] = (Calculus.STRATONOVICH,)
    #: dt: auto from max_bias directly (model units), where the kdt route does not fit
    dt_auto: Callable[[LangevinProblem, float], float] | None = None

    @property
    def inertial(self) -> bool:
        return self.stepper is not Stepper.OVERDAMPED


# ----------------------------------------------------------------------------------
# problem construction


def _thermal_edge(c, x2, beta) -> float:
    """The x above the well where beta (u(x) - u2) first reaches 3 (geometric search)."""
    u2 = float(reduced_energy(c, x2))
    hi = x2 + 0.05
    for _ in range(200):
        if beta * (float(reduced_energy(c, hi)) - u2) >= 3.0:
            break
        hi = x2 + 1.5 * (hi - x2)
    return hi


def _thermal_curvature(c, x1, x2, beta, x_wall, in_y: bool) -> float:
    """Largest u'' (or u''/x in y) on [x1, x_hi], beta (u(x_hi) - u2) = 3 (or the wall)."""
    hi = x_wall if math.isfinite(x_wall) else _thermal_edge(c, x2, beta)
    x = np.linspace(x1, hi, 257)
    k = np.abs(reduced_curvature(c, x))
    if in_y:
        k = k / x
    return float(k.max())


def _row_landscape(setup, s):
    ls = setup.landscape
    sa = np.array([s])
    c = ls.coefficients(sa)[0]
    eq = ls.equilibria(sa)
    x1, x2 = float(eq.x1[0]), float(eq.x2[0])
    k1, k2 = (float(v[0]) for v in ls.reduced_curvatures(sa))
    return ls, sa, c, x1, x2, k1, k2


def _a_coordinate_scales(setup, s, K):
    """(c, x1, x2, k1, xw, beta, k_scale, T) of the a-coordinate models at (s, K)."""
    ls, sa, c, x1, x2, k1, k2 = _row_landscape(setup, s)
    xw = ls.x_wall
    beta = float(ls.energy_scale / setup.kT_eff(K))
    kw = beta * float(reduced_force(c, xw)) ** 2 if math.isfinite(xw) else k2
    k_scale = max(k1, kw, _thermal_curvature(c, x1, x2, beta, xw, False))
    T = math.exp(float(contact_log_mfpt(ls, sa, np.array([beta]), setup.absorb_at)[0]))
    return c, x1, x2, k1, xw, beta, k_scale, T


def _build_overdamped(setup, opts, s: float, K: float) -> LangevinProblem:
    c, x1, x2, _k1, xw, beta, k_scale, T = _a_coordinate_scales(setup, s, K)
    return LangevinProblem(MODELS["overdamped"], c, x2, setup.absorb_at * x1, xw, beta, setup.time_scale,
                           k_scale, T, q_barrier=x1)


def _build_underdamped(setup, opts, s: float, K: float) -> LangevinProblem:
    c, x1, x2, k1, xw, beta, k_scale, T = _a_coordinate_scales(setup, s, K)
    eps = setup.tau_L / setup.time_scale
    r = math.sqrt(eps * k1)
    kappa = r / (math.sqrt(0.25 + r * r) + 0.5)
    # energy-diffusion regime (r >> 1) is slower than kramers_moderate: pad by (1 + r)
    T_pred = T * r / kappa * (1.0 + 0.1 * r)
    return LangevinProblem(MODELS["underdamped"], c, x2, setup.absorb_at * x1, xw, beta, setup.time_scale,
                           k_scale, T_pred, q_barrier=x1, eps=eps)


def _build_contact_overdamped(setup, opts, s: float, K: float) -> LangevinProblem:
    ls, sa, c, x1, x2, k1, k2 = _row_landscape(setup, s)
    xw = ls.x_wall
    b = setup.absorb_at * x1
    beta_c, tau_c = contact_overdamped_scales(setup, opts, K)
    beta_c = float(beta_c)
    calculus = Calculus(opts.interpretation)
    kw = beta_c * float(reduced_force(c, xw)) ** 2 if math.isfinite(xw) else k2 / x2
    k_scale = max(k1 / x1, kw, _thermal_curvature(c, x1, x2, beta_c, xw, True))
    T = math.exp(float(contact_overdamped_log_mfpt(ls, sa, np.array([beta_c]), setup.absorb_at,
                                                   ito=calculus is Calculus.ITO)[0]))
    qw = 0.5 * xw * xw if math.isfinite(xw) else math.inf
    return LangevinProblem(MODELS["contact_overdamped"], c, 0.5 * x2 * x2, 0.5 * b * b, qw, beta_c, tau_c,
                           k_scale, T, q_barrier=0.5 * x1 * x1, calculus=calculus)


def _build_contact(setup, opts, s: float, K: float) -> LangevinProblem:
    ls, sa, c, x1, x2, k1, k2 = _row_landscape(setup, s)
    xw = ls.x_wall
    beta_c, tau_c = contact_overdamped_scales(setup, opts, K)
    beta_c = float(beta_c)
    h = 1e-6
    e = (ls.coefficients(np.array([s + h]))[0] - ls.coefficients(np.array([s - h]))[0]) / (2 * h)
    eps_c = setup.m * ls.energy_scale / (ls.critical_load**2 * tau_c**2)
    x_hi = xw if math.isfinite(xw) else _thermal_edge(c, x2, beta_c)
    xs = np.linspace(x1, x_hi, 257)
    d = reduced_force(e, xs)  # the compliance slope: the same power sum, coefficients e
    mu = eps_c * d * d
    kk = np.abs(reduced_curvature(c, xs))
    tmin = float(np.min(np.minimum(mu / xs, np.sqrt(mu / np.maximum(kk, 1e-300)))))
    T = math.exp(float(contact_overdamped_log_mfpt(ls, sa, np.array([beta_c]), setup.absorb_at)[0]))
    return LangevinProblem(MODELS["contact"], c, x2, setup.absorb_at * x1, xw, beta_c, tau_c, 1.0 / tmin,
                           3.0 * T, q_barrier=x1, eps=eps_c, e=e)


def build_problem(setup, opts, s: float, K: float) -> LangevinProblem:
    """The `LangevinProblem` of model `opts.model` at reduced load s and noise K."""
    return MODELS[opts.model].build(setup, opts, s, K)


# ----------------------------------------------------------------------------------
# time step


def _dt_rate(problem: LangevinProblem, kdt: float) -> float:
    return kdt / problem.k_scale


def _dt_underdamped(problem: LangevinProblem, kdt: float) -> float:
    omega = math.sqrt(problem.k_scale / problem.eps)
    return kdt * min(problem.eps * 2.0, 1.0 / omega)


def _dt_underdamped_auto(problem: LangevinProblem, max_bias: float) -> float:
    """dt: auto of `underdamped`: min(2 eps kdt_s, kdt_w / omega), kdt_s the BAOAB kdt of
    `choose_dt` (strong friction), kdt_w = KDT_BAOAB_WEAK max_bias / 0.005 (weak friction,
    measured: see KDT_BAOAB_WEAK)."""
    kdt_s = min(KDT["baoab"] * math.sqrt(max_bias / 0.005), 0.2)
    kdt_w = min(KDT_BAOAB_WEAK * max_bias / 0.005, KDT_BAOAB_WEAK_MAX)
    omega = math.sqrt(problem.k_scale / problem.eps)
    return min(kdt_s * problem.eps * 2.0, kdt_w / omega)


#: Gauss-Legendre nodes of the barrier integral in `heun_barrier_bias`
_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)


def heun_barrier_bias(problem: LangevinProblem) -> float:
    """c with ln(rate_h / rate) ~ -c (k_scale dt)^2: the barrier term of the stochastic Heun
    chain's time-step bias (docs/langevin.md "Time step of the overdamped models").

    Heun's invariant density is rho (1 + h^2 g + O(h^3)) (h = dt / beta, W = beta V in the
    kernel coordinate q; the generator expansion of the step, scripts/derive_heun_bias.py), g =
    -(1/12) int W' W''^2 dq + local terms, which leave only O((k dt)^2) constants between
    the well and the barrier top (W' = 0 at both), so the part that grows with the barrier is
        c = beta / (12 k_scale^2) int_{q_barrier}^{q0} f f'^2 dq,   f = -dV/dq, f' = df/dq,
    i.e. (B/12) <(u''/k_scale)^2> over the energies from the well to the barrier top,
    B = barrier / kT (for `contact_overdamped` in y = x^2/2: f = -u'(x), f' = -u''(x)/x; its
    Ito drift, O(1/beta), is left out).  On a harmonic well the whole g gives the chain's
    exact stationary variance (kT/k)(2 - z)/(2 - z + z^2/2) = (kT/k)(1 - z^2/4 + ...), z = k dt:
    the estimate -(B/4) z^2 is that variance extrapolated to the barrier, 3 / <(u''/k)^2> times
    too large (30-54x for the sphere and the cone: the local term W'^2 W'' that makes up the
    rest vanishes at the barrier top, and u'' vanishes at the inflection point).  For the flat
    punch (well at the wall) the integral runs from the wall; unchecked there.
    Checked against the chain's exact MFPT (Nystrom, `testing.heun_chain_log_mfpt`,
    scripts/bias_heun.py): from 10 to 40 kT the bias moves by the law's difference within 2%;
    what does not grow with the barrier is ~ -0.07 (k dt)^2 (overdamped)."""
    xa = math.sqrt(2.0 * problem.q_barrier) if problem.model.coordinate is Coordinate.Y else problem.q_barrier
    xb = math.sqrt(2.0 * problem.q0) if problem.model.coordinate is Coordinate.Y else problem.q0
    x = 0.5 * (xa + xb) + 0.5 * (xb - xa) * _GL_X
    f = -reduced_force(problem.c, x)
    k = reduced_curvature(problem.c, x)
    if problem.model.coordinate is Coordinate.Y:  # dq = x dx, f' = -u''/x
        integrand = f * (k / x) ** 2 * x
    else:
        integrand = f * k * k
    integral = 0.5 * (xb - xa) * float(np.dot(_GL_W, integrand))
    return max(0.0, problem.beta * integral / (12.0 * problem.k_scale**2))


def _kdt_heun(problem: LangevinProblem, max_bias: float) -> float:
    """dt: auto's k dt for the Heun + bridge engines: KDT["heun"] sqrt(max_bias / 0.005)
    (at most 0.2; measured at ~4 kT, where the barrier term is small), and at most
    sqrt(BARRIER_SHARE max_bias / c) so that the barrier term c (k dt)^2 of
    `heun_barrier_bias`, which grows with the barrier, stays within its share of max_bias."""
    kdt = min(KDT["heun"] * math.sqrt(max_bias / 0.005), 0.2)
    c = heun_barrier_bias(problem)
    if c > 0.0:
        kdt = min(kdt, math.sqrt(BARRIER_SHARE * max_bias / c))
    return kdt


def choose_dt(problem: LangevinProblem, opts) -> float:
    """Time step in model units (explicit opts.dt is in seconds)."""
    if opts.dt is not None:
        return opts.dt / problem.time_unit
    if problem.model.dt_auto is not None:
        return problem.model.dt_auto(problem, opts.max_bias)
    scheme = "baoab" if problem.model.inertial else opts.scheme
    if scheme == "heun":
        return problem.model.dt_of_kdt(problem, _kdt_heun(problem, opts.max_bias))
    kdt = KDT[scheme] * math.sqrt(opts.max_bias / 0.005) if scheme != "euler" else KDT["euler"] * opts.max_bias / 0.005
    kdt = min(kdt, 0.2 if scheme != "euler" else 0.1)
    return problem.model.dt_of_kdt(problem, kdt)


# ----------------------------------------------------------------------------------
# brute-force kernels (imported on first use: a sweep compiles only what it runs)


def _overdamped_runner(problem: LangevinProblem, opts) -> BatchKernel:
    from .steppers import overdamped as od

    model = int(problem.model.coordinate)
    key = (model, 1 if opts.scheme == "heun" else 0)
    kernel, chunk_kernel = od.KERNELS[key], od.CHUNK_KERNELS[key]
    ito = problem.calculus.kernel_flag
    x_from = math.sqrt(2.0 * problem.q_barrier) if model else problem.q_barrier
    x_to = 1.0 if math.isfinite(problem.qw) else 100.0 * x_from
    q_hi = {}

    def guard(dt):
        if dt not in q_hi:
            q_hi[dt] = od.guard_threshold(problem.c, model, ito / problem.beta, dt, THETA, x_from, x_to)
        return q_hi[dt]

    def run(state, dt, n_max, n, out_t, out_c):
        return kernel(state, problem.c, ito, problem.q0, problem.b, problem.qw, problem.beta,
                      dt, n_max, n, opts.crossing_correction, THETA, guard(dt), out_t, out_c)

    def chunk(state, dt, n_max, n, out_t, out_c, lanes, budget):
        return chunk_kernel(state, problem.c, ito, problem.q0, problem.b, problem.qw, problem.beta,
                            dt, n_max, n, opts.crossing_correction, THETA, guard(dt), out_t, out_c,
                            *lanes, int(budget))
    return BatchKernel(run, chunk, od.N_FIELDS)


def _underdamped_runner(problem: LangevinProblem, opts) -> BatchKernel:
    from .steppers import underdamped as ud

    def run(state, dt, n_max, n, out_t, out_c):
        return ud.run_batch(state, problem.c, problem.q0, problem.b, problem.qw, problem.beta,
                            problem.eps, dt, n_max, n, THETA, out_t, out_c)

    def chunk(state, dt, n_max, n, out_t, out_c, lanes, budget):
        return ud.run_chunk(state, problem.c, problem.q0, problem.b, problem.qw, problem.beta,
                            problem.eps, dt, n_max, n, THETA, out_t, out_c, *lanes, int(budget))
    return BatchKernel(run, chunk, ud.N_FIELDS)


def _contact_runner(problem: LangevinProblem, opts) -> BatchKernel:
    from .steppers import contact as ct

    def run(state, dt, n_max, n, out_t, out_c):
        return ct.run_batch(state, problem.c, problem.e, problem.q0, problem.b, problem.qw, problem.beta,
                            problem.eps, dt, n_max, n, THETA, out_t, out_c)

    def chunk(state, dt, n_max, n, out_t, out_c, lanes, budget):
        return ct.run_chunk(state, problem.c, problem.e, problem.q0, problem.b, problem.qw, problem.beta,
                            problem.eps, dt, n_max, n, THETA, out_t, out_c, *lanes, int(budget))
    return BatchKernel(run, chunk, ct.N_FIELDS)


# ----------------------------------------------------------------------------------
# the table (its order is the order `langevin.model` lists the choices in)

MODELS: dict[str, LangevinModel] = {m.name: m for m in (
    LangevinModel("overdamped", _build_overdamped, Coordinate.X, Stepper.OVERDAMPED, _dt_rate,
                  _overdamped_runner, ams_scores=("position",), exact_method="mfpt", steps_per_cpu_s=2.0e8),
    LangevinModel("underdamped", _build_underdamped, Coordinate.X, Stepper.UNDERDAMPED, _dt_underdamped,
                  _underdamped_runner, ams_scores=("energy", "position"), exact_method=None,
                  steps_per_cpu_s=2e8, dt_auto=_dt_underdamped_auto),
    LangevinModel("contact", _build_contact, Coordinate.X, Stepper.CONTACT, _dt_rate, _contact_runner,
                  ams_scores=("projected", "position", "energy"), exact_method=None, steps_per_cpu_s=8e7),
    LangevinModel("contact_overdamped", _build_contact_overdamped, Coordinate.Y, Stepper.OVERDAMPED, _dt_rate,
                  _overdamped_runner, ams_scores=("position",), exact_method="mfpt_contact",
                  steps_per_cpu_s=1.5e8, calculi=(Calculus.STRATONOVICH, Calculus.ITO)),
)}
