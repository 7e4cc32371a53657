"""Rate tables for collapse fits: from our HDF5 results or from a lab's CSV.

A `RateTable` holds, per point, the load magnitude |P| (N), 1/K (s^3/m^2), ln(rate) and
the standard error of ln(rate) (rate_stderr / rate, the delta method; None when the
rates carry no error, e.g. deterministic methods).  HDF5 tables always use the stored
`log_rate`, which stays finite where `rate` underflows to 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import h5py
import numpy as np

from ..errors import InputError
from ..readers import finite_number, read_csv_table

#: K and 1/K of a CSV row must both be normal floats (K = 1e-320 gives 1/K = inf and a singular fit)
CSV_NOISE_RANGE = (1e-300, 1e300)


@dataclass(frozen=True)
class RateTable:
    load: np.ndarray  # |P| or |F| in N
    inv_K: np.ndarray  # s^3/m^2
    log_rate: np.ndarray  # ln(rate / rate units)
    log_stderr: np.ndarray | None  # standard error of ln(rate), or None
    source: str
    kind: str  # "hdf5" | "csv"
    method: str | None = None
    load_name: str = "P"
    load_sign: float = -1.0  # sign of the loads as measured (for reporting Pc)
    rate_units: str = "1/s"
    constants: dict = field(default_factory=dict)
    notes: tuple = ()

    def __len__(self) -> int:
        return int(self.load.size)

    @property
    def K(self) -> np.ndarray:
        return 1.0 / self.inv_K

    @property
    def Pc_known(self) -> float | None:
        """|Pc| from the geometry (HDF5 input), else None."""
        v = self.constants.get("Pc", self.constants.get("Fc"))
        return abs(float(v)) if v is not None and math.isfinite(float(v)) and v != 0 else None

    @property
    def B_physical(self) -> float | None:
        """2 U_b / (m tau_L) (eq. 7), when the constants are known."""
        c = self.constants
        try:
            return 2.0 * float(c["U_b"]) / (float(c["m"]) * float(c["tau_L"]))
        except (KeyError, TypeError, ValueError, ZeroDivisionError):
            return None

    def groups(self) -> tuple[np.ndarray, np.ndarray]:
        """(unique loads ascending, group index of each point); loads equal to 1e-12 are one."""
        key = np.round(self.load / max(float(np.max(self.load)), 1e-300), 12)
        uniq, inv = np.unique(key, return_inverse=True)
        loads = np.array([self.load[inv == g].mean() for g in range(uniq.size)])
        return loads, inv

    def select(self, load_range=None, inv_K_range=None) -> "RateTable":
        keep = np.ones(len(self), dtype=bool)
        notes = list(self.notes)
        if load_range is not None:
            lo, hi = sorted(abs(v) for v in load_range)
            keep &= (self.load >= lo) & (self.load <= hi)
            notes.append(f"loads restricted to |{self.load_name}| in [{lo:.6g}, {hi:.6g}] N")
        if inv_K_range is not None:
            lo, hi = sorted(inv_K_range)
            keep &= (self.inv_K >= lo) & (self.inv_K <= hi)
            notes.append(f"1/K restricted to [{lo:.6g}, {hi:.6g}] s^3/m^2")
        if not keep.any():
            raise InputError("the selected load / noise ranges leave no data points")
        return replace(self, load=self.load[keep], inv_K=self.inv_K[keep], log_rate=self.log_rate[keep],
                       log_stderr=None if self.log_stderr is None else self.log_stderr[keep],
                       notes=tuple(notes))

    def describe(self) -> dict:
        loads, _ = self.groups()
        out = {"source": self.source, "kind": self.kind, "method": self.method, "load_name": self.load_name,
               "rate_units": self.rate_units,
               "n_points": len(self), "n_loads": int(loads.size),
               "load_range_N": [float(self.load.min()), float(self.load.max())],
               "inv_K_range": [float(self.inv_K.min()), float(self.inv_K.max())],
               "weighted": self.log_stderr is not None, "notes": list(self.notes)}
        if self.Pc_known:
            out["reduced_load_range"] = [float(self.load.min() / self.Pc_known),
                                         float(self.load.max() / self.Pc_known)]
        return out


def _sign(values) -> float:
    nz = np.asarray(values)[np.asarray(values) != 0]
    return float(np.sign(nz[0])) if nz.size else -1.0


# ----------------------------------------------------------------------------------
def is_hdf5(path) -> bool:
    try:
        return h5py.is_hdf5(path)
    except OSError:
        return False


def load_table(path, *, method=None, unweighted=False, **csv_options) -> RateTable:
    """A RateTable from an HDF5 results file or a CSV table (detected by content)."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if path.is_dir():
        raise InputError(f"{path}: is a directory, expected an HDF5 results file or a CSV table")
    if is_hdf5(path):
        if any(v is not None for v in csv_options.values()):
            used = [k.replace("_", "-") for k, v in csv_options.items() if v is not None]
            raise InputError(f"--{used[0]} applies to CSV tables only; {path} is an HDF5 results file")
        return from_results(path, method=method, use_stderr=not unweighted)
    if method is not None:
        raise InputError(f"--method applies to HDF5 results only; {path} is read as a CSV table")
    return from_csv(path, use_stderr=not unweighted, **csv_options)


