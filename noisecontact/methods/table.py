"""The one table of methods: name -> a loader returning its `Method`.

Every method noisecontact knows is listed here, in one place.  Loaders import their
module only when called, so a sweep compiles and imports only the methods it names.
To add a method: write its `Method` constant in a module of this package (a `run(config,
rows) -> MethodResult` built on the physics in `rates/` or the engine in `langevin/`)
and add one line below.
"""
from __future__ import annotations

from typing import Callable

from .base import Method


def _kramers() -> Method:
    from .kramers import KRAMERS
    return KRAMERS


def _kramers_moderate() -> Method:
    from .kramers import KRAMERS_MODERATE
    return KRAMERS_MODERATE


def _mfpt() -> Method:
    from .mfpt import MFPT
    return MFPT


def _mfpt_contact() -> Method:
    from .mfpt_contact import MFPT_CONTACT
    return MFPT_CONTACT


def _mfpt_underdamped() -> Method:
    from .underdamped import MFPT_UNDERDAMPED
    return MFPT_UNDERDAMPED


def _kramers_turnover() -> Method:
    from .underdamped import KRAMERS_TURNOVER
    return KRAMERS_TURNOVER


def _langevin() -> Method:
    from .langevin import LANGEVIN
    return LANGEVIN


def _ams() -> Method:
    from .ams import AMS
    return AMS


def _auto() -> Method:
    from .auto import AUTO
    return AUTO


def _ramp_exact() -> Method:
    from .ramp import RAMP_EXACT
    return RAMP_EXACT


def _drift_exact() -> Method:
    from .rolling import DRIFT_EXACT
    return DRIFT_EXACT


def _rolling_langevin() -> Method:
    from .rolling import ROLLING_LANGEVIN
    return ROLLING_LANGEVIN


def _fibrils_meanfield() -> Method:
    from .fibrils import FIBRILS_MEANFIELD
    return FIBRILS_MEANFIELD


def _fibril_bundle() -> Method:
    from .fibrils import FIBRIL_BUNDLE
    return FIBRIL_BUNDLE


#: method name -> loader.  Public so that tests can add a method (monkeypatch.setitem).
METHODS: dict[str, Callable[[], Method]] = {
    "kramers": _kramers,
    "kramers_moderate": _kramers_moderate,
    "mfpt": _mfpt,
    "mfpt_contact": _mfpt_contact,
    "mfpt_underdamped": _mfpt_underdamped,
    "kramers_turnover": _kramers_turnover,
    "langevin": _langevin,
    "ams": _ams,
    "auto": _auto,
    "ramp_exact": _ramp_exact,
    "drift_exact": _drift_exact,
    "rolling_langevin": _rolling_langevin,
    "fibrils_meanfield": _fibrils_meanfield,
    "fibril_bundle": _fibril_bundle,
}


#: method names users ask for that are deliberately not offered -> the one-line reason and
#: what to use instead (config.py raises it as the error for `method: <name>`)
NOT_OFFERED: dict[str, str] = {
    "mfpt_contact_inertial": (
        "not offered: eq. A4 with mass has friction zeta(a) = m a / c_f growing with a under a "
        "constant noise, so its local temperature m K c_f / (2 a) varies with a and the steady state "
        "is no known (Boltzmann) density for the exact phase-space solver to keep stationary "
        "(docs/rates.md); use langevin or ams with langevin.model: contact, or mfpt_contact for the "
        "overdamped limit"),
}


def known_methods() -> list[str]:
    return sorted(METHODS)


def get_method(name: str) -> Method:
    """The `Method` called `name`; KeyError if there is none."""
    try:
        loader = METHODS[name]
    except KeyError:
        raise KeyError(name) from None
    return loader()
