"""Helpers for the rare-event tests: small configs for one grid row."""
from __future__ import annotations

import math

import numpy as np

from noisecontact.rates.mfpt import contact_log_mfpt
from noisecontact.testing import Verbatim, build_config

def make_config(bkt, loads=(0.5,), model="overdamped", target=0.1, tau_L=0.01, seed=1,
                methods="[ams]", geometry="sphere", lextra="", aextra="", noise="barrier_over_kT"):
    """A one-load config of testing.GEOMETRIES[geometry]: `bkt` the values of sweep.noise's
    `noise` kind; lextra / aextra YAML text added inside the langevin: / ams: braces."""
    return build_config(geometry, name="rare-test", particle={"tau_L": tau_L}, load=[float(v) for v in loads],
                        noise={noise: [float(v) for v in np.atleast_1d(bkt)]}, method=Verbatim(methods),
                        absorb_at=0.5, seed=seed,
                        langevin=Verbatim(f"{{model: {model}, target_rel_error: {target}{lextra}}}"),
                        ams=Verbatim("{" + aextra + "}"))


def exact_log_rate(cfg) -> np.ndarray:
    """ln rate (1/s) of the exact overdamped MFPT for every grid row."""
    rows = cfg.grid()
    setup = cfg.setup
    beta = setup.landscape.energy_scale / setup.kT_eff(rows.K)
    log_T = contact_log_mfpt(setup.landscape, rows.reduced_load, beta, setup.absorb_at)
    return -(log_T + math.log(setup.time_scale))


def contact_K(bkt_c: float, load: float = 0.5, friction_length: float = 1.2e-8) -> float:
    """K (m^2/s^3) giving the contact_overdamped model (eq. A4) a barrier of bkt_c times its
    effective temperature kT_c = m K c_f / (2 a0) at this load (sphere, BASE parameters)."""
    cfg = make_config(5.0, loads=(load,))
    ls = cfg.setup.landscape
    du = float(ls.reduced_barrier(np.array([load]))[0])
    return 2.0 * ls.length_scale * ls.energy_scale * du / (cfg.setup.m * friction_length * bkt_c)
