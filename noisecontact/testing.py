"""Helpers for the test suite and the benchmarks (not used by the library itself).

Config builders: one place that writes the small YAML configs the tests and benchmarks
run, instead of a copy of the same literal in every file.

    config_yaml()                          # the paper's sphere, one load, kramers + mfpt
    config_yaml("flat", load=[0.3, 0.8], noise={"barrier_over_kT": [2, 6]},
                method=["mfpt", "langevin"], langevin={"model": "underdamped"})
    config_yaml(contact={"W": 0.02, "R": None})   # override one key, drop another
    build_config(...)                      # the same, parsed: a Config

Values are written in YAML flow style: numbers, strings, lists and dicts as themselves,
`None` leaves a key out, and a `Verbatim` string is pasted as YAML text (for the odd
fragment a test wants to write itself, e.g. a typo).

Reference implementations, slow and independent of the production code, that only tests
and benchmarks use: `nested_quad_log_mfpt` (the MFPT by nested adaptive quadrature),
`direct_log_J` (the tilted-washboard drift integral by brute force), and the two
reference normal generators over `langevin.rng` (`fill_normals`, `fill_normals_block`),
and the weak-friction (turnover) rate's ingredients `well_action` and `melnikov_factor`;
`heun_chain_log_mfpt`, the exact MFPT of the overdamped kernel's discrete Heun chain
(Nystrom), the reference of its time-step bias.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from .contact.power_sum import reduced_curvature, reduced_force
from .langevin.models import Coordinate
from .langevin.rng import normal as _rng_normal
from .langevin.rng import normal_block as _rng_normal_block

__all__ = ["SPHERE", "FLAT", "CONE", "GEOMETRIES", "PARTICLE", "ROLLING", "Verbatim", "flow",
           "config_yaml", "build_config", "ramp_yaml", "fibrils_yaml", "rolling_yaml",
           "nested_quad_log_mfpt", "direct_log_J", "fill_normals", "fill_normals_block",
           "heun_chain_drift", "heun_chain_log_mfpt"]

#: the paper's sphere (R = 100 um, E* = 1 MPa, W = 40 mJ/m^2) and the flat punch and cone
#: the tests use beside it
SPHERE = {"geometry": "sphere", "E_star": 1.0e6, "W": 0.04, "R": 100.0e-6}
FLAT = {"geometry": "flat", "E_star": 1.0e6, "W": 0.04, "punch_radius": 20.0e-6}
CONE = {"geometry": "cone", "E_star": 1.0e6, "W": 0.04, "beta_deg": 10}
GEOMETRIES = {"sphere": SPHERE, "flat": FLAT, "cone": CONE}
#: the paper's particle: m = 4.2 ug, tau_L = 10 ms
PARTICLE = {"m": 4.2e-9, "tau_L": 0.01}
#: a small rolling system (tilted periodic potential)
ROLLING = {"wavelength": 1.0e-6, "U_b": 1.0e-18, "m": 1.0e-3, "tau_L": 1.0, "inertia_factor": 1.4}


class Verbatim(str):
    """YAML text pasted as is by `flow` (a plain str is written as a YAML string)."""


def _number(x: float) -> str:
    """A float as YAML 1.1 reads it back as the same float: PyYAML wants a dot in the
    mantissa and a sign in the exponent (`1e-05` would be a string)."""
    if not math.isfinite(x):
        return {math.inf: ".inf", -math.inf: "-.inf"}.get(x, ".nan")
    text = repr(float(x))
    if "e" in text:
        mant, exp = text.split("e")
        if "." not in mant:
            mant += ".0"
        if exp[0] not in "+-":
            exp = "+" + exp
        text = f"{mant}e{exp}"
    return text


def flow(value) -> str:
    """`value` as YAML flow text (dict keys with a None value are left out)."""
    if isinstance(value, Verbatim):
        return str(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return _number(float(value))
    if isinstance(value, str):
        return value
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {flow(v)}" for k, v in value.items() if v is not None) + "}"
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(flow(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as YAML")


def _merged(base: dict, overrides: dict | None) -> dict:
    out = dict(base)
    out.update(overrides or {})
    return out


def config_yaml(geometry: str = "sphere", *, name=None, system=None, contact: dict | None = None,
                particle: dict | None = None, load=(0.5,), noise=None, method=("kramers", "mfpt"),
                seed=None, **sections) -> str:
    """A contact-system config as YAML text, one top-level key per line.

    geometry: "sphere", "flat" or "cone" (the GEOMETRIES defaults); contact / particle:
    keys overriding the defaults (a None value drops the key); load: a list of reduced
    loads P/Pc, or a mapping such as {"newton": [...]} or {"reduced": {"start": ...}};
    noise: the `sweep.noise` mapping (default {"barrier_over_kT": [5.0]}); method: a list
    of method names or one name; sections: further top-level keys in the order given
    (absorb_at, langevin, ams, fibrils, ...), None leaving one out.
    """
    load_map = load if isinstance(load, (dict, Verbatim)) else {"reduced": list(load)}
    doc = {
        "name": name,
        "system": system,
        "contact": _merged(GEOMETRIES[geometry], contact),
        "particle": _merged(PARTICLE, particle),
        "sweep": {"load": load_map, "noise": {"barrier_over_kT": [5.0]} if noise is None else noise},
        "method": method,
        "seed": seed,
    }
    doc.update(sections)
    return "".join(f"{key}: {flow(value)}\n" for key, value in doc.items() if value is not None)


def build_config(geometry: str = "sphere", **kw):
    """`config_yaml(geometry, **kw)` parsed: a Config."""
    from .config import parse_config

    return parse_config(config_yaml(geometry, **kw))


def ramp_yaml(geometry: str = "sphere", *, rates=(1.0e-4,), rate_key: str = "reduced", start=None,
              rate_method=None, noise=None, method=("ramp_exact",), **kw) -> str:
    """A `protocol: ramp` config (docs/ramps.md): `config_yaml` with sweep.loading_rate
    {rate_key: rates} in place of sweep.load and a `ramp` section (start: a mapping such as
    {"reduced": 0.2}; rate_method: a ramp.rate_method name; None leaves a key out)."""
    ramp = {"start": start, "rate_method": rate_method}
    text = config_yaml(geometry, method=method, noise=noise, **kw)
    text = text.replace("sweep: {load: {reduced: [0.5]}, ", f"sweep: {{loading_rate: {flow({rate_key: list(rates)})}, ")
    extra = f"ramp: {flow(ramp)}\n" if any(v is not None for v in ramp.values()) else ""
    return "protocol: ramp\n" + extra + text


def fibrils_yaml(geometry: str = "sphere", *, fibrils: dict | None = None, method=("fibrils_meanfield",),
                 **kw) -> str:
    """A fibril-bundle config (system: fibrils) on a contact geometry; `fibrils` overrides
    the section's defaults {single_rate: kramers, count: 100} (a Verbatim replaces it)."""
    section = fibrils if isinstance(fibrils, Verbatim) else _merged({"single_rate": "kramers", "count": 100}, fibrils)
    kw.setdefault("system", "fibrils")
    # the fibrils section sits before sweep, as the shipped configs write it
    text = config_yaml(geometry, method=method, **kw)
    head, sep, tail = text.partition("sweep: ")
    return f"{head}fibrils: {flow(section)}\n{sep}{tail}"


