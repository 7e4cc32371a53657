"""Calibration of AMS error bars: many independent runs against a reference rate.

For each case, M runs (seeds 0..M-1, one grid row) of `method: ams` are compared with an
exact reference of the same model: the MFPT quadrature (overdamped sphere: `mfpt`;
`contact_overdamped`: `mfpt_contact`), the phase-space solver `mfpt_underdamped`
(`underdamped`; its own error estimate, 1e-4-5e-3 here, is carried as the reference
error) or, for the inertial `contact` model (no exact solver), a brute-force ensemble on
the same stepper and dt at 0.3-1% error.  A calibrated error bar means:

* z = (estimate - reference) / se has rms ~1 (the issue's criterion: 0.8-1.2 over >= 40
  runs; a correct jackknife over R replicas gives sqrt((R - 1) / (R - 3)), 1.06 at the
  default 20-replica pilot) and mean ~0;
* the reported `ci_level` interval covers the reference in ~ci_level of the runs (the
  binomial 99% band is printed beside it);
* the probability-integral transform of z under the interval's own law (Student t with
  replicas - 1 dof where the jackknife set the error, normal where the idealised floor
  `ams.ideal_se` did) is uniform (Kolmogorov-Smirnov p-value);
* reference-free: the spread of the estimates over runs equals the rms reported se
  (the ratio; its sampling error over M runs is ~1/sqrt(2 M), 11% at 40).

The inertial `contact` cases above 8 kT_c (`ct20`, `ct40`) have no reference at all (no
exact solver, brute force out of reach): for them only the reference-free statistics are
computed, and the table says "none (spread only)".

Usage:
    python scripts/calibrate_ams.py [--runs M] [--first-seed S] [--workers 2] [--only NAME,...] [--target T]
                                    [--json docs/calibration/calibrate_ams.json] [--table]
    python scripts/calibrate_ams.py --list          # the cases and their names
    python scripts/calibrate_ams.py --table-only    # the docs table from the JSON

`--first-seed S` extends a case already in the JSON by the seeds S.. (the earlier runs are
kept and the summary covers all of them). Results are merged into the JSON case by case (every run's numbers, the reference and
the summary), so cases can be run in separate invocations; `--table-only` prints the
markdown table of docs/validation.md ("Calibration of AMS") from it.  Cost: the
underdamped grid at target 0.25 is ~1e8 (omega_b tau_L ~ 1) to ~1e10 (~100) steps
per 40-run case.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from noisecontact.langevin import ams, ensemble  # noqa: E402
from noisecontact.methods import get_method  # noqa: E402
from noisecontact.rates.contact_mfpt import contact_overdamped_log_mfpt, contact_overdamped_scales  # noqa: E402
from noisecontact.rates.mfpt import contact_log_mfpt  # noqa: E402
from noisecontact.testing import Verbatim, build_config  # noqa: E402

DEFAULT_JSON = ROOT / "docs" / "calibration" / "calibrate_ams.json"

#: omega_b tau_L of the sphere at P/Pc = 0.5 is 1.127e4 x tau_L / s
OMEGA_TAU_PER_S = 1.1267e4


def _case(name, model, bkt, target, tau_L=0.01, aextra="", runs=None, langevin=None):
    return dict(name=name, model=model, bkt=bkt, target=target, tau_L=tau_L, aextra=aextra, runs=runs,
                langevin=langevin or {})


#: name -> case.  `target` None: --target (default 0.25) applies.
CASES = {c["name"]: c for c in [
    _case("od8", "overdamped", 8.0, 0.15, aextra="particles: 50, flux_cycles: 100"),
    _case("od15", "overdamped", 15.0, 0.10),
    _case("od25", "overdamped", 25.0, 0.10),
    _case("od35", "overdamped", 35.0, 0.10),
    _case("od5", "overdamped", 5.0, 0.10),
    _case("od40", "overdamped", 40.0, 0.10),
    # the time-step bias check at 40 kT: dt: auto's k dt 0.05 -> 0.025 (max_bias 0.005 -> 0.00125)
    _case("od40_kdt0.025", "overdamped", 40.0, 0.10, langevin={"max_bias": 0.00125}),
    _case("cod15", "contact_overdamped", 15.0, 0.10),
    _case("cod5", "contact_overdamped", 5.0, 0.10),
    _case("cod25", "contact_overdamped", 25.0, 0.10),
    _case("cod40", "contact_overdamped", 40.0, 0.10),
    _case("ud1_3.2", "underdamped", 3.2, 0.10, tau_L=1e-4),
    _case("ud1_3.2_t02", "underdamped", 3.2, 0.02, tau_L=1e-4),
    *[_case(f"ud{w}_{b:g}", "underdamped", float(b), None, tau_L=t, aextra="particles: 50, flux_cycles: 100")
      for w, t in (("1", 1e-4), ("10", 1e-3), ("100", 1e-2)) for b in (10, 15, 20, 30, 40)],
    _case("ud100_5", "underdamped", 5.0, 0.10, aextra="particles: 100, flux_cycles: 200"),
    _case("ud100_8", "underdamped", 8.0, 0.10, aextra="particles: 100, flux_cycles: 200"),
    _case("ct5", "contact", 5.0, 0.10),
    _case("ct8", "contact", 8.0, 0.10),
    # no reference above ~10 kT_c (brute force is out of reach, no exact solver): the
    # reference-free check only, the spread of the estimates over the reported se
    _case("ct20", "contact", 20.0, 0.10),
    _case("ct40", "contact", 40.0, 0.10),
]}


def calibration_config(case, target):
    """The sphere at P/Pc = 0.5 and the case's barrier (for `contact*`: of the model's own
    kT_c), AMS with the case's `ams:` text."""
    model, bkt = case["model"], case["bkt"]
    noise = {"barrier_over_kT": [bkt]}
    if model in ("contact_overdamped", "contact"):
        probe = build_config(load=[0.5], noise={"barrier_over_kT": [5.0]}, method=["kramers"])
        ls = probe.setup.landscape
        du = float(ls.reduced_barrier(np.array([0.5]))[0])
        noise = {"K": [2.0 * ls.length_scale * ls.energy_scale * du / (probe.setup.m * 1.2e-8 * bkt)]}
    return build_config(name="calibrate-ams", particle={"tau_L": case["tau_L"]}, load=[0.5], noise=noise,
                        method=["ams"], absorb_at=0.5,
                        langevin={"model": model, "target_rel_error": target, "ci_level": 0.95,
                                  **case.get("langevin", {})},
                        ams=Verbatim("{" + case["aextra"] + "}"))


