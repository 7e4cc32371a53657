"""fit-events on lifetimes simulated by our own engine (overdamped Langevin on the paper's JKR
sphere) recovers the collapse exponent the exact MFPT rates imply."""
from __future__ import annotations

from noisecontact.collapse import ModelSpec, fit, load_table
from noisecontact.events.csvfile import read_events
from noisecontact.events.estimate import fit_events


def test_langevin_events_recover_the_mfpt_exponent(engine_results):
    data = read_events(engine_results)
    assert data.kind == "clamp" and data.method == "langevin" and data.n_noise == 6
    Pc = data.Pc_known
    ev = fit_events(data, "collapse", None, {"Pc": Pc}).to_dict()["parameters"]
    table = load_table(engine_results, method="mfpt")
    exact = fit(table, ModelSpec("shifted", "shared", False, {"Pc": Pc}), bootstrap=0)
    n_exact = exact.values["n"]
    # measured: events n = 1.440 [1.389, 1.491]; exact (mfpt, shifted collapse) n = 1.444
    assert ev["n"]["ci_low"] <= n_exact <= ev["n"]["ci_high"], (ev["n"], n_exact)
    assert ev["n"]["ci_high"] - ev["n"]["ci_low"] < 0.2  # an interval that says something
    assert abs(ev["B"]["value"] / exact.values["B"] - 1) < 0.05


def exact_pseudo_true(path, model: str, n_per_row: int = 5000, seed: int = 1):
    """The value of n the exact distributions imply: the fit of `model` to n_per_row rupture
    loads a row drawn from ramp_exact's stored densities (the continuous part, by its trapezoid
    CDF) and its atom at Pc, same conditions as the pulls.  Returns (n, its standard error)."""
    import h5py
    import numpy as np

    from noisecontact.events.data import EventData

    rng = np.random.default_rng(seed)
    with h5py.File(path, "r") as h5:
        t = h5["results/ramp_exact"]
        Pc = abs(float(h5["results"].attrs["Pc"]))
        F, at, r, K = [], [], [], []
        for row in range(t["loading_rate"].shape[0]):
            d = h5[f"rupture_load_density/ramp_exact/{row}"][...]
            x, dens = np.abs(d["rupture_load"]), d["density"]
            o = np.argsort(x)
            x, dens = x[o], dens[o]
            cdf = np.concatenate([[0.0], np.cumsum(0.5 * (dens[1:] + dens[:-1]) * np.diff(x))])
            a = rng.random(n_per_row) < t["p_reach_Pc"][row]
            F.append(np.where(a, Pc, np.interp(rng.random(n_per_row) * cdf[-1], cdf, x)))
            at.append(a)
            r.append(np.full(n_per_row, t["loading_rate"][row]))
            K.append(np.full(n_per_row, t["K"][row]))
    K = np.concatenate(K)
    ev = EventData("ramp", np.concatenate(F), K.min() / K, rate=np.concatenate(r), start=np.zeros(K.size),
                   at_Pc=np.concatenate(at), noise=K, noise_kind="K", noise_ref=K.min(), source="exact")
    fr = fit_events(ev, model, None, {"Pc": Pc}, profile=False)
    return fr.values["n"], fr.stderr["n"]


def test_langevin_ramp_events_recover_the_exponent_ramp_exact_implies(ramp_engine_results):
    """Our own ramp pulls (overdamped Langevin, the load moving every step) fitted by fit-events:
    the DHS n's 95% profile interval contains the n that ramp_exact's exact distributions imply
    (their fit to 20000 draws: its own error ~0.007, an eighth of the interval's half-width)."""
    data = read_events(ramp_engine_results, method="langevin")
    assert data.kind == "ramp" and len(data) == 1200 and data.n_noise == 2
    Pc = data.Pc_known
    ev = fit_events(data, "dhs", None, {"Pc": Pc}).to_dict()["parameters"]["n"]
    n_true, se_true = exact_pseudo_true(ramp_engine_results, "dhs")
    # measured: pulls n = 1.272 [1.221, 1.325]; exact distributions n = 1.286 +- 0.007 (1.287 +- 0.003 at 80000)
    assert ev["ci_low"] <= n_true <= ev["ci_high"], (ev, n_true, se_true)
    assert se_true < 0.2 * (ev["ci_high"] - ev["ci_low"])
    assert ev["ci_high"] - ev["ci_low"] < 0.3  # an interval that says something
