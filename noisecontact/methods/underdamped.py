"""Methods `mfpt_underdamped` (the exact mean first-passage time of the underdamped
a-coordinate model, by a Boltzmann-exact phase-space solver) and `kramers_turnover`
(Mel'nikov-Meshkov's turnover rate): adapters over `rates.underdamped_mfpt` and
`rates.turnover`."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..rates.common import contact_scales, rate_columns
from ..rates.turnover import THEORIES, contact_turnover_rates
from ..rates.underdamped_mfpt import contact_underdamped_rates, underdamped_cpu_seconds
from ..readers import check_keys, read_choice
from .base import COMMON_COLUMNS, Method, MethodResult

#: the relative accuracy the solver aims at; rows whose own estimate exceeds it are named
#: in a warning (docs/rates.md has the measured accuracy table)
TARGET_REL_ERROR = 1e-3
#: omega_b tau_L range over which the solver is validated (tests/unit/test_underdamped_mfpt.py)
VALIDATED_DAMPING = (0.002, 100.0)

MFPT_UNDERDAMPED_COLUMNS = dict(COMMON_COLUMNS, rate_qs="1/s", log_rate_qs="ln(1/s)",
                                rate_error_estimate="1", rate_qs_error_estimate="1")
KRAMERS_TURNOVER_COLUMNS = dict(COMMON_COLUMNS, log_depopulation_factor="1", delta="1",
                                kramers_kappa="1")


def _accuracy_warnings(columns) -> list[str]:
    """Row-independent texts (the runner deduplicates warnings across work units)."""
    out = []
    if np.any(columns["rate_error_estimate"] > TARGET_REL_ERROR):
        out.append(f"mfpt_underdamped: some rows have an estimated relative error above {TARGET_REL_ERROR:g} "
                   "(measured accuracy table in docs/rates.md); "
                   "see the rate_error_estimate column")
    lo, hi = VALIDATED_DAMPING
    r = columns["damping_ratio"]
    if np.any((r < lo) | (r > hi)):
        out.append(f"mfpt_underdamped: omega_b*tau_L outside the validated range [{lo:g}, {hi:g}] "
                   "in some rows (see the damping_ratio column)")
    return out


def run_mfpt_underdamped(config, rows) -> MethodResult:
    setup = config.setup
    _du, _beta, _k1, _k2, columns = contact_scales(setup, rows)
    ud = contact_underdamped_rates(setup, rows)
    columns.update(rate_columns(ud["log_rate"]))
    qs = rate_columns(ud["log_rate_qs"])
    columns["rate_qs"], columns["log_rate_qs"] = qs["rate"], qs["log_rate"]
    columns["rate_error_estimate"] = np.asarray(ud["rate_error_estimate"], dtype=float)
    columns["rate_qs_error_estimate"] = np.asarray(ud["rate_qs_error_estimate"], dtype=float)
    return MethodResult(columns, warnings=_accuracy_warnings(columns))


def mfpt_underdamped_cost(config, rows, by_barrier: bool = True):
    """CPU-s per row (underdamped_cpu_seconds).  by_barrier=False: every energy-grid row at the
    low-barrier cost (ramp_exact: its rate evaluations run from the start load to Pc, where
    the barrier falls below 10 kT)."""
    du, beta, _k1, _k2, columns = contact_scales(config.setup, rows)
    wall = bool(np.isfinite(config.setup.landscape.x_wall))
    return underdamped_cpu_seconds(columns["damping_ratio"], du * beta if by_barrier else None, wall)


@dataclass(frozen=True)
class TurnoverOptions:
    """The `turnover` config section (read by `method: kramers_turnover`)."""

    theory: str = "mm"  # mm: Mel'nikov-Meshkov; pgh: Pollak-Grabert-Hanggi

    def describe(self) -> dict:
        return dict(self.__dict__)


def parse_turnover(raw, path: str = "turnover") -> TurnoverOptions:
    """`turnover: {theory: mm | pgh}` (strict keys; one-line errors naming the key)."""
    if raw is None:
        return TurnoverOptions()
    check_keys(raw, path, {"theory"})
    kw = {}
    if "theory" in raw:
        kw["theory"] = read_choice(raw["theory"], f"{path}.theory", THEORIES)
    return TurnoverOptions(**kw)


def run_kramers_turnover(config, rows) -> MethodResult:
    setup = config.setup
    _du, _beta, _k1, _k2, columns = contact_scales(setup, rows)
    t = contact_turnover_rates(setup, rows, config.section("turnover").theory)
    columns.update(rate_columns(t["log_rate"]))
    columns["log_depopulation_factor"] = np.asarray(t["log_A"], dtype=float)
    columns["delta"] = np.asarray(t["delta"], dtype=float)
    columns["kramers_kappa"] = np.asarray(t["kappa"], dtype=float)
    return MethodResult(columns)


def kramers_turnover_cost(config, rows):
    return np.full(len(rows), 2e-3)


MFPT_UNDERDAMPED = Method("mfpt_underdamped", run_mfpt_underdamped, MFPT_UNDERDAMPED_COLUMNS,
                          cost=mfpt_underdamped_cost, batch_size=1,
                          description="mean first-passage time of the underdamped a-coordinate model "
                                      "(phase-space solver, Boltzmann-exact), rate = 1/MFPT; also the "
                                      "quasi-stationary rate and error estimates")
KRAMERS_TURNOVER = Method("kramers_turnover", run_kramers_turnover, KRAMERS_TURNOVER_COLUMNS,
                          cost=kramers_turnover_cost, batch_size=256, sections=("turnover",),
                          description="Mel'nikov-Meshkov turnover rate: kramers_moderate times the "
                                      "depopulation factor A(Delta) (turnover.theory: pgh for "
                                      "Pollak-Grabert-Hanggi)")