#: brute-force reference precision for the inertial contact model (no exact solver)
REF_TARGET = {5.0: 0.003, 8.0: 0.01}


def reference(case, cfg) -> tuple[float, float, str]:
    """(reference ln rate, its relative error, what it is)."""
    rows = cfg.grid()
    setup = cfg.setup
    lopts = cfg.section("langevin")
    if lopts.model == "contact":
        from dataclasses import replace

        if case["bkt"] not in REF_TARGET:
            return None, 0.0, "none (spread only)"

        ref = replace(lopts, target_rel_error=REF_TARGET[case["bkt"]], max_steps=1e12)
        b = ensemble.run_langevin_row(setup, ref, 7, 0, float(rows.reduced_load[0]), float(rows.K[0]))
        return math.log(b["rate"]), b["rate_stderr"] / b["rate"], "brute force"
    if lopts.model == "underdamped":
        c = get_method("mfpt_underdamped").run(cfg, rows).columns
        return float(c["log_rate"][0]), float(c["rate_error_estimate"][0]), "mfpt_underdamped"
    if lopts.model == "contact_overdamped":
        beta_c, tau_c = contact_overdamped_scales(setup, lopts, rows.K)
        return -(contact_overdamped_log_mfpt(setup.landscape, rows.reduced_load, beta_c, setup.absorb_at)[0]
                 + math.log(tau_c)), 0.0, "mfpt_contact"
    beta = setup.landscape.energy_scale / setup.kT_eff(rows.K)
    return -(contact_log_mfpt(setup.landscape, rows.reduced_load, beta, setup.absorb_at)[0]
             + math.log(setup.time_scale)), 0.0, "mfpt"


def one(args):
    case, target, seed = args
    cfg = calibration_config(case, target)
    rows = cfg.grid()
    t0 = time.process_time()
    r = ams.run_ams_row(cfg.setup, cfg.section("langevin"), cfg.section("ams"), seed, 0,
                        float(rows.reduced_load[0]), float(rows.K[0]))
    return dict(seed=seed, log_rate=r["log_rate"], se=r["log_rate_stderr"], se_jk=r["log_rate_stderr_jackknife"],
                replicas=r["n_replicas"], particles=r["n_particles"], ci_low=r["log_rate_ci_low"],
                ci_high=r["log_rate_ci_high"], steps=r["n_steps"], cpu_s=time.process_time() - t0,
                stop=r["stop_reason"], damping_ratio=float(rows_damping(cfg)))


def rows_damping(cfg) -> float:
    return float(get_method("kramers").run(cfg, cfg.grid()).columns["damping_ratio"][0])


