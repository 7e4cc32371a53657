"""`system: fibrils`: sequential rupture of N fibrils under equal load sharing (eqs. 13-15).

Config: the single-contact keys (`contact` of any geometry, `particle`, `absorb_at`,
`sweep`) describe one fibril; `sweep.load` is the load per fibril while all are attached
(`reduced` = P/Pc of one fibril, so phi runs from P/Pc to 1), and

    fibrils:
      single_rate: kramers | mfpt | paper_eq14   (required; recorded in the results)
      count: N                                    (fibril_bundle; default 100)
      samples: 2000           first batch of bundle realisations per row
      target_rel_error: 0.01  relative stderr of the sampled mean rupture time
      max_samples: 200000
      store_times: true       keep the sampled rupture times (/waiting_times/fibril_bundle/<row>)

Methods (methods/fibrils.py): `fibrils_meanfield` (eq. 15 quadrature) and `fibril_bundle`
(exact event-driven sampling, see rates/fibrils.py).  Both give rate = 1 / T and mean_rupture_time.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping


from ..errors import ConfigError
from ..readers import check_keys, read_bool, read_choice, read_float, read_int
from ..rates.fibrils import SINGLE_RATES, endpoint_exponent
from ..rows import TaskRows
from .contact import CONTACT_KEYS, ContactSetup, parse_contact_system

MAX_COUNT = 10_000_000


#: top-level config keys this system owns
FIBRILS_KEYS = CONTACT_KEYS | {"fibrils"}


@dataclass(frozen=True)
class FibrilOptions:
    single_rate: str
    count: int = 100
    samples: int = 2000
    target_rel_error: float = 0.01
    max_samples: int = 200_000
    store_times: bool = True


@dataclass(frozen=True)
class FibrilSetup:
    """One fibril's contact setup plus the bundle options."""

    contact: ContactSetup
    fibrils: FibrilOptions

    system = "fibrils"

    # the single-contact interface, delegated (rates code takes either)
    @property
    def landscape(self):
        return self.contact.landscape

    @property
    def m(self):
        return self.contact.m

    @property
    def tau_L(self):
        return self.contact.tau_L

    @property
    def absorb_at(self):
        return self.contact.absorb_at

    @property
    def friction(self):
        return self.contact.friction

    @property
    def time_scale(self):
        return self.contact.time_scale

    def kT_eff(self, K):
        return self.contact.kT_eff(K)

    def grid(self) -> TaskRows:
        return self.contact.grid()

    def describe(self) -> dict:
        out = self.contact.describe()
        out.update(single_rate=self.fibrils.single_rate, count=self.fibrils.count,
                   load_per="fibril (all attached)",
                   nu0=self.landscape.W * self.tau_L / self.m)
        return out


def parse_fibrils(raw: Mapping, methods) -> FibrilSetup:
    contact = parse_contact_system(raw, methods)
    f = raw.get("fibrils")
    if f is None:
        raise ConfigError("fibrils", "required section is missing (single_rate, count)")
    check_keys(f, "fibrils", {"single_rate", "count", "samples", "target_rel_error", "max_samples",
                              "store_times"}, required=("single_rate",))
    d = FibrilOptions("kramers")
    opts = FibrilOptions(
        single_rate=read_choice(f["single_rate"], "fibrils.single_rate", SINGLE_RATES),
        count=read_int(f.get("count", d.count), "fibrils.count", low=1, high=MAX_COUNT),
        samples=read_int(f.get("samples", d.samples), "fibrils.samples", low=10, high=10_000_000),
        target_rel_error=read_float(f.get("target_rel_error", d.target_rel_error),
                                    "fibrils.target_rel_error", low=1e-4, high=1, low_open=False),
        max_samples=read_int(f.get("max_samples", d.max_samples), "fibrils.max_samples", low=10,
                             high=100_000_000),
        store_times=read_bool(f.get("store_times", d.store_times), "fibrils.store_times"),
    )
    if opts.max_samples < opts.samples:
        raise ConfigError("fibrils.max_samples", f"{opts.max_samples} is below fibrils.samples = {opts.samples}")
    setup = FibrilSetup(contact, opts)
    if "fibrils_meanfield" in methods:
        alpha = endpoint_exponent(setup, opts.single_rate)
        if alpha >= 0.95:
            raise ConfigError("fibrils.single_rate",
                              f"'{opts.single_rate}' vanishes like (1 - P/Pc)^{alpha:.2f} at Pc for the "
                              f"{contact.landscape.geometry} geometry, so eq. 15 diverges at phi = P/Pc; "
                              "use mfpt or paper_eq14 with fibrils_meanfield")
    return setup
