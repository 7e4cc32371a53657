"""What the AMS kernels are told about a grid row: the score, its levels z_A and z_1,
and the step parameters, as one typed record (`AMSParams`, a NamedTuple numba passes
by value).

Scores (reaction coordinates in [0, 1], 0 at the well q0, 1 at the absorbing point b):
position (q0 - q) / (q0 - b); energy (inertial models: the mechanical energy above the
well, which is what slow energy diffusion at weak friction moves); projected (`contact`:
the position x + p / x where friction alone would stop the walker).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ...contact.base import reduced_energy
from ...errors import ConfigError
from ..models import MODELS, THETA, LangevinModel, LangevinProblem, Stepper
from ..steppers import contact as ct

#: score codes of `AMSParams.score` (how the kernel's `score` reads a state)
SCORE_POSITION = 0
SCORE_ENERGY_UNDERDAMPED = 1  # kinetic energy eps v^2 / 2
SCORE_ENERGY_CONTACT = 2  # momentum p = mu(x) x': kinetic energy p^2 / (2 mu)
SCORE_PROJECTED = 3


class AMSParams(NamedTuple):
    """Step and score parameters of one row, in model units: scalars only (floats, and
    `score`, `bridge`; the coefficients as tuples of 5 floats), so that the kernels hold
    no array references in their inner loops."""

    c: tuple  # (c5, c3, c2, c1, cm) coefficients of u(x)
    ito_beta: float  # overdamped: Ito drift correction / beta (0 for Stratonovich)
    qmin: float  # floor of q inside the step (0.5 b)
    dt: float
    sig: float  # overdamped: sqrt(2 dt / beta)
    theta: float  # step guard threshold
    qw: float  # reflecting wall (inf if none)
    b: float  # absorbing point
    beta_over_dt: float  # overdamped: beta / dt (wall reflection and bridge exponent)
    bridge: bool  # overdamped: Brownian-bridge absorption
    hk: float  # underdamped: dt / (2 eps)
    h2e: float  # underdamped: dt^2 / eps
    hh: float  # inertial: dt / 2
    cfr: float  # underdamped: exp(-dt / eps)
    sv: float  # underdamped: O-step noise amplitude
    vth: float  # inertial: Maxwell velocity (momentum) scale at the start
    score: int  # SCORE_*
    u2: float  # energy score: u at the well
    du: float  # energy score: barrier height u(x1) - u2
    x1: float  # energy score: barrier top
    eps: float  # inertial: underdamped tau_L / tau0, contact eps_c
    zb: float  # energy score: position score of the barrier top
    e: tuple  # contact: dc/ds as 5 floats (zeros otherwise)
    beta: float  # contact: beta_c


def _five(a) -> tuple:
    return tuple(float(v) for v in np.asarray(a, dtype=float).reshape(5))


def choose_score(model: LangevinModel, aopts) -> str:
    """`ams.score`, with auto resolved to the model's first score: the energy score for
    `underdamped` (weak friction: energy diffusion); the projected position x + p / x for
    `contact` (strong friction with inertia: where the momentum alone would carry the
    walker; 40x fewer steps than the position score at 20 kT_c for the same error,
    docs/rare-events.md); the position score otherwise."""
    if aopts.score == "auto":
        return model.ams_scores[0]
    if aopts.score not in model.ams_scores:
        takes = " or ".join(m.name for m in MODELS.values() if aopts.score in m.ams_scores)
        raise ConfigError("ams.score", f"{aopts.score!r} needs langevin.model: {takes} (got {model.name!r})")
    return aopts.score


def build_params(problem: LangevinProblem, lopts, dt: float, score: str, landscape, s: float):
    """(AMSParams, overdamped step index 2 * coordinate + heun) of one row."""
    stepper = problem.model.stepper
    kw = dict(c=_five(problem.c), ito_beta=problem.calculus.kernel_flag / problem.beta,
              qmin=0.5 * problem.b, dt=dt, sig=math.sqrt(2.0 * dt / problem.beta), theta=THETA, qw=problem.qw,
              b=problem.b, beta_over_dt=problem.beta / dt,
              bridge=bool(stepper is Stepper.OVERDAMPED and lopts.crossing_correction),
              hk=0.0, h2e=0.0, hh=0.0, cfr=0.0, sv=0.0, vth=0.0, score=SCORE_POSITION, u2=0.0, du=0.0, x1=0.0,
              eps=float(problem.eps), zb=0.0, e=(0.0,) * 5, beta=0.0)
    step = 2 * int(problem.model.coordinate) + (1 if lopts.scheme == "heun" else 0)
    if stepper is Stepper.CONTACT:
        e = np.asarray(problem.e, dtype=float)
        mu0 = float(ct.effective_mass(problem.q0, e, problem.eps))
        kw.update(hh=0.5 * dt, e=_five(e), beta=problem.beta,
                  vth=math.sqrt(mu0 / (problem.beta * problem.q0)))  # Maxwell, local temperature
    if stepper is Stepper.UNDERDAMPED:
        eps = problem.eps
        cfr = math.exp(-dt / eps)
        kw.update(hh=0.5 * dt, hk=0.5 * dt / eps, h2e=dt * dt / eps, cfr=cfr,
                  sv=math.sqrt(max(0.0, 1.0 - cfr * cfr) / (problem.beta * eps)),
                  vth=math.sqrt(1.0 / (problem.beta * eps)))
    if score == "energy":  # inertial models only (checked by `choose_score`)
        eq = landscape.equilibria(np.array([s]))
        x1, x2 = float(eq.x1[0]), float(eq.x2[0])
        u2 = float(reduced_energy(problem.c, x2))
        kw.update(score=SCORE_ENERGY_UNDERDAMPED if stepper is Stepper.UNDERDAMPED else SCORE_ENERGY_CONTACT,
                  u2=u2, du=float(reduced_energy(problem.c, x1)) - u2, x1=x1,
                  zb=(problem.q0 - x1) / (problem.q0 - problem.b))
    elif score == "projected":  # contact only (checked by `choose_score`)
        kw.update(score=SCORE_PROJECTED)
    return AMSParams(**kw), step


def score_levels(problem: LangevinProblem, s: float, landscape, score: str, aopts) -> tuple[float, float]:
    """(z_A, z_1): score levels of A and Sigma, where beta (u - u_well) = region_kT and
    interface_kT on the barrier side of the well, clipped to 1/4 and 1/2 of the score of
    the barrier top."""
    eq = landscape.equilibria(np.array([s]))
    x1, x2 = float(eq.x1[0]), float(eq.x2[0])
    c = problem.c
    u2 = float(reduced_energy(c, x2))
    to_q = problem.model.coordinate.of_x
    den = problem.q0 - problem.b

    def z_of(x):
        return (problem.q0 - to_q(x)) / den

    def x_at(e):  # beta (u(x) - u2) = e on [x1, x2] (u decreasing there)
        lo, hi = x1, x2
        if problem.beta * (float(reduced_energy(c, x1)) - u2) <= e:
            return x1
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            if problem.beta * (float(reduced_energy(c, mid)) - u2) > e:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    zb = z_of(x1)
    if score == "energy":
        bdu = problem.beta * (float(reduced_energy(c, x1)) - u2)
        zA = zb * min(aopts.region_kT / bdu, 0.25)
        z1 = zb * min(aopts.interface_kT / bdu, 0.5)
        return zA, max(z1, 1.5 * zA)
    zA = min(z_of(x_at(aopts.region_kT)), 0.25 * zb)
    z1 = min(z_of(x_at(aopts.interface_kT)), 0.5 * zb)
    return zA, max(z1, 1.5 * zA)
