"""`protocol: ramp` methods (docs/ramps.md): `ramp_exact`, the adiabatic rupture-load
distribution on a constant-load rate method (`rates.ramp`), and the columns `langevin`
writes under a ramp (`langevin.ramp`)."""
from __future__ import annotations

import math

import numpy as np

from ..rows import TaskRows
from .base import Method, MethodResult

#: the columns of every ramp method (units); signed loads are like P (negative, tensile)
RAMP_COLUMNS = {
    "loading_rate": "N/s",
    "reduced_loading_rate": "1",
    "K": "m^2/s^3",
    "kT_eff": "J",
    "start_load": "N",
    "barrier_over_kT_start": "1",
    "ramp_time": "s",
    "mean_rupture_load": "N",
    "std_rupture_load": "N",
    "mode_rupture_load": "N",
    "p_reach_Pc": "1",
}
RAMP_EXACT_COLUMNS = dict(RAMP_COLUMNS, log_p_reach_Pc="1", n_rate_evaluations="1")
#: the ragged group of ramp_exact's densities: /rupture_load_density/ramp_exact/<row>
DENSITY_GROUP = "rupture_load_density"


def ramp_common_columns(setup, rows) -> dict:
    """The grid-derived ramp columns (SI) of these rows."""
    ls = setup.landscape
    s0 = np.asarray(rows.reduced_load, dtype=float)
    kT = setup.kT_eff(rows.K)
    r = np.asarray(rows.loading_rate, dtype=float)
    v = r / abs(ls.critical_load)
    return {
        "loading_rate": r,
        "reduced_loading_rate": setup.reduced_rate(r),
        "K": np.asarray(rows.K, dtype=float),
        "kT_eff": kT,
        "start_load": np.asarray(rows.load, dtype=float),
        "barrier_over_kT_start": ls.energy_scale * ls.reduced_barrier(s0) / kT,
        "ramp_time": (1.0 - s0) / v,
    }


def rate_method(name: str) -> Method:
    """The clamp `Method` named by ramp.rate_method (systems.ramp.RAMP_RATE_METHODS)."""
    if name == "mfpt":
        from .mfpt import MFPT
        return MFPT
    if name == "mfpt_contact":
        from .mfpt_contact import MFPT_CONTACT
        return MFPT_CONTACT
    if name == "mfpt_underdamped":
        from .underdamped import MFPT_UNDERDAMPED
        return MFPT_UNDERDAMPED
    if name == "kramers":
        from .kramers import KRAMERS
        return KRAMERS
    raise KeyError(name)


def rate_log_function(config, rows, method_name: str):
    """ln k(s) (1/s) at an (n, m) array of reduced loads, row i at rows' noise K[i], from the
    clamp method `method_name` (its own `run`, so every rate is exactly that method's)."""
    method = rate_method(method_name)
    Pc = config.setup.landscape.critical_load
    K = np.asarray(rows.K, dtype=float)

    def log_rate(s):
        s = np.asarray(s, dtype=float)
        n, m = s.shape
        flat = s.ravel()
        sub = TaskRows(np.arange(flat.size), flat * Pc, flat, np.repeat(K, m))
        return np.asarray(method.run(config, sub).columns["log_rate"], dtype=float).reshape(n, m)
    return log_rate


def run_ramp_exact(config, rows) -> MethodResult:
    from ..rates.ramp import ramp_rupture

    setup = config.setup
    Pc = setup.landscape.critical_load
    cols = ramp_common_columns(setup, rows)
    v = cols["loading_rate"] / abs(Pc)
    out = ramp_rupture(rate_log_function(config, rows, setup.rate_method), rows.reduced_load, v)
    cols.update(mean_rupture_load=Pc * out["mean_s"], std_rupture_load=abs(Pc) * out["std_s"],
                mode_rupture_load=Pc * out["mode_s"], p_reach_Pc=out["p_reach_Pc"],
                log_p_reach_Pc=out["log_p_reach_Pc"],
                n_rate_evaluations=np.asarray(out["n_rate_evaluations"], dtype=np.int64))
    dens = []
    for i in range(len(rows)):
        arr = np.empty(out["density_s"].shape[1], dtype=[("rupture_load", "<f8"), ("density", "<f8")])
        arr["rupture_load"] = Pc * out["density_s"][i]
        with np.errstate(under="ignore"):
            arr["density"] = np.exp(out["log_density_s"][i]) / abs(Pc)
        dens.append(arr)
    warnings = []
    if setup.rate_method == "kramers":
        warnings.append("ramp_exact: ramp.rate_method = kramers: eq. 2's prefactor vanishes at Pc "
                        "(omega1 omega2 -> 0), so more contacts reach Pc than with the exact rates; "
                        "for comparison only")
    return MethodResult(cols, ragged={DENSITY_GROUP: dens}, warnings=warnings)