def rolling_yaml(*, name=None, rolling: dict | None = None, bias=(0.5,), noise=None,
                 method=("drift_exact",), seed=None, **sections) -> str:
    """A rolling config (system: rolling): ROLLING overridden by `rolling`, reduced biases
    F/F_c `bias` (or a mapping), `noise` (default {"barrier_over_kT": [2.0]})."""
    doc = {
        "name": name,
        "system": "rolling",
        "rolling": _merged(ROLLING, rolling),
        "sweep": {"bias": bias if isinstance(bias, (dict, Verbatim)) else {"reduced": list(bias)},
                  "noise": {"barrier_over_kT": [2.0]} if noise is None else noise},
        "method": method,
        "seed": seed,
    }
    doc.update(sections)
    return "".join(f"{key}: {flow(value)}\n" for key, value in doc.items() if value is not None)


# --- reference implementations (tests and benchmarks only) --------------------------------

def nested_quad_log_mfpt(landscape, s: float, beta: float, absorb_at: float, tol: float = 1e-11) -> float:
    """log(T / tau0) by nested adaptive Gauss-Kronrod (scipy.integrate.quad): slow, an
    independent reference for `rates.mfpt.contact_log_mfpt`.

    T = beta int_b^x2 dy int_y^R dz exp(beta (u(y) - u(z))), scaled by exp(-beta dU).
    Unreliable where the well is a wall and the barrier almost touches it (flat punch,
    1 - s < ~1e-2), where quad's extrapolation fails.
    """
    from scipy import integrate

    c = [float(v) for v in landscape.coefficients(np.array(s))]
    eq = landscape.equilibria(np.array(s))
    x1, x2 = float(eq.x1), float(eq.x2)

    def u(x):
        return c[0] * x**5 + c[1] * x**3 + c[2] * x**2 + c[3] * x + c[4] / x

    du = u(x1) - u(x2)
    R = landscape.x_wall if math.isfinite(landscape.x_wall) else x2 + 3.0

    def inner(y):
        pts = [p for p in (x1, x2) if y < p < R]
        uy = u(y)
        return integrate.quad(lambda z: math.exp(beta * (uy - u(z) - du)), y, R, points=pts or None,
                              epsabs=0, epsrel=tol, limit=200)[0]

    outer = integrate.quad(inner, absorb_at * x1, x2, points=[x1], epsabs=0, epsrel=tol, limit=200)[0]
    return math.log(beta * outer) + beta * du