def summarise(runs: list[dict], ref: float | None, level: float = 0.95) -> dict:
    """The calibration statistics of `runs` against `ref`; with `ref` None (no reference)
    only the reference-free ones (spread over se, floor, cost), the others None."""
    if ref is None:
        lr = np.array([r["log_rate"] for r in runs])
        se = np.array([r["se"] for r in runs])
        full = summarise(runs, float(np.mean(lr)), level)
        keep = ("runs", "replicas", "spread_ratio", "floor_binds", "mean_se", "steps", "cpu_s")
        return {k: (full[k] if k in keep else None) for k in full} | dict(
            mean_log_rate=float(np.mean(lr)), mean_log_rate_se=float(np.std(lr, ddof=1) / math.sqrt(len(lr))),
            max_abs_dev_over_se=float(np.max(np.abs(lr - np.mean(lr)) / se)))
    lr = np.array([r["log_rate"] for r in runs])
    se = np.array([r["se"] for r in runs])
    se_jk = np.array([r["se_jk"] for r in runs])
    R = np.array([r["replicas"] for r in runs], dtype=float)
    lo = np.array([r["ci_low"] for r in runs])
    hi = np.array([r["ci_high"] for r in runs])
    z = (lr - ref) / se
    u = np.where(se > se_jk, stats.norm.cdf(z), stats.t.cdf(z, R - 1))
    M = len(lr)
    band = stats.binom.interval(0.99, M, level)
    dev = float(np.mean(lr) - ref)
    dev_se = float(np.std(lr, ddof=1) / math.sqrt(M))
    return dict(runs=M, replicas=float(np.mean(R)), mean_dev=dev, mean_dev_se=dev_se, mean_z=float(np.mean(z)), rms_z=float(np.sqrt(np.mean(z**2))),
                rms_z_expected=float(np.sqrt(np.mean(np.where(se > se_jk, 1.0, (R - 1) / np.maximum(R - 3, 0.5))))),
                max_abs_z=float(np.max(np.abs(z))), beyond_3se=int(np.sum(np.abs(z) > 3)),
                cover=float(np.mean((lo <= ref) & (ref <= hi))), band=[band[0] / M, band[1] / M],
                ks_p=float(stats.kstest(u, "uniform").pvalue),
                spread_ratio=float(np.std(lr, ddof=1) / np.sqrt(np.mean(se**2))),
                floor_binds=float(np.mean(se > se_jk)), mean_se=float(np.mean(se)),
                steps=float(np.mean([r["steps"] for r in runs])),
                cpu_s=float(np.mean([r["cpu_s"] for r in runs])))


def load(path: Path) -> dict:
    return json.loads(path.read_text()) if path.exists() else {}


_MODEL_ORDER = ("overdamped", "contact_overdamped", "underdamped", "contact")


def _ordered(data: dict) -> list:
    """The cases by model, friction (tau_L), barrier, then name (older dt first)."""
    return sorted(data.items(), key=lambda kv: (_MODEL_ORDER.index(kv[1]["model"]), kv[1]["tau_L"],
                                                kv[1]["bkt"], kv[0]))


def table(data: dict) -> str:
    hdr = ("| case | model | omega_b tau_L | omega dt | dU/kT | target | runs | reference (rel. err.) | mean replicas | "
           "mean of runs - reference (z) | rms z | mean z | max abs z | beyond 3 se | sd(est.) / rms(se) | 95% CI coverage | KS p | floor binds | "
           "steps/run |")
    out = [hdr, "|" + "---|" * (hdr.count("|") - 1)]
    for name, d in _ordered(data):
        s = d["summary"]
        dr = f"{d['damping_ratio']:.3g}" if d["model"] in ("underdamped", "contact") else "-"
        if d.get("partial"):
            name = f"{name} (interrupted)"
        od = f"{d['omega_dt']:.2g}" if d.get("omega_dt") else "-"
        if d["reference"] is None:
            out.append(f"| {name} | {d['model']} | {dr} | {od} | {d['bkt']:g} | {d['target']:g} | {s['runs']} | "
                       f"{d['reference_kind']} | {s['replicas']:.1f} | - | - | - | "
                       f"{s['max_abs_dev_over_se']:.2f} (from the mean) | - | {s['spread_ratio']:.2f} | - | - | "
                       f"{s['floor_binds']:.2f} | {s['steps']:.2g} |")
            continue
        zm = s["mean_dev"] / math.hypot(s["mean_dev_se"], d["reference_rel_error"])
        out.append(f"| {name} | {d['model']} | {dr} | {od} | {d['bkt']:g} | {d['target']:g} | {s['runs']} | "
                   f"{d['reference_kind']} ({d['reference_rel_error']:.1g}) | {s['replicas']:.1f} | "
                   f"{s['mean_dev']:+.3f} +- {s['mean_dev_se']:.3f} ({zm:+.1f}) | {s['rms_z']:.2f} | {s['mean_z']:+.2f} | {s['max_abs_z']:.2f} | {s['beyond_3se']} | "
                   f"{s['spread_ratio']:.2f} | {s['cover']:.3f} | {s['ks_p']:.2f} | {s['floor_binds']:.2f} | "
                   f"{s['steps']:.2g} |")
    return "\n".join(out)