def ramp_exact_cost(config, rows):
    """CPU-s per row: the rate evaluations (PILOT + PANELS * ORDER) at the rate method's cost
    (at the start load; mfpt_underdamped at its low-barrier cost: most evaluations are near Pc,
    where the barrier is below 10 kT whatever it is at the start)."""
    from ..rates.ramp import ORDER, PANELS, PILOT
    meth = rate_method(config.setup.rate_method)
    n = PILOT + PANELS * ORDER
    m = len(rows)
    sub = TaskRows(np.arange(m), rows.load, rows.reduced_load, rows.K)
    if config.setup.rate_method == "mfpt_underdamped":
        from .underdamped import mfpt_underdamped_cost
        per = mfpt_underdamped_cost(config, sub, by_barrier=False)
    else:
        per = meth.cost(config, sub) if meth.cost is not None else np.full(m, 1e-3)
    return np.asarray(per, dtype=float) * n + 0.05


RAMP_EXACT = Method("ramp_exact", run_ramp_exact, RAMP_EXACT_COLUMNS, cost=ramp_exact_cost, batch_size=8,
                    protocols=("ramp",), sections=("langevin",),
                    description="adiabatic rupture-load distribution under a loading ramp: p(P) = k(P)/r "
                                "exp(-int k/r dP) on ramp.rate_method, atom at Pc")


def ramp_summary(loads_s, at_pc, Pc: float, seed_words, n_boot: int = 200, censored=None) -> dict:
    """Mean, std, mode and p_reach_Pc of sampled reduced rupture loads (atoms at s = 1 where
    at_pc), in N, with standard errors: mean by sd / sqrt(n), std by the delta method
    (sqrt((m4 - sd^4) / (4 n sd^2))), p_reach_Pc binomial, the mode (the maximum of a Gaussian
    kernel density of the continuous part, Silverman's bandwidth) by a bootstrap of n_boot
    resamples drawn from SeedSequence(seed_words) (deterministic).  With censored pulls
    (`censored`: stopped by t_max or max_wall_s at the load in loads_s) the statistics are
    those of the Kaplan-Meier estimate instead (`censored_ramp_summary`)."""
    s = np.asarray(loads_s, dtype=float)
    at = np.asarray(at_pc, dtype=bool)
    n = s.size
    if censored is not None and np.any(censored) and n:
        return censored_ramp_summary(s, at, np.asarray(censored, dtype=bool), Pc, seed_words, n_boot)
    out = {}
    if n == 0:
        nan = math.nan
        return dict(mean_rupture_load=nan, std_rupture_load=nan, mode_rupture_load=nan, p_reach_Pc=nan,
                    mean_rupture_load_stderr=nan, std_rupture_load_stderr=nan,
                    mode_rupture_load_stderr=nan, p_reach_Pc_stderr=nan)
    m = float(s.mean())
    d = s - m
    sd = float(np.sqrt(np.mean(d * d) * n / max(n - 1, 1)))
    m4 = float(np.mean(d**4))
    out["mean_rupture_load"] = Pc * m
    out["mean_rupture_load_stderr"] = abs(Pc) * sd / math.sqrt(n)
    out["std_rupture_load"] = abs(Pc) * sd
    out["std_rupture_load_stderr"] = (abs(Pc) * math.sqrt(max(m4 - sd**4, 0.0) / (4 * n)) / sd
                                      if sd > 0 else math.nan)
    p = float(at.mean())
    out["p_reach_Pc"] = p
    out["p_reach_Pc_stderr"] = math.sqrt(p * (1 - p) / n)
    cont = s[~at]
    mode = kde_mode(cont, upper=1.0)
    out["mode_rupture_load"] = Pc * mode if math.isfinite(mode) else (Pc if at.any() else math.nan)
    if cont.size >= 10:
        rng = np.random.default_rng(np.random.SeedSequence(list(seed_words)))
        boots = np.array([kde_mode(cont[rng.integers(0, cont.size, cont.size)], upper=1.0) for _ in range(n_boot)])
        boots = boots[np.isfinite(boots)]
        out["mode_rupture_load_stderr"] = abs(Pc) * float(np.std(boots, ddof=1)) if boots.size > 1 else math.nan
    else:
        out["mode_rupture_load_stderr"] = math.nan
    return out


