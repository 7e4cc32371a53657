"""scripts/reproduce_paper.py: figure functions, table rows, PNGs, the extension hook."""
from __future__ import annotations

import importlib.util
import json
import math
import re
from pathlib import Path

import matplotlib
import matplotlib.image
import numpy as np
import pytest
from scipy import optimize, stats

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "reproduce_paper.py"


@pytest.fixture(scope="module")
def rp():
    spec = importlib.util.spec_from_file_location("reproduce_paper", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _reference_barrier_fit(table, Pc):
    """The row's procedure redone independently: ln nu = L - B (1 - P/Pc)^n / K on the same
    points, unweighted, fitted by scipy's Levenberg-Marquardt (curve_fit) from a plain start,
    not by noisecontact.collapse (its staged start, bounded coordinates, trust-region solver).
    Returns n, its standard error (s^2 (J^T J)^-1, as curve_fit scales it) and N - 3."""
    def law(X, L, B, n):
        P, inv_K = X
        return L - B * (1.0 - P / Pc) ** n * inv_K

    p, cov = optimize.curve_fit(law, (table.load, table.inv_K), table.log_rate, p0=(10.0, 1.0, 1.5),
                                method="lm", xtol=1e-14, ftol=1e-14, maxfev=20000)
    return p[2], float(np.sqrt(cov[2, 2])), len(table) - 3


def _check_png(path, size_in, n_panels, n_loads):
    """The PNG has the figure's pixel size (dpi 120), ink in each of its n_panels columns, and
    the one-colour-per-load markers (viridis at linspace(0, 0.9, n_loads), as plotting draws them)."""
    img = matplotlib.image.imread(path)[..., :3]
    assert img.shape[:2] == (round(size_in[1] * 120), round(size_in[0] * 120)), path.name
    ink = np.any(img < 0.9, axis=2)
    for strip in np.array_split(ink, n_panels, axis=1):
        assert strip.mean() > 0.005, f"{path.name}: an empty panel"
    cmap = matplotlib.colormaps["viridis"]
    for c in np.linspace(0.0, 0.9, n_loads):
        d = np.abs(img - np.asarray(cmap(c)[:3])).max(axis=2)
        assert np.count_nonzero(d < 0.02) > 20, f"{path.name}: no markers of load colour {c:.2f}"


@pytest.mark.slow  # end-to-end: sweeps, five fits with profiles, four figures
def test_fig2_rows_and_pngs(rp, tmp_path, capsys, fig2_results):
    rc = rp.main(["--only", "fig2_sphere", "constants", "--bootstrap", "0", "--out", str(tmp_path), "--json"])
    assert rc == 0
    rows = json.loads(capsys.readouterr().out)
    for r in rows:
        assert set(r) == {"figure", "quantity", "paper", "ours", "procedure", "ranges"}
    by_q = {r["quantity"]: r for r in rows}
    assert by_q["n, kramers (eq. 6)"]["paper"] == "1.45"
    # ours = "n +- se [lo, hi]" (Wald with --bootstrap 0), printed as .4f +- .2g [.4f, .4f]
    m = re.fullmatch(r"(\S+) \+- (\S+) \[(\S+), (\S+)\]", by_q["n, kramers (eq. 6)"]["ours"])
    n, se, lo, hi = map(float, m.groups())
    from noisecontact.collapse import load_table

    path, cfg = fig2_results  # the same config, so the same rates (runs are deterministic)
    table = load_table(path, method="kramers")
    n_ref, se_ref, dof = _reference_barrier_fit(table, abs(cfg.setup.landscape.critical_load))
    # both optimisers converge to ~1e-9; the row rounds n to 4 decimals (5e-5)
    assert abs(n - n_ref) < 6e-5, (n, n_ref)
    # the stderr is printed with 2 significant digits (<= 2% rounding for 0.001 <= se < 0.01)
    assert se == pytest.approx(se_ref, rel=0.02)
    q = stats.t.ppf(0.975, dof)
    assert lo == pytest.approx(n_ref - q * se_ref, abs=6e-5) and hi == pytest.approx(n_ref + q * se_ref, abs=6e-5)
    # the barrier alone tends to Garg's 3/2 near Pc: exact to the local-slope error (~1e-3)
    assert float(by_q["n of the barrier as P -> Pc"]["ours"]) == pytest.approx(1.5, abs=2e-3)
    assert by_q["U_b coefficient (6 pi)^(5/3) / 10"]["ours"] == "13.3506"
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert "fig2_sphere_collapse_kramers_shared.png" in pngs and len(pngs) == 4
    n_loads = np.unique(table.load).size
    for name in ("collapse_kramers_shared", "collapse_kramers_perload", "collapse_mfpt_shared"):
        # collapse | Arrhenius | profiles (Pc held fixed: n's sensitivity to it), 5 x 5.6 in each
        _check_png(tmp_path / f"fig2_sphere_{name}.png", (15.0, 5.6), 3, n_loads)
    # kramers | mfpt side by side, ln ratios below: 4.6 x 4.2 in per panel
    _check_png(tmp_path / "fig2_sphere_arrhenius_methods.png", (9.2, 8.4), 2, n_loads)


def test_fig2_underdamped_reduced_grid(rp, tmp_path, capsys):
    """Fig. 2 with the right damping on the reduced grid (2 loads x 3 noise values, solver
    resolution 0.3; the full grid is configs/paper_fig2_underdamped.yaml): the rows, the
    CSV table (eq. 2 there is `method: kramers`'s own number; the ratio is exact - eq. 2 in
    ln), and the rates/ratio figure."""
    import csv

    from noisecontact.config import load_config
    from noisecontact.methods import get_method

    rc = rp.main(["--only", "fig2_underdamped", "--fig2-grid", "reduced", "--bootstrap", "0", "--out",
                  str(tmp_path), "--json"])
    assert rc == 0
    rows = json.loads(capsys.readouterr().out)
    by_q = {r["quantity"]: r for r in rows}
    for q in ("n, exact (mfpt_underdamped), shared nu0", "n, eq. 2 (kramers), shared nu0"):
        m = re.fullmatch(r"(\S+) \+- (\S+) \[(\S+), (\S+)\]", by_q[q]["ours"])
        n, se, lo, hi = map(float, m.groups())
        assert 1.0 < n < 2.0 and lo < n < hi, (q, by_q[q]["ours"])
    with open(tmp_path / "fig2_underdamped_rates.csv") as f:
        t = {k: np.array([float(r[k]) for r in rows_]) for rows_ in [list(csv.DictReader(f))] for k in rows_[0]}
    assert t["P"].size == 6 and np.unique(t["reduced_load"]).size == 2
    cfg = load_config(SCRIPT.parents[1] / "configs" / "paper_fig2_underdamped.yaml")
    grid = cfg.grid()
    k = get_method("kramers").run(cfg, grid).columns
    for j in range(t["P"].size):  # eq. 2 is the kramers method's number at the same row (CSV: 10 digits)
        i = int(np.flatnonzero(np.isclose(k["P"], t["P"][j], rtol=1e-9) & np.isclose(1 / k["K"], t["inv_K"][j]))[0])
        assert t["log_rate_eq2"][j] == pytest.approx(k["log_rate"][i], rel=1e-9, abs=1e-9)
    np.testing.assert_allclose(t["log_ratio_exact_eq2"], t["log_rate_exact"] - t["log_rate_eq2"], atol=1e-8)
    # the paper's friction is omega_b tau_L ~ 100: eq. 2 overestimates by orders of magnitude
    # (ratio ~1e-3 here; the coarse solve's own error, <= a factor ~4 at this resolution, cannot
    # bring it near 1)
    assert np.all(t["damping_ratio"] > 50) and np.all(t["log_ratio_exact_eq2"] < math.log(0.05))
    assert "exact / eq. 2" in " ".join(by_q)
    _check_png(tmp_path / "fig2_underdamped_rates_ratio.png", (10.0, 4.6), 2, 2)


def test_extension_hook(rp, tmp_path):
    mod = tmp_path / "reproduce_systems.py"
    mod.write_text("def fig_a1(ctx):\n    return [ctx.row('fig. A1', 'n', '1.38', ours='1.40', procedure='p', ranges='r')]\n"
                   "FIGURES = [fig_a1]\n")
    figs = rp._extra_figures(mod)
    assert [f.__name__ for f in figs] == ["fig_a1"]
    ctx = rp.Context(tmp_path, tmp_path, 0)
    assert figs[0](ctx)[0]["paper"] == "1.38"
    assert rp._extra_figures(tmp_path / "absent.py") == []


def test_unknown_figure_is_an_error(rp, tmp_path, capsys):
    assert rp.main(["--only", "fig99", "--out", str(tmp_path)]) == 2
    assert "unknown" in capsys.readouterr().err