def from_results(path, method=None, use_stderr=True) -> RateTable:
    from ..store import read_results

    res = read_results(path)
    methods = res.methods
    if not methods:
        raise InputError(f"{path}: the results file holds no methods")
    if method is None:
        if len(methods) > 1:
            raise InputError(f"{path} holds several methods ({', '.join(methods)}); choose one with --method")
        method = methods[0]
    t = res.table(method)
    load_name = "F" if "F" in t else "P"
    for col in (load_name, "K", "log_rate"):
        if col not in t:
            raise InputError(f"{path}: method '{method}' has no '{col}' column; cannot fit a collapse")
    P = np.asarray(t[load_name], dtype=float)
    K = np.asarray(t["K"], dtype=float)
    lr = np.asarray(t["log_rate"], dtype=float)
    done = np.asarray(t.get("done", np.ones_like(P)), dtype=bool)
    notes = []
    se = None
    if use_stderr and "rate_stderr" in t:
        rse = np.asarray(t["rate_stderr"], dtype=float)
        if np.any(np.isfinite(rse) & done):
            # stderr of ln(rate) by the delta method, computed in log space (rate may underflow)
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                se = np.exp(np.log(rse) - lr)
    ok = done & np.isfinite(P) & np.isfinite(K) & (K > 0) & np.isfinite(lr)
    if se is not None:
        bad_se = ok & ~(np.isfinite(se) & (se > 0))
        if np.any(bad_se):
            notes.append(f"{int(bad_se.sum())} rows without a usable rate_stderr dropped")
            ok &= ~bad_se
    if np.count_nonzero(~ok):
        dropped = int(np.count_nonzero(~ok)) - (int(bad_se.sum()) if se is not None else 0)
        if dropped:
            notes.append(f"{dropped} rows with a non-finite log_rate (no rate estimate) dropped")
    if not ok.any():
        raise InputError(f"{path}: method '{method}' has no finite rates to fit")
    constants = dict(res.constants)
    sign = _sign(P[ok]) if np.any(P[ok]) else float(np.sign(constants.get("Pc", -1.0)) or -1.0)
    return RateTable(load=np.abs(P[ok]), inv_K=1.0 / K[ok], log_rate=lr[ok],
                     log_stderr=None if se is None else se[ok], source=str(path), kind="hdf5",
                     method=method, load_name=load_name, load_sign=sign,
                     rate_units=res.units.get(method, {}).get("rate", "1/s") or "1/s",
                     constants=constants, notes=tuple(notes))