def kaplan_meier_moments(s, event, at, exact_tail: bool = True):
    """Kaplan-Meier rupture-load statistics of pulls with loads s (ruptured where `event`,
    at Pc where `at`, else right-censored at s): (mean, std, p_reach_Pc, jumps).  The moments
    are those of min(F, s_max), s_max the largest load observed (the restricted mean: the
    mean itself when the last pull ruptured or reached Pc; `exact_tail`); p_reach_Pc is the
    survival to Pc (NaN where every survivor was censored before Pc).  jumps: the estimate's
    probability at each pull's load (0 for censored pulls), in the order of s."""
    o = np.lexsort((~event, s))  # ties: ruptures before censorings (the usual convention)
    ss, ev, aa = s[o], event[o], at[o]
    n = ss.size
    at_risk = n - np.arange(n)
    with np.errstate(divide="ignore"):
        factor = np.where(ev, 1.0 - 1.0 / at_risk, 1.0)
    S_after = np.cumprod(factor)  # survival just after each sorted load
    S_before = np.concatenate([[1.0], S_after[:-1]])
    a = ss[0]
    widths = np.diff(ss)
    mean = a + float(np.sum(S_after[:-1] * widths))
    mid2 = np.diff(ss**2)  # int s ds over each step, times 2
    second = a * a + float(np.sum(S_after[:-1] * mid2))
    std = math.sqrt(max(second - mean * mean, 0.0) * n / max(n - 1, 1))
    if aa.any():  # the survival to the first pull at Pc (all at s = 1, the largest load)
        p = float(S_before[np.flatnonzero(aa)[0]])
    else:  # 0 if the survival ran out, unknown if survivors were censored before Pc
        p = 0.0 if S_after[-1] == 0.0 else math.nan
    jumps = np.empty(n)
    jumps[o] = np.where(ev, S_before - S_after, 0.0)
    return mean, std, p, jumps


def censored_ramp_summary(s, at, cens, Pc: float, seed_words, n_boot: int = 200) -> dict:
    """`ramp_summary` of pulls some of which were censored (t_max, max_wall_s): the
    Kaplan-Meier mean, std (of min(F, the largest load observed)) and survival to Pc, the
    mode of the KM-weighted kernel density of the ruptures, standard errors from n_boot
    bootstrap resamples of the pulls (seeded by seed_words: deterministic)."""
    ev = ~at & ~cens
    mean, sd, p, jumps = kaplan_meier_moments(s, ev, at)
    out = {"mean_rupture_load": Pc * mean, "std_rupture_load": abs(Pc) * sd, "p_reach_Pc": p}
    cont = s[ev]
    mode = kde_mode(cont, upper=1.0, weights=jumps[ev]) if cont.size else math.nan
    out["mode_rupture_load"] = Pc * mode if math.isfinite(mode) else (Pc if at.any() else math.nan)
    rng = np.random.default_rng(np.random.SeedSequence(list(seed_words)))
    boots = []
    for _ in range(n_boot):
        i = rng.integers(0, s.size, s.size)
        m, d, q, jb = kaplan_meier_moments(s[i], ev[i], at[i])
        e = ev[i]
        md = kde_mode(s[i][e], upper=1.0, weights=jb[e]) if e.sum() >= 10 else math.nan
        boots.append((m, d, q, md))
    b = np.array(boots)
    def se(col):
        x = b[:, col]
        x = x[np.isfinite(x)]
        return float(np.std(x, ddof=1)) if x.size > 1 else math.nan
    out["mean_rupture_load_stderr"] = abs(Pc) * se(0)
    out["std_rupture_load_stderr"] = abs(Pc) * se(1)
    out["p_reach_Pc_stderr"] = se(2) if math.isfinite(p) else math.nan
    out["mode_rupture_load_stderr"] = abs(Pc) * se(3) if cont.size >= 10 else math.nan
    return out


