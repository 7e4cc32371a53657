"""The text report of `fit-events` (a table like `collapse`'s) and the nu comparison."""
from __future__ import annotations


def _number_cell(v, w=12):
    if v is None:
        return f"{'-':>{w}}"
    return f"{v:>{w}.6g}"


def _nu_name(nu):
    for label, v in (("1/2", 0.5), ("2/3", 2.0 / 3.0), ("1", 1.0)):
        if abs(nu - v) < 1e-12:
            return label
    return f"{nu:.4g}"


def format_event_fit(d: dict, nu_rows=None) -> str:
    data = d["data"]
    lines = [f"fit-events  {d['model']}: {d['equation']}"]
    src = data["source"] + (f", method {data['method']}" if data["method"] else "")
    lo, hi = data["load_range_N"]
    what = "lifetimes at clamped loads" if data["kind"] == "clamp" else "rupture loads of ramps"
    cens = "censored" if data["kind"] == "clamp" else "reached Pc"
    line = (f"data        {src}: {data['n_events']} {what} ({data['n_censored']} {cens}), "
            f"{data['n_conditions']} conditions, loads {lo:.4g} .. {hi:.4g} N")
    if data["kind"] == "ramp":
        r = data["loading_rate_range_N_per_s"]
        line += f", loading rates {r[0]:.4g} .. {r[1]:.4g} N/s"
    lines.append(line)
    if data["n_noise"] > 1:
        unit = "m^2/s^3" if data["noise_kind"] == "K" else "J"
        lines.append(f"noise       {data['n_noise']} strengths; reference (dG/kT, ln k0) at the smallest, "
                     f"{data['noise_kind']} = {data['noise_ref']:.6g} {unit}")
    b = d["bootstrap"]
    how = "profile likelihood" + (f"; bootstrap {b['n']} resamples (seed {b['seed']}, {b['failed']} failed)"
                                  if b["n"] else "")
    lines.append(f"intervals   95%: {how}")
    lines.append("")
    lines.append(f"{'parameter':<20}{'value':>14}{'stderr':>12}{'95% low':>13}{'95% high':>13}  {'from':<10}unit")
    for name, p in d["parameters"].items():
        tag = " (fixed)" if p["fixed"] else ""
        lines.append(f"{name + tag:<20}{_number_cell(p['value'], 14)}{_number_cell(p['stderr'])}{_number_cell(p['ci_low'], 13)}"
                     f"{_number_cell(p['ci_high'], 13)}  {p['interval']:<10}{p['unit']}")
    lines.append("")
    lines.append(f"quality     ln L = {d['log_likelihood']:.8g}, k = {d['n_parameters']}, "
                 f"AIC = {d['aic']:.8g}, BIC = {d['bic']:.8g}, {d['n_events']} events")
    if nu_rows:
        lines.append("")
        lines.append(format_nu_table(nu_rows))
    for note in data["notes"] + d["notes"]:
        lines.append(f"note        {note}")
    for w in d["warnings"]:
        lines.append(f"warning     {w}")
    return "\n".join(lines)


def format_nu_table(rows) -> str:
    out = [f"{'nu':<12}{'k':>3}{'ln L':>16}{'AIC':>16}{'dAIC':>10}{'weight':>9}"]
    for r in rows:
        if r["error"] is not None:
            label = "free" if r["nu"] is None else _nu_name(r["nu"])
            out.append(f"{label:<12}  not fitted: {r['error']}")
            continue
        label = f"free {r['nu']:.4g}" if r["nu_free"] else _nu_name(r["nu"])
        out.append(f"{label:<12}{r['n_parameters']:>3}{r['log_likelihood']:>16.8g}{r['aic']:>16.8g}"
                   f"{r['delta_aic']:>10.3g}{r['akaike_weight']:>9.3f}")
    ok = [r for r in rows if r["error"] is None]
    if ok:
        best = ok[0]
        label = f"free ({best['nu']:.4g})" if best["nu_free"] else _nu_name(best["nu"])
        close = [r for r in ok[1:] if r["delta_aic"] < 2]
        tail = (" (within dAIC < 2: " + ", ".join(
            f"free {r['nu']:.3g}" if r["nu_free"] else _nu_name(r["nu"]) for r in close) + ")") if close else ""
        out.append(f"the data prefer nu = {label} by AIC{tail}")
    return "\n".join(out)


def nu_rows_to_json(rows) -> dict:
    ok = [r for r in rows if r["error"] is None]
    return {"rows": [{k: r.get(k) for k in ("nu", "nu_free", "n_parameters", "log_likelihood", "aic", "delta_aic",
                                            "akaike_weight", "error")} for r in rows],
            "preferred_nu": ok[0]["nu"] if ok else None,
            "preferred_nu_free": ok[0]["nu_free"] if ok else None}