def heun_chain_drift(prob, q, dt: float = 0.0, theta: float = 0.5):
    """(F, F') in the kernel's coordinate q: the drift -u'(x) (model 0: q = x; model 1:
    q = y = x^2/2, Stratonovich) at max(q, b/2) as the kernel floors it, times the kernel's
    step guard 1 / (1 + max(0, dt k - theta)), k = -df/dq (steppers/overdamped.py; 1 wherever
    dt k <= theta), and its q-derivative."""
    c = prob.c
    floored = q < 0.5 * prob.b  # the kernel floors the coordinate at qmin = b / 2
    qq = np.maximum(q, 0.5 * prob.b)
    if prob.model.coordinate == Coordinate.X:
        x = qq
        f, df = -reduced_force(c, x), -reduced_curvature(c, x)
        d2f = -(60 * c[0] * x**2 + 6 * c[1] - 6 * c[4] / x**4)
    else:
        x = np.sqrt(2.0 * qq)
        u2 = reduced_curvature(c, x)
        u3 = 60 * c[0] * x**2 + 6 * c[1] - 6 * c[4] / x**4
        f, df = -reduced_force(c, x), -u2 / x
        d2f = -u3 / x**2 + u2 / x**3
    df = np.where(floored, 0.0, df)
    d2f = np.where(floored, 0.0, d2f)
    over = dt * (-df) - theta
    g = np.where(over > 0, 1.0 / (1.0 + np.maximum(over, 0.0)), 1.0)
    dg = np.where(over > 0, dt * d2f * g * g, 0.0)  # d/dq of 1/(1 + dt k - theta), k = -f'
    return g * f, g * df + dg * f


