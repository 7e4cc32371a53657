"""The `ams:` config section (all optional; parsed strictly, every error names its key)."""
from __future__ import annotations

from dataclasses import dataclass

from ...errors import ConfigError
from ...readers import check_keys, join, read_choice, read_float, read_int


@dataclass(frozen=True)
class AMSOptions:
    """`ams:` config section (all optional).

    particles: N, particles per AMS replica; kill: k, particles killed per level (at
    least; ties kill more); flux_cycles: Sigma entries sampled per replica by the flux
    run; min_replicas / max_replicas: replica count bounds (the pilot of min_replicas
    sets the degrees of freedom of the jackknife error: docs/rare-events.md, "Error bar"); region_kT / interface_kT:
    A and Sigma as energies above the well in kT_eff (clipped to at most 0.25 / 0.5 of
    the well-to-barrier distance); target_rel_error and max_steps default to the
    `langevin:` values; score: auto (energy for underdamped, projected for contact,
    position otherwise) | position | energy (underdamped and contact only) | projected
    (contact only: the position x + p / x where friction alone would stop the walker).
    """

    particles: int = 200
    kill: int = 1
    flux_cycles: int = 400
    min_replicas: int = 20
    max_replicas: int = 2000
    region_kT: float = 1.0
    interface_kT: float = 2.0
    target_rel_error: float | None = None
    max_steps: float | None = None
    score: str = "auto"

    def describe(self) -> dict:
        return {k: ("langevin" if v is None else v) for k, v in self.__dict__.items()}


def parse_ams(raw, path: str = "ams") -> AMSOptions:
    if raw is None:
        return AMSOptions()
    check_keys(raw, path, set(AMSOptions.__dataclass_fields__))
    kw = {}
    ints = dict(particles=(2, 10**6), kill=(1, 10**6), flux_cycles=(1, 10**8),
                min_replicas=(2, 10**6), max_replicas=(2, 10**7))
    for key, (lo, hi) in ints.items():
        if key in raw:
            kw[key] = read_int(raw[key], join(path, key), low=lo, high=hi)
    for key in ("region_kT", "interface_kT"):
        if key in raw:
            kw[key] = read_float(raw[key], join(path, key), low=0, high=50, unit="kT_eff")
    if raw.get("target_rel_error") is not None:
        kw["target_rel_error"] = read_float(raw["target_rel_error"], join(path, "target_rel_error"),
                                            low=1e-3, high=1, low_open=False)
    if raw.get("max_steps") is not None:
        kw["max_steps"] = read_float(raw["max_steps"], join(path, "max_steps"), low=1e3, high=1e15,
                                     low_open=False, high_open=False)
    if "score" in raw:
        kw["score"] = read_choice(raw["score"], join(path, "score"), ("auto", "position", "energy", "projected"))
    o = AMSOptions(**kw)
    if o.kill >= o.particles:
        raise ConfigError(join(path, "kill"), f"{o.kill} must be smaller than ams.particles = {o.particles}")
    if o.interface_kT <= o.region_kT:
        raise ConfigError(join(path, "interface_kT"),
                          f"{o.interface_kT} must exceed ams.region_kT = {o.region_kT}")
    if o.max_replicas < o.min_replicas:
        raise ConfigError(join(path, "max_replicas"),
                          f"{o.max_replicas} must be >= ams.min_replicas = {o.min_replicas}")
    return o