def cost_table(data: dict, calibrated: bool = True) -> str:
    """Measured cost of the calibration runs against `ams.cost` (its two parts: steps per
    replica, and the per-replica relative variance R se_jk^2 that sets the replica count)."""
    from noisecontact.langevin.ams.cost import cost_parts, expected_steps

    hdr = ("| case | model | omega_b tau_L | omega dt | dU/kT | target | mean replicas | steps/replica: measured | "
           "estimated | ratio | per-replica variance: measured | estimated | ratio | steps/run: measured | "
           "estimated | ratio |")
    out = [hdr, "|" + "---|" * (hdr.count("|") - 1)]
    for name, d in data.items():
        case = dict(CASES.get(name, {}), model=d["model"], bkt=d["bkt"], tau_L=d["tau_L"], aextra=d["aextra"])
        cfg = calibration_config(case, d["target"])
        rows = cfg.grid()
        lo, ao = cfg.section("langevin"), cfg.section("ams")
        sK = float(rows.reduced_load[0]), float(rows.K[0])
        c = cost_parts(cfg.setup, lo, ao, *sK, calibrated=calibrated)
        est = expected_steps(cfg.setup, lo, ao, *sK, d["target"], calibrated=calibrated)
        runs = d["runs"]
        spr = float(np.mean([r["steps"] / r["replicas"] for r in runs]))
        var = float(np.mean([r["replicas"] * r["se_jk"] ** 2 for r in runs]))
        st = float(np.mean([r["steps"] for r in runs]))
        dr = f"{d['damping_ratio']:.3g}" if d["model"] in ("underdamped", "contact") else "-"
        if d.get("partial"):
            name = f"{name} (interrupted)"
        od = f"{d['omega_dt']:.2g}" if d.get("omega_dt") else "-"
        out.append(f"| {name} | {d['model']} | {dr} | {od} | {d['bkt']:g} | {d['target']:g} | "
                   f"{d['summary']['replicas']:.1f} | {spr:.3g} | {c['per_replica']:.3g} | {spr / c['per_replica']:.2f} | "
                   f"{var:.3g} | {c['relvar']:.3g} | {var / c['relvar']:.2f} | {st:.3g} | {est:.3g} | {st / est:.2f} |")
    return "\n".join(out)


DOC = ROOT / "docs" / "rare-events.md"
MARKS = {"calibration": table, "cost": cost_table}


def write_docs(data: dict) -> int:
    """Replace the text between `<!-- calibrate_ams:NAME -->` and `<!-- /calibrate_ams:NAME -->`
    in docs/rare-events.md by the table NAME (calibration, cost) of the JSON."""
    text = DOC.read_text()
    for name, fn in MARKS.items():
        a, b = f"<!-- calibrate_ams:{name} -->", f"<!-- /calibrate_ams:{name} -->"
        if a in text and b in text:
            i, j = text.index(a) + len(a), text.index(b)
            text = text[:i] + "\n" + fn(data) + "\n" + text[j:]
    DOC.write_text(text)
    return 0


def omega_dt(cfg) -> float | None:
    """omega dt of an underdamped row's AMS step (omega = the well frequency), else None:
    the underdamped dt: auto moved from 0.05 to 0.1 (the JSON keeps which a case ran at)."""
    lo = cfg.section("langevin")
    if lo.model != "underdamped":
        return None
    rows = cfg.grid()
    rs = ams.prepare_ams_row(cfg.setup, lo, cfg.section("ams"), float(rows.reduced_load[0]), float(rows.K[0]))
    return float(math.sqrt(rs.problem.k_scale / rs.problem.eps) * rs.dt)


def _save(path: Path, n, case, target, cfg, ref, ref_err, kind, t0, runs, partial=False) -> dict:
    """Merge case `n` (its runs so far and their summary) into the JSON at `path`; a
    `partial` entry (an interrupted case: the seeds finished so far) says so."""
    s = summarise(runs, ref)
    data = load(path)
    data[n] = dict(model=case["model"], bkt=case["bkt"], target=target, tau_L=case["tau_L"], omega_dt=omega_dt(cfg),
                   aextra=case["aextra"], damping_ratio=runs[0]["damping_ratio"], reference=ref,
                   reference_rel_error=ref_err, reference_kind=kind,
                   min_replicas=cfg.section("ams").min_replicas, wall_s=time.perf_counter() - t0,
                   summary=s, runs=runs, **({"partial": True} if partial else {}))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    tmp.replace(path)
    return s