def _well_energy(prob, q_from, q_to, n=2001):
    """beta (V(q_to) - V(q_from)), V the potential of the drift in q (u itself for model 0;
    int x u'(x) dx for the y coordinate of `contact_overdamped`)."""
    q = np.linspace(q_from, q_to, n)
    f, _ = heun_chain_drift(prob, q)
    return -prob.beta * float(np.trapezoid(f, q))


def _xi_of(prob, q, y, dt, sig, f, iters=60):
    """xi with G_q(xi) = y (Newton; G is increasing wherever the guarded dt |F'| < 2), and G'(xi)."""
    xi = (y - q - dt * f) / sig
    for _ in range(iters):
        ft, dft = heun_chain_drift(prob, q + f * dt + sig * xi, dt)
        step = (q + 0.5 * dt * (f + ft) + sig * xi - y) / (sig * (1.0 + 0.5 * dt * dft))
        xi = xi - step
        if np.all(np.abs(step) < 1e-14 * (1.0 + np.abs(xi))):
            break
    _, dft = heun_chain_drift(prob, q + f * dt + sig * xi, dt)
    return xi, sig * (1.0 + 0.5 * dt * dft)


def heun_chain_log_mfpt(prob, dt: float, per_sigma: float = 4.0, width: float = 11.0, bridge: bool = True,
                        top_kt: float = 50.0) -> tuple[float, int]:
    """(ln T, nodes): T the exact mean first-passage time (model units) of the discrete
    chain the overdamped kernel runs (stochastic Heun with its step guard, Brownian-bridge kill
    exp(-beta (q_n - b)(q_{n+1} - b) / dt) if `bridge`, absorbed at q <= b, crossings dated
    at mid-step) from prob.q0 to prob.b at step dt (model units), a `LangevinProblem` of
    `overdamped` or Stratonovich `contact_overdamped` without a wall (sphere, cone).

    The one-step density is phi(xi) / G'(xi) with q' = G(xi) = q + (dt/2)(f(q) + f(q + f dt
    + sigma xi)) + sigma xi, sigma = sqrt(2 dt / beta) (one Newton solve per node pair).
    T = dt + P T is discretised by Nystrom on a uniform grid through q0 (spacing sigma /
    per_sigma; the trapezoid sums of each row renormalised to the exact mass above b, the
    exit probability kept separately) and solved by state reduction from both ends towards
    q0 (Grassmann-Taksar-Heyman: sums of positive terms only, so T keeps its relative
    accuracy at 40 kT, where a plain solve of (I - P) T = dt loses every digit).
    Independent of the kernel's code; the continuous-time limit is `mfpt`."""
    if math.isfinite(prob.qw):
        raise ValueError("the Nystrom reference has no wall (sphere and cone only)")
    beta, b, q0 = prob.beta, prob.b, prob.q0
    sig = math.sqrt(2.0 * dt / beta)
    h = sig / per_sigma
    q_hi = q0 + sig
    while _well_energy(prob, q0, q_hi) < top_kt:
        q_hi += 2.0 * sig
    q_hi += width * sig
    m = max(1, int(round((q0 - b) / h)))
    h = (q0 - b) / m  # b and q0 are nodes: b + k h, k = 0 .. ; node 0 (b) absorbs
    n = m + int(math.ceil((q_hi - q0) / h)) + 1
    grid = b + h * np.arange(n)
    i0 = m
    w = int(math.ceil(width * sig / h)) + 2  # half window, in nodes, around the drifted mean
    f_all, _ = heun_chain_drift(prob, grid, dt)
    shift = np.rint(dt * f_all / h).astype(int)  # the drift in nodes
    cols = np.arange(n)[:, None] + shift[:, None] + np.arange(-w, w + 1)[None, :]
    inside = (cols >= 0) & (cols < n)
    cols = np.clip(cols, 0, n - 1)
    q = np.broadcast_to(grid[:, None], cols.shape)
    f = np.broadcast_to(f_all[:, None], cols.shape)
    y = grid[cols]
    xi, gp = _xi_of(prob, q, y, dt, sig, f)
    # trapezoid weights on [b, inf): h, and h / 2 at b
    wt = np.where(cols == 0, 0.5 * h, h)
    p = np.where(inside, np.exp(-0.5 * xi * xi) / math.sqrt(2.0 * math.pi) / gp * wt, 0.0)
    from scipy.special import ndtr

    xb, _ = _xi_of(prob, grid, np.full(n, b), dt, sig, f_all)
    absorbed = ndtr(xb)  # P(q' <= b | q)
    p *= ((1.0 - absorbed) / p.sum(axis=1))[:, None]  # the trapezoid sums renormalised to the mass above b
    kill = np.exp(-beta * (q - b) * (y - b) / dt) if bridge else np.zeros_like(y)
    kill = np.where(cols == 0, 1.0, kill)  # landing on b is absorption
    e = absorbed + np.sum(p * kill, axis=1)
    P = np.zeros((n, n))
    rows = np.broadcast_to(np.arange(n)[:, None], cols.shape)
    np.add.at(P, (rows[inside], cols[inside]), (p * (1.0 - kill))[inside])
    P[:, 0] = 0.0
    e[0] = 1.0  # never entered (its column is zero); kept only to make the elimination uniform
    np.fill_diagonal(P, 0.0)  # d_k = e_k + sum_{j != k} P_kj: the diagonal is never used
    band = int(np.abs(shift).max()) + w + 1
    r = np.full(n, dt)
    alive = np.ones(n, dtype=bool)
    # eliminate from both ends towards the start: the fill stays inside the band
    for k in list(range(n - 1, i0, -1)) + list(range(0, i0)):
        alive[k] = False
        lo, hi = max(0, k - band), min(n, k + band + 1)
        idx = np.arange(lo, hi)[alive[lo:hi]]
        dk = e[k] + P[k, idx].sum()
        col = P[idx, k]
        P[np.ix_(idx, idx)] += np.outer(col, P[k, idx] / dk)
        e[idx] += col * (e[k] / dk)
        r[idx] += col * (r[k] / dk)
        P[idx, k] = 0.0
    return math.log(r[i0] / e[i0] - 0.5 * dt), n


