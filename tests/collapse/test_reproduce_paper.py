"""scripts/reproduce_paper.py: figure functions, table rows, PNGs, the extension hook."""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "reproduce_paper.py"


@pytest.fixture(scope="module")
def rp():
    spec = importlib.util.spec_from_file_location("reproduce_paper", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_fig2_rows_and_pngs(rp, tmp_path, capsys):
    rc = rp.main(["--only", "fig2_sphere", "constants", "--bootstrap", "0", "--out", str(tmp_path), "--json"])
    assert rc == 0
    rows = json.loads(capsys.readouterr().out)
    for r in rows:
        assert set(r) == {"figure", "quantity", "paper", "ours", "procedure", "ranges"}
    by_q = {r["quantity"]: r for r in rows}
    assert by_q["n, kramers (eq. 6)"]["paper"] == "1.45"
    n = float(by_q["n, kramers (eq. 6)"]["ours"].split()[0])
    assert 1.2 < n < 1.6  # a collapse exponent near the paper's, whatever the procedure
    # the barrier alone tends to Garg's 3/2 near Pc: exact to the local-slope error (~1e-3)
    assert float(by_q["n of the barrier as P -> Pc"]["ours"]) == pytest.approx(1.5, abs=2e-3)
    assert by_q["U_b coefficient (6 pi)^(5/3) / 10"]["ours"] == "13.3506"
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert "fig2_sphere_collapse_kramers_shared.png" in pngs and len(pngs) == 4
    for p in tmp_path.glob("*.png"):
        assert p.stat().st_size > 20_000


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