def _earlier_runs(path: Path, n: str, case: dict, target: float, seeds: range) -> list | str:
    """The runs of case `n` already in the JSON that `--first-seed` extends (none if the
    case is not there), or a one-line error if they were run with other settings or
    share a seed with `seeds`."""
    prev = load(path).get(n)
    if prev is None:
        return []
    same = dict(model=case["model"], bkt=case["bkt"], target=target, tau_L=case["tau_L"], aextra=case["aextra"])
    if any(prev.get(k) != v for k, v in same.items()):
        return (f"--first-seed: case {n!r} in {path} was run with other settings "
                f"({ {k: prev.get(k) for k in same} }); pass another --json")
    clash = sorted({r["seed"] for r in prev["runs"]} & set(seeds))
    if clash:
        return (f"--first-seed: case {n!r} in {path} already has seeds {clash[0]}..{clash[-1]}; "
                f"the extension must start at seed {max(r['seed'] for r in prev['runs']) + 1} or later")
    return prev["runs"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40, help="runs (seeds) per case (default 40)")
    ap.add_argument("--first-seed", type=int, default=0,
                    help="seeds first-seed .. first-seed + runs - 1; above 0 the case's runs already in "
                         "--json are kept and the new ones added (an extension)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only", help="comma-separated case names (default: all)")
    ap.add_argument("--target", type=float, default=0.25, help="target_rel_error of the cases without one")
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON)
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--write-docs", action="store_true",
                    help="replace the generated tables in docs/rare-events.md with the JSON's")
    ap.add_argument("--table-only", action="store_true")
    ap.add_argument("--cost", action="store_true", help="the cost table (measured against ams.cost) from the JSON")
    ap.add_argument("--raw", action="store_true", help="with --cost: the uncalibrated estimate")
    a = ap.parse_args(argv)
    if a.list:
        for c in CASES.values():
            print(c)
        return 0
    if a.write_docs:
        return write_docs(load(a.json))
    if a.cost:
        print(cost_table(load(a.json), calibrated=not a.raw))
        return 0
    if a.table_only:
        print(table(load(a.json)))
        return 0
    names = a.only.split(",") if a.only else list(CASES)
    for n in names:
        if n not in CASES:
            print(f"--only: unknown case {n!r} (--list shows them)", file=sys.stderr)
            return 2
    with ProcessPoolExecutor(a.workers) as pool:
        for n in names:
            case = CASES[n]
            target = case["target"] if case["target"] is not None else a.target
            cfg = calibration_config(case, target)
            ref, ref_err, kind = reference(case, cfg)
            seeds = range(a.first_seed, a.first_seed + a.runs)
            earlier = _earlier_runs(a.json, n, case, target, seeds) if a.first_seed else []
            if isinstance(earlier, str):
                print(earlier, file=sys.stderr)
                return 2
            # an extension keeps the earlier runs (and their wall time) in the case's entry
            t0 = time.perf_counter() - (load(a.json)[n]["wall_s"] if earlier else 0.0)
            runs = list(earlier)
            for done, r in enumerate(pool.map(one, [(case, target, s) for s in seeds]), 1):
                runs.append(r)
                if done < a.runs and done % 5 == 0 and done >= 10:
                    _save(a.json, n, case, target, cfg, ref, ref_err, kind, t0, runs, partial=True)
            s = _save(a.json, n, case, target, cfg, ref, ref_err, kind, t0, runs)
            if ref is None:
                print(f"{n}: no reference; spread/se {s['spread_ratio']:.2f} mean {s['mean_log_rate']:.4f} "
                      f"+- {s['mean_log_rate_se']:.4f} replicas {s['replicas']:.1f} steps {s['steps']:.3g} "
                      f"wall {time.perf_counter() - t0:.0f} s", flush=True)
                continue
            print(f"{n}: rms z {s['rms_z']:.3f} (calibrated: {s['rms_z_expected']:.3f}) mean z {s['mean_z']:+.2f} "
                  f"max |z| {s['max_abs_z']:.2f} spread/se {s['spread_ratio']:.2f} cover {s['cover']:.3f} "
                  f"replicas {s['replicas']:.1f} steps {s['steps']:.3g} wall {time.perf_counter() - t0:.0f} s",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
