"""Per-event data for likelihood fits: clamp lifetimes or ramp rupture loads.

`EventData` holds one row per event, loads as magnitudes (N; `load_sign` restores the
sign of the measurement, tensile loads are negative), and per event the inverse noise
w = K_ref / K = kT_ref / kT_eff (eq. 7: kT_eff = m K tau_L / 2), so that one noise strength
gives w = 1.  Clamp events: `load`, `t` (s), `censored`.  Ramp events: `rate` (N/s, the
magnitude of dP/dt), `start` (the load the ramp started from), `load` (the rupture load)
and `at_Pc` (the walker survived to Pc: the mechanical instability, an atom of the
rupture-load distribution); optional `censored` (the pull was stopped intact at `load`, by
t_max or max_wall_s: a lower bound of its rupture load; None = no pull censored).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class EventData:
    kind: str  # "clamp" | "ramp"
    load: np.ndarray  # |P| at the clamp, or the rupture load |P| of a ramp (N)
    w: np.ndarray  # kT_ref / kT_eff per event (1)
    t: np.ndarray | None = None  # clamp: lifetime (s)
    censored: np.ndarray | None = None  # clamp: lifetime is a lower bound; ramp: stopped intact at load
    rate: np.ndarray | None = None  # ramp: loading rate |dP/dt| (N/s)
    start: np.ndarray | None = None  # ramp: start load |P0| (N)
    at_Pc: np.ndarray | None = None  # ramp: survived to Pc
    noise: np.ndarray | None = None  # K (m^2/s^3) or kT (J) per event, None for one unnamed noise
    noise_kind: str | None = None  # "K" | "kT" | None
    noise_ref: float | None = None  # the reference K or kT (w = 1)
    kT_ref: float | None = None  # kT_eff at the reference noise (J), when known
    source: str = ""
    input_kind: str = "csv"  # "hdf5" | "csv"
    method: str | None = None
    load_sign: float = -1.0
    Pc_known: float | None = None  # |Pc| of the geometry (HDF5)
    constants: dict = field(default_factory=dict)
    notes: tuple = ()

    def __post_init__(self):
        if self.kind not in ("clamp", "ramp"):
            raise ValueError(self.kind)

    def __len__(self) -> int:
        return int(self.load.size)

    @property
    def n_events(self) -> int:
        return len(self)

    @property
    def ruptured(self) -> np.ndarray:
        """True for the events that are observed ruptures (not censored, not at Pc)."""
        if self.kind == "clamp":
            return ~self.censored
        return ~self.at_Pc if self.censored is None else ~(self.at_Pc | self.censored)

    @property
    def n_censored(self) -> int:
        """Clamp: censored lifetimes; ramp: walkers that reached Pc (the atom) or were stopped intact."""
        return int(np.count_nonzero(~self.ruptured))

    @property
    def n_noise(self) -> int:
        return int(np.unique(np.round(self.w, 12)).size)

    @property
    def max_load(self) -> float:
        return float(np.max(self.load[self.ruptured])) if np.any(self.ruptured) else float(np.max(self.load))

    def conditions(self) -> tuple[np.ndarray, np.ndarray]:
        """(one row per experimental condition, condition index of every event).  A condition is
        a (load, w) pair for clamps and a (rate, start, w) triple for ramps."""
        if self.kind == "clamp":
            key = np.column_stack([self.load, self.w])
        else:
            key = np.column_stack([self.rate, self.start, self.w])
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        return uniq, inv.reshape(-1)

    def subset(self, keep) -> "EventData":
        keep = np.asarray(keep)
        take = (lambda a: None if a is None else np.asarray(a)[keep])
        return replace(self, load=self.load[keep], w=self.w[keep], t=take(self.t), censored=take(self.censored),
                       rate=take(self.rate), start=take(self.start), at_Pc=take(self.at_Pc), noise=take(self.noise))

    def describe(self) -> dict:
        uniq, _ = self.conditions()
        out = {"source": self.source, "input": self.input_kind, "method": self.method, "kind": self.kind,
               "n_events": self.n_events, "n_censored": self.n_censored, "n_conditions": int(uniq.shape[0]),
               "n_noise": self.n_noise,
               "load_range_N": [float(self.load.min() * self.load_sign), float(self.load.max() * self.load_sign)],
               "noise_kind": self.noise_kind, "noise_ref": self.noise_ref, "kT_ref_J": self.kT_ref,
               "notes": list(self.notes)}
        if self.kind == "ramp":
            out["loading_rate_range_N_per_s"] = [float(self.rate.min()), float(self.rate.max())]
        if self.noise is not None:
            out["noise_values"] = sorted(float(v) for v in np.unique(self.noise))
        return out


#: what `--select` may restrict: the conditions of an experiment, never the outcome (selecting
#: on rupture loads or lifetimes would truncate the data the likelihood describes)
SELECTABLE = {"load": "clamp", "loading_rate": "ramp", "start_load": "ramp", "noise": None}


def select_conditions(data: EventData, items) -> EventData:
    """The events whose conditions lie in every range of `items` ("NAME=LO:HI", LO or HI may be
    empty; magnitudes in SI: load and start_load in N, loading_rate in N/s, noise in the
    data's own K (m^2/s^3) or kT (J)); bad input: one line naming the item (InputError)."""
    keep = np.ones(len(data), dtype=bool)
    said = []
    for item in items:
        name, eq, rng = str(item).partition("=")
        name = name.strip()
        if not eq or name not in SELECTABLE:
            raise InputError(f"--select {item}: expected NAME=LO:HI with NAME one of {', '.join(SELECTABLE)}")
        kind = SELECTABLE[name]
        if kind is not None and kind != data.kind:
            raise InputError(f"--select {item}: {name} is a condition of {kind} events; these are {data.kind} events")
        lo_t, colon, hi_t = rng.partition(":")
        try:
            lo = float(lo_t) if lo_t.strip() else -np.inf
            hi = float(hi_t) if hi_t.strip() else np.inf
        except ValueError:
            lo = hi = np.nan
        if not colon or np.isnan(lo) or np.isnan(hi) or not lo <= hi:
            raise InputError(f"--select {item}: the range must read LO:HI (numbers, LO <= HI; either may be empty)")
        if name == "noise":
            if data.noise is None:
                raise InputError(f"--select {item}: the events carry no noise values (one unnamed noise strength)")
            v = data.noise
        else:
            v = {"load": data.load, "loading_rate": data.rate, "start_load": data.start}[name]
        keep &= (np.abs(v) >= abs(lo) if lo > -np.inf else True) & (np.abs(v) <= abs(hi) if hi < np.inf else True)
        said.append(f"{name} in [{lo_t.strip() or '-inf'}, {hi_t.strip() or 'inf'}]")
    if not items:
        return data
    if not keep.any():
        raise InputError(f"{data.source}: --select {' '.join(map(str, items))} leaves no events")
    out = data.subset(keep)
    note = f"selected {int(keep.sum())} of {keep.size} events: {', '.join(said)}"
    return replace(out, notes=tuple(out.notes) + (note,))


def noise_weights(noise, kind):
    """(w = noise_ref / noise per event, noise_ref): the reference is the smallest noise
    strength (the highest barrier), so delta_G_over_kT is the largest barrier of the data."""
    noise = np.asarray(noise, dtype=float)
    ref = float(np.min(noise))
    return ref / noise, ref


def check_events(data: EventData) -> EventData:
    """Refuse data a fit cannot use (one line, InputError)."""
    if data.n_events == 0:
        raise InputError(f"{data.source}: no events")
    if not np.any(data.ruptured):
        what = "censored" if data.kind == "clamp" else "at Pc (no rupture below it)"
        raise InputError(f"{data.source}: all {data.n_events} events are {what}; a rate law needs observed ruptures")
    return data
