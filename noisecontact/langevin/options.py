"""The `langevin:` config section (parsed strictly; every error names its key).

    langevin:
      model: overdamped          # overdamped | underdamped | contact | contact_overdamped
      scheme: heun               # heun | euler (overdamped models; underdamped uses BAOAB)
      dt: auto                   # auto, or a step in seconds
      max_bias: 0.005            # time-discretisation bias bound used by dt: auto
      target_rel_error: 0.02     # stop when the rate's relative standard error reaches it
      max_trajectories: 1000000  # per grid row
      max_wall_s: null           # per grid row (a wall-clock stop is not reproducible)
      max_steps: 2.0e10          # trajectory-steps per grid row
      t_max: auto                # censoring time in seconds, or auto (50 x predicted MFPT)
      batch_trajectories: 4096   # trajectories per batch (one RNG stream each)
      lanes: 256                 # walkers updated together (vector width x unroll)
      crossing_correction: true  # Brownian-bridge kill (overdamped models)
      ci_level: 0.95
      store_waiting_times: true
      friction_length: 1.2e-8    # contact models: m E*/(4 pi sigma0^2 T) in s m (paper: 12 ns m)
      interpretation: stratonovich   # contact_overdamped: stratonovich | ito
                                 # (docs/physics.md, "Stratonovich, not Ito")
      rare_events: none          # none | ams: estimate the rate by adaptive multilevel
                                 # splitting (options in the `ams:` section; same as method: ams)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ConfigError
from ..readers import check_keys, join, read_bool, read_choice, read_float, read_int
from .models import MODELS, Calculus

SCHEMES = ("heun", "euler")
#: a step beyond 1000 s overflows the step arithmetic (dt = 1e300 did); the auto step is far below
MAX_DT = 1e3
#: the contact models' friction length (paper: 1.2e-8 s m): above ~1e300 the contact MFPT overflows,
#: below 1e-15 its log-rate is beyond -1e8; the ends are run by tests/sweep/test_bad_inputs.py
FRICTION_LENGTH_RANGE = (1e-15, 1.0)


@dataclass(frozen=True)
class LangevinOptions:
    model: str = "overdamped"
    scheme: str = "heun"
    dt: float | None = None  # seconds; None = auto
    max_bias: float = 0.005
    target_rel_error: float = 0.02
    max_trajectories: int = 1_000_000
    max_wall_s: float = math.inf
    max_steps: float = 2.0e10
    t_max: float | None = None  # seconds; None = auto
    batch_trajectories: int = 4096
    lanes: int = 256
    crossing_correction: bool = True
    ci_level: float = 0.95
    store_waiting_times: bool = True
    friction_length: float = 1.2e-8
    interpretation: str = "stratonovich"
    rare_events: str = "none"

    def describe(self) -> dict:
        return {k: (("auto" if v is None else v) if not isinstance(v, float) or math.isfinite(v) else "inf")
                for k, v in self.__dict__.items()}


_KEYS = set(LangevinOptions.__dataclass_fields__)


def _auto_or_float(raw, path, **bounds):
    if raw is None or raw == "auto":
        return None
    return read_float(raw, path, **bounds)


def parse_langevin(raw, path: str = "langevin") -> LangevinOptions:
    if raw is None:
        return LangevinOptions()
    check_keys(raw, path, _KEYS)
    d = LangevinOptions()
    kw = {}
    if "model" in raw:
        kw["model"] = read_choice(raw["model"], join(path, "model"), tuple(MODELS))
    if "scheme" in raw:
        kw["scheme"] = read_choice(raw["scheme"], join(path, "scheme"), SCHEMES)
    if "dt" in raw:
        kw["dt"] = _auto_or_float(raw["dt"], join(path, "dt"), low=0, high=MAX_DT, high_open=False,
                                  unit="s (or 'auto')")
    if "max_bias" in raw:
        kw["max_bias"] = read_float(raw["max_bias"], join(path, "max_bias"), low=1e-4, high=0.1,
                                    low_open=False, high_open=False)
    if "target_rel_error" in raw:
        kw["target_rel_error"] = read_float(raw["target_rel_error"], join(path, "target_rel_error"),
                                            low=1e-4, high=1, low_open=False)
    if "max_trajectories" in raw:
        kw["max_trajectories"] = read_int(raw["max_trajectories"], join(path, "max_trajectories"),
                                          low=1, high=10**10)
    if "max_wall_s" in raw and raw["max_wall_s"] is not None:
        kw["max_wall_s"] = read_float(raw["max_wall_s"], join(path, "max_wall_s"), low=0, unit="s")
    if "max_steps" in raw:
        kw["max_steps"] = read_float(raw["max_steps"], join(path, "max_steps"), low=1e3, high=1e15,
                                     low_open=False, high_open=False)
    if "t_max" in raw:
        kw["t_max"] = _auto_or_float(raw["t_max"], join(path, "t_max"), low=0, unit="s (or 'auto')")
    if "batch_trajectories" in raw:
        kw["batch_trajectories"] = read_int(raw["batch_trajectories"], join(path, "batch_trajectories"),
                                            low=1, high=10**7)
    if "lanes" in raw:
        lanes = read_int(raw["lanes"], join(path, "lanes"), low=8, high=4096)
        if lanes & (lanes - 1):
            raise ConfigError(join(path, "lanes"), f"{lanes} is not a power of two in [8, 4096]")
        kw["lanes"] = lanes
    for key in ("crossing_correction", "store_waiting_times"):
        if key in raw:
            kw[key] = read_bool(raw[key], join(path, key))
    if "ci_level" in raw:
        kw["ci_level"] = read_float(raw["ci_level"], join(path, "ci_level"), low=0.5, high=1)
    if "friction_length" in raw:
        kw["friction_length"] = read_float(raw["friction_length"], join(path, "friction_length"),
                                           low=FRICTION_LENGTH_RANGE[0], high=FRICTION_LENGTH_RANGE[1],
                                           low_open=False, high_open=False, unit="s m")
    if "interpretation" in raw:
        kw["interpretation"] = read_choice(raw["interpretation"], join(path, "interpretation"),
                                           tuple(c.value for c in Calculus))
    if "rare_events" in raw:
        kw["rare_events"] = read_choice(raw["rare_events"], join(path, "rare_events"), ("none", "ams"))
    opts = LangevinOptions(**{**d.__dict__, **kw})
    if Calculus(opts.interpretation) not in MODELS[opts.model].calculi:
        takes = [m.name for m in MODELS.values() if Calculus(opts.interpretation) in m.calculi]
        raise ConfigError(join(path, "interpretation"),
                          f"{opts.interpretation!r} applies only to model {' or '.join(takes)} "
                          "(the other models have additive noise)")
    return opts