def kde_mode(x, points: int = 512, upper: float | None = None, weights=None) -> float:
    """The maximum of a Gaussian kernel density estimate of x (Silverman's bandwidth), by a
    binned estimate on `points` points refined by a parabola; NaN for fewer than 2 samples.
    With `upper` (the reduced load 1 = Pc, which no continuous rupture passes) the kernel is
    reflected there, so a density that grows up to Pc keeps its maximum at Pc instead of being
    smoothed away from the edge.  `weights` (optional, e.g. the Kaplan-Meier jumps of censored
    pulls) weight the kernels."""
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        return float(x[0]) if x.size == 1 else math.nan
    sd = float(np.std(x, ddof=1))
    iqr = float(np.subtract(*np.percentile(x, [75, 25])))
    spread = min(sd, iqr / 1.34) if iqr > 0 else sd
    if not spread > 0:
        return float(x[0])
    bw = 0.9 * spread * x.size ** (-0.2)
    lo, hi = float(x.min()) - 3 * bw, float(x.max()) + 3 * bw
    edge = upper is not None and hi >= upper  # the kernels reach the edge: reflect them there
    if edge:
        hi = upper
    counts, edges = np.histogram(x, bins=points, range=(lo, hi), weights=weights)
    dx = edges[1] - edges[0]
    half = int(math.ceil(4 * bw / dx))
    k = np.exp(-0.5 * (np.arange(-half, half + 1) * dx / bw) ** 2)
    pad = np.concatenate([np.zeros(half), counts.astype(float), np.zeros(half)])
    if edge:  # mirror the bins at the edge (the reflected data beyond it)
        pad[half + points:] = counts[::-1][:half] if half <= points else np.pad(counts[::-1], (0, half - points))
    dens = np.convolve(pad, k, mode="valid")
    j = int(np.argmax(dens))
    centres = 0.5 * (edges[1:] + edges[:-1])
    if 0 < j < points - 1:
        y0, y1, y2 = dens[j - 1], dens[j], dens[j + 1]
        den = y0 - 2 * y1 + y2
        off = 0.5 * (y0 - y2) / den if den != 0 else 0.0
        return float(centres[j] + np.clip(off, -1, 1) * dx)
    if edge and j == points - 1:
        return float(upper)
    return float(centres[j])


#: `langevin` under a ramp: the ramp columns, their standard errors and the run's bookkeeping
RAMP_LANGEVIN_COLUMNS = dict(RAMP_COLUMNS, mean_rupture_load_stderr="N", std_rupture_load_stderr="N",
                             mode_rupture_load_stderr="N", p_reach_Pc_stderr="1", n_trajectories="1",
                             n_at_Pc="1", dt="s", k_dt="1", n_steps="1", wall_time="s", n_censored="1",
                             stop_reason="")
#: the ragged group of the rupture events: /rupture_loads/<method>/<row> (layout agreed with
#: fit-events: fields rupture_load f8 N signed like P, time f8 s since the ramp started,
#: at_Pc bool = survived to Pc, i.e. mechanical rupture; censored bool = the pull was stopped
#: (t_max, max_wall_s) intact at rupture_load, a lower bound of its rupture load)
EVENTS_GROUP = "rupture_loads"
EVENT_DTYPE = np.dtype([("rupture_load", "<f8"), ("time", "<f8"), ("at_Pc", "?"), ("censored", "?")])


