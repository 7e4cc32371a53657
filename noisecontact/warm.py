"""Compile the numba kernels once, so that later processes load them from numba's cache.

Every kernel is compiled with `cache=True`: the first process that calls it compiles it
(tens of CPU seconds per family) and writes the machine code next to its source; every
later process loads it in a fraction of a second. Processes that start together (the
workers of a test run, the tasks of a SLURM array on a fresh install) would all compile
the same kernels at once. `python -m noisecontact.warm [--jobs N]` compiles each family in
one process, the families spread over N processes, before they start.

Each family is warmed by a tiny real run through the public method interface, so the
compiled signatures are the ones a sweep uses; a kernel it misses is compiled on first
use, as without warming. Nothing here changes a number.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np

__all__ = ["FAMILIES", "warm", "warm_in_parallel"]


def _contact(method: str, model: str, geometry: str = "sphere", ams: str = "") -> None:
    from .methods import get_method
    from .testing import Verbatim, build_config

    def config(noise):
        return build_config(geometry, name="warm", load=[0.5], noise=noise, method=Verbatim(f"[{method}]"),
                            absorb_at=0.5, seed=1, ams=Verbatim("{" + ams + "}"),
                            langevin=Verbatim(f"{{model: {model}, target_rel_error: 0.5, max_trajectories: 64}}"))

    cfg = config({"barrier_over_kT": [2.0]})
    if model.startswith("contact"):
        # the contact models' barrier in their own temperature kT_c = m K c_f / (2 a0)
        # (docs/physics.md, "Stratonovich, not Ito"): 2 kT_c, so the tiny run ends soon
        ls = cfg.setup.landscape
        du = float(ls.reduced_barrier(np.array([0.5]))[0])
        c_f = cfg.section("langevin").friction_length
        cfg = config({"K": [2.0 * ls.length_scale * ls.energy_scale * du / (cfg.setup.m * c_f * 2.0)]})
    get_method(method).run(cfg, cfg.grid())


def _ramp(model: str) -> None:
    from .config import parse_config
    from .methods import get_method
    from .testing import Verbatim, ramp_yaml

    cfg = parse_config(ramp_yaml(rates=(0.3,), noise={"barrier_over_kT": [2.0]}, method=("langevin",), seed=1,
                                 langevin=Verbatim(f"{{model: {model}, max_trajectories: 64}}")))
    get_method("langevin").run(cfg, cfg.grid())


def _rolling() -> None:
    from .config import parse_config
    from .methods import get_method
    from .testing import rolling_yaml

    cfg = parse_config(rolling_yaml(method=("rolling_langevin",), seed=1,
                                    rolling_langevin={"walkers": 16, "target_rel_error": 0.5}))
    get_method("rolling_langevin").run(cfg, cfg.grid())


#: family name -> a tiny run that compiles it (roughly in decreasing compile cost)
FAMILIES = {
    "ams_contact": lambda: _contact("ams", "contact"),
    "ams_underdamped": lambda: _contact("ams", "underdamped"),
    "ams_overdamped": lambda: _contact("ams", "overdamped"),
    "ams_contact_overdamped": lambda: _contact("ams", "contact_overdamped"),
    # one lane kernel per (family, step, score): the non-default scores compile their own
    "ams_underdamped_position": lambda: _contact("ams", "underdamped", ams="score: position"),
    "ams_contact_position": lambda: _contact("ams", "contact", ams="score: position"),
    "ams_contact_energy": lambda: _contact("ams", "contact", ams="score: energy"),
    "langevin_contact": lambda: _contact("langevin", "contact"),
    "langevin_underdamped": lambda: _contact("langevin", "underdamped"),
    "langevin_overdamped": lambda: _contact("langevin", "overdamped"),
    "langevin_contact_overdamped": lambda: _contact("langevin", "contact_overdamped"),
    "langevin_cone": lambda: _contact("langevin", "overdamped", geometry="cone"),
    "ramp_overdamped": lambda: _ramp("overdamped"),
    "ramp_underdamped": lambda: _ramp("underdamped"),
    "ramp_contact": lambda: _ramp("contact"),
    "rolling": _rolling,
}


def warm(names, out=None) -> dict[str, float]:
    """Run the families `names` in this process; returns CPU seconds per family."""
    spent = {}
    for name in names:
        c0 = time.process_time()
        FAMILIES[name]()
        spent[name] = time.process_time() - c0
        if out is not None:
            print(f"{name:30s} {spent[name]:7.1f} CPU-s", file=out, flush=True)
    return spent


def warm_in_parallel(jobs: int, env=None, quiet: bool = True) -> int:
    """All families over `jobs` processes (round robin in FAMILIES order); returns the
    number of processes that failed (a failed warm-up only costs the compile later)."""
    names = list(FAMILIES)
    groups = [names[i::jobs] for i in range(max(1, jobs))]
    out = subprocess.DEVNULL if quiet else None
    procs = [subprocess.Popen([sys.executable, "-m", "noisecontact.warm", "--only", ",".join(g)],
                              env=env, stdout=out, stderr=out) for g in groups if g]
    return sum(p.wait() != 0 for p in procs)


def warm_main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m noisecontact.warm", description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="processes (default: all cores)")
    ap.add_argument("--only", help="comma-separated families, in this process: " + ", ".join(FAMILIES))
    args = ap.parse_args(argv)
    if args.only:
        unknown = [n for n in args.only.split(",") if n not in FAMILIES]
        if unknown:
            print(f"error: --only: unknown family {unknown[0]!r}; allowed: {', '.join(FAMILIES)}", file=sys.stderr)
            return 2
        warm(args.only.split(","), out=sys.stdout)
        return 0
    if args.jobs < 1:
        print(f"error: --jobs: {args.jobs} is out of range; allowed >= 1", file=sys.stderr)
        return 2
    return 1 if warm_in_parallel(args.jobs, quiet=False) else 0


if __name__ == "__main__":
    sys.exit(warm_main())
