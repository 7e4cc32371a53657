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
and the weak-friction (turnover) rate's ingredients `well_action` and `melnikov_factor`.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from .langevin.rng import normal as _rng_normal
from .langevin.rng import normal_block as _rng_normal_block

__all__ = ["SPHERE", "FLAT", "CONE", "GEOMETRIES", "PARTICLE", "ROLLING", "Verbatim", "flow",
           "config_yaml", "build_config", "ramp_yaml", "fibrils_yaml", "rolling_yaml",
           "nested_quad_log_mfpt", "direct_log_J", "fill_normals", "fill_normals_block"]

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