def run_ramp_langevin(config, rows) -> MethodResult:
    """`method: langevin` under `protocol: ramp`: one rupture load per pull (langevin/ramp.py)."""
    from .. import streams
    from ..langevin.ramp import run_ramp_row

    setup = config.setup
    opts = config.section("langevin")
    Pc = setup.landscape.critical_load
    cols = ramp_common_columns(setup, rows)
    per_row, events = [], []
    for j in range(len(rows)):
        i = int(rows.index[j])
        r = run_ramp_row(setup, opts, config.seed, i, float(rows.reduced_load[j]), float(rows.K[j]),
                         float(rows.loading_rate[j]))
        summary = ramp_summary(r["s"], r["at_pc"], Pc, [streams.RAMP_LANGEVIN, i, 1 << 20, int(config.seed)],
                               censored=r["censored"])
        summary.update(n_trajectories=r["n_trajectories"], n_at_Pc=int(r["at_pc"].sum()), dt=r["dt"],
                       k_dt=r["k_dt"], n_steps=r["n_steps"], wall_time=r["wall_time"],
                       n_censored=int(r["censored"].sum()), stop_reason=r["stop_reason"], _t_stop=r["t_stop"])
        per_row.append(summary)
        ev = np.empty(r["s"].size, dtype=EVENT_DTYPE)
        ev["rupture_load"] = Pc * r["s"]
        ev["time"] = r["t"]
        ev["at_Pc"] = r["at_pc"]
        ev["censored"] = r["censored"]
        events.append(ev)
    ints = ("n_trajectories", "n_at_Pc", "n_steps", "n_censored")
    for name in RAMP_LANGEVIN_COLUMNS:
        if name in cols:
            continue
        vals = [p[name] for p in per_row]
        if name == "stop_reason":
            cols[name] = np.array([v.encode() for v in vals], dtype="S20")  # as the clamp rows' column
            continue
        cols[name] = np.array(vals, dtype=np.int64 if name in ints else float)
    warnings = []
    for j, p in enumerate(per_row):
        if p["n_at_Pc"] > 0.5 * p["n_trajectories"]:
            warnings.append(f"langevin: row {int(rows.index[j])}: {p['n_at_Pc']} of {p['n_trajectories']} pulls "
                            "reached Pc (mechanical rupture); the ramp is fast against the escape")
        if p["stop_reason"] == "max_wall_s":
            warnings.append(f"langevin: row {int(rows.index[j])}: stopped by max_wall_s after {p['n_trajectories']} "
                            f"pulls ({p['n_censored']} in flight, censored); Kaplan-Meier statistics, not reproducible")
        elif p["n_censored"]:
            warnings.append(f"langevin: row {int(rows.index[j])}: {p['n_censored']} of {p['n_trajectories']} pulls "
                            f"still intact at t_max = {p['_t_stop']:.4g} s (censored); Kaplan-Meier statistics")
    return MethodResult(cols, ragged={EVENTS_GROUP: events}, warnings=warnings)


def ramp_langevin_cost(config, rows):
    """CPU-s per row: the pulls' steps if every pull reached Pc (an upper bound) at the model's
    measured ramp kernel speed (langevin.ramp.ramp_steps_per_cpu_s: RAMP_STEPS_PER_CPU_S, times
    RAMP_WALL_FACTOR at the flat punch's wall)."""
    from ..langevin.ramp import ramp_steps_estimate, ramp_steps_per_cpu_s

    opts = config.section("langevin")
    speed = ramp_steps_per_cpu_s(opts.model, float(getattr(getattr(config.setup, "landscape", None), "x_wall", math.inf)))
    out = np.empty(len(rows))
    for j in range(len(rows)):
        try:
            out[j] = ramp_steps_estimate(config.setup, opts, float(rows.reduced_load[j]), float(rows.K[j]),
                                         float(rows.loading_rate[j])) / speed
        except Exception:  # noqa: BLE001 - a cost estimate must never fail a dry run
            out[j] = 1.0
    return out
