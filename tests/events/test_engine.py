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