def from_csv(path, *, load_col=None, noise_col=None, noise_kind=None, rate_col=None, stderr_col=None,
             use_stderr=True) -> RateTable:
    """Read a CSV table with a header row.

    Columns: `load` (N; sign as measured, magnitudes used), `K` (m^2/s^3) or `inv_K`
    (s^3/m^2), `rate` (> 0, any rate-like quantity), optional `rate_stderr` (same units
    as rate).  Lines starting with '#' are comments; delimiter comma, semicolon or tab.
    """
    path = Path(path)
    header, body, linenos = read_csv_table(path, "a header row and data rows")

    def need(name, option, what):
        if name not in header:
            raise InputError(f"{path}: no column '{name}' ({what}); the header has: {', '.join(header)}"
                             f" (map another name with {option})")
        return header.index(name)

    i_load = need(load_col or "load", "--load-col", "load in N")
    if noise_col is not None:
        kind = noise_kind or ("inv_K" if noise_col.lower().startswith("inv") else "K")
        i_noise = need(noise_col, "--noise-col", "noise strength")
    else:
        if noise_kind is not None:
            names = {"K": "K", "inv_K": "inv_K"}
            i_noise, kind = need(names[noise_kind], "--noise-col", "noise strength"), noise_kind
        elif "K" in header and "inv_K" in header:
            raise InputError(f"{path}: both 'K' and 'inv_K' columns; choose one with --noise-col")
        elif "K" in header:
            i_noise, kind = header.index("K"), "K"
        elif "inv_K" in header:
            i_noise, kind = header.index("inv_K"), "inv_K"
        else:
            raise InputError(f"{path}: no noise column 'K' (m^2/s^3) or 'inv_K' (s^3/m^2); the header has: "
                             f"{', '.join(header)} (map another name with --noise-col)")
    i_rate = need(rate_col or "rate", "--rate-col", "rate > 0")
    if not use_stderr:
        i_se = None
    elif stderr_col is not None:
        i_se = need(stderr_col, "--stderr-col", "standard error of the rate")
    else:
        i_se = header.index("rate_stderr") if "rate_stderr" in header else None
    if not body:
        raise InputError(f"{path}: the table has a header but no data rows")

    def cell(r, i, lineno, name, allow_empty=False):
        if i >= len(r):
            raise InputError(f"{path}: line {lineno}: missing value for column '{name}' "
                             f"(row has {len(r)} fields, header {len(header)})")
        v = r[i].strip()
        if v == "" and allow_empty:
            return math.nan
        if v == "":
            raise InputError(f"{path}: line {lineno}: column '{name}' is empty")
        return finite_number(v, f"{path}: line {lineno}: column '{name}' value")

    P, N, R, S = [], [], [], []
    names = (header[i_load], header[i_noise], header[i_rate], None if i_se is None else header[i_se])
    for r, lineno in zip(body, linenos):
        if len(r) > len(header) and any(x.strip() for x in r[len(header):]):
            raise InputError(f"{path}: line {lineno}: {len(r)} fields but the header has {len(header)}")
        p = cell(r, i_load, lineno, names[0])
        k = cell(r, i_noise, lineno, names[1])
        rate = cell(r, i_rate, lineno, names[2])
        if k <= 0:
            raise InputError(f"{path}: line {lineno}: {names[1]} must be > 0 (got {k:g})")
        if not CSV_NOISE_RANGE[0] <= k <= CSV_NOISE_RANGE[1]:
            raise InputError(f"{path}: line {lineno}: {names[1]} = {k:g} is out of range; allowed "
                             f"[{CSV_NOISE_RANGE[0]:g}, {CSV_NOISE_RANGE[1]:g}] (so that K and 1/K are both finite)")
        if rate <= 0:
            raise InputError(f"{path}: line {lineno}: {names[2]} must be > 0 to take its logarithm (got {rate:g})")
        P.append(p)
        N.append(k)
        R.append(rate)
        if i_se is not None:
            se = cell(r, i_se, lineno, names[3], allow_empty=True)
            if math.isfinite(se) and se <= 0:
                raise InputError(f"{path}: line {lineno}: {names[3]} must be > 0 (got {se:g}); "
                                 "leave it empty for none")
            S.append(se)
    P, N, R = np.array(P), np.array(N), np.array(R)
    if np.any(P > 0) and np.any(P < 0):
        i, j = int(np.flatnonzero(P > 0)[0]), int(np.flatnonzero(P < 0)[0])
        raise InputError(f"{path}: column '{names[0]}' has loads of both signs (line {linenos[i]}: {P[i]:g}, "
                         f"line {linenos[j]}: {P[j]:g}); give every load with the sign of the measurement "
                         "(tensile loads all negative or all positive)")
    log_se = None
    if i_se is not None:
        S = np.array(S)
        have = np.isfinite(S)
        if have.any() and not have.all():
            lineno = linenos[int(np.flatnonzero(~have)[0])]
            raise InputError(f"{path}: line {lineno}: column '{names[3]}' is empty while other rows have it; "
                             "give every row an error or none (or pass --unweighted)")
        if have.all():
            with np.errstate(over="ignore"):
                log_se = S / R
            if not np.all(np.isfinite(log_se)):
                lineno = linenos[int(np.flatnonzero(~np.isfinite(log_se))[0])]
                raise InputError(f"{path}: line {lineno}: {names[3]} / {names[2]} overflows; "
                                 "the relative error of a rate must be a finite number")
    inv_K = N if kind == "inv_K" else 1.0 / N
    return RateTable(load=np.abs(P), inv_K=inv_K, log_rate=np.log(R), log_stderr=log_se, source=str(path),
                     kind="csv", load_name="P", load_sign=_sign(P), rate_units="rate units", constants={})