def direct_log_J(b: float, f: float, nx: int = 4000, ny: int = 200) -> float:
    """log J(b, f) from the original double integral, brute force: an independent
    reference for `rates.drift.log_J`.  Trapezoid in x (periodic, so spectrally
    accurate) times 20-point Gauss-Legendre on ny panels in y."""
    x = np.arange(nx) / nx
    gy, gw = np.polynomial.legendre.leggauss(20)
    e = np.linspace(0, 1, ny + 1)
    y = ((e[:-1, None] + e[1:, None]) / 2 + (e[1:, None] - e[:-1, None]) / 2 * gy).ravel()
    w = ((e[1:, None] - e[:-1, None]) / 2 * gw).ravel()
    ex = 0.5 * b * (np.sin(2 * np.pi * x[:, None]) - np.sin(2 * np.pi * (x[:, None] - y[None, :]))) - f * y
    mx = ex.max()
    return mx + np.log(np.sum(np.exp(ex - mx) * w[None, :]) / nx)


@nb.njit(cache=True)
def fill_normals(s, out):
    """out[l, j] for lanes l: exact N(0,1) via `langevin.rng.normal` (the scalar path)."""
    L, n = out.shape
    for l in range(L):
        for j in range(n):
            out[l, j] = _rng_normal(s, l)


@nb.njit(cache=True)
def fill_normals_block(s, out):
    """out[j, l]: successive `langevin.rng.normal_block` calls (the engine's path)."""
    n, L = out.shape
    z = np.empty(L)
    raw = np.empty(L, dtype=np.uint64)
    for j in range(n):
        _rng_normal_block(s, z, raw)
        out[j, :] = z
