#!/usr/bin/env python
"""Scaling of the sweep machinery: workers, shards, per-unit / per-shard overhead, merge.

    python scripts/bench_scaling.py [--repeat N] [--json PATH]    # ~30-60 s on 2 cores

Measures, on one deterministic sweep (kramers + mfpt, 2000 rows, work units of 25 rows):
  * a plain NumPy baseline: the same method calls on the same row blocks, no sweep
    machinery (no journal, no HDF5): the floor the sweep is compared against;
  * the sweep with 1 and 2 workers (throughput, speed-up);
  * the same sweep as 4 shards run one after the other, then merged (overhead per shard,
    merge time);
  * the durable-commit cost per work unit (fsync'd journal record);
and, if the `langevin` method is available, the Langevin cost per step and per
trajectory and the stored bytes per waiting time, then prints the extrapolation to a
10^4-point, 10^6-trajectory-per-point sweep on 64 nodes used in docs/cluster.md.
Timings on a shared machine are noisy; each number is the best of `--repeat` runs.
"""
from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from _benchjson import BenchRecord, Table, add_json_option
from noisecontact.cli_merge import merge_parts
from noisecontact.config import parse_config
from noisecontact.methods import get_method
from noisecontact.sweep.executors import SerialPool, make_pool
from noisecontact.sweep.run import run_sweep
from noisecontact.sweep.shard import ShardSpec
from noisecontact.sweep.tasks import work_units
from noisecontact.testing import config_yaml


def sweep_yaml(**overrides) -> str:
    """The kramers + mfpt sweep: 40 loads x 50 noise values (2000 cheap rows)."""
    kw = dict(name="bench", load={"reduced": {"start": 0.1, "stop": 0.95, "num": 40}},
              noise={"barrier_over_kT": {"start": 2, "stop": 20, "num": 50}}, method=["kramers", "mfpt"], seed=1)
    return config_yaml(**{**kw, **overrides})


def langevin_yaml(store: bool, load=(0.5,), barriers=(3,), max_trajectories=8192) -> str:
    """A Langevin sweep run to its trajectory cap (target 0.1%)."""
    return config_yaml(name="lvbench", load=list(load), noise={"barrier_over_kT": list(barriers)}, method=["langevin"],
                       seed=1, langevin={"max_trajectories": max_trajectories, "batch_trajectories": 1024,
                                         "target_rel_error": 0.001, "store_waiting_times": store})


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--batch", type=int, default=25, help="rows per work unit")
    add_json_option(ap, __file__)
    args = ap.parse_args()
    record = BenchRecord(__file__, args, __doc__)
    tables, facts = [], {}
    cfg = parse_config(sweep_yaml())
    grid = cfg.grid()
    n_rows = len(grid)
    methods = [get_method(m) for m in cfg.methods]
    units = [u for m in methods for u in work_units(m, np.arange(n_rows), args.batch)]
    tmp = Path(tempfile.mkdtemp(prefix="nc-bench-"))
    try:
        # warm up (numba caches, imports)
        run_sweep(cfg, tmp / "warm.h5", pool=SerialPool(), quiet=True, handle_signals=False)

        def baseline():
            for u in units:
                get_method(u.method).run(cfg, grid.take(u.index))

        def sweep(workers, out="s.h5", max_batch=args.batch):
            def go():
                pool = make_pool(workers)
                try:
                    run_sweep(cfg, tmp / out, pool=pool, quiet=True, overwrite=True, max_batch=max_batch,
                              handle_signals=False)
                finally:
                    pool.close()
                    pool.join()
            return go

        t_base = best(baseline, args.repeat)
        t1 = best(sweep(1), args.repeat)
        t2 = best(sweep(2), args.repeat)
        t_def = best(sweep(1, max_batch=None), args.repeat)

        shard_times = []

        def shards():
            shard_times.clear()
            for i in range(4):
                t0 = time.perf_counter()
                run_sweep(cfg, tmp / f"p{i}.h5", pool=SerialPool(), quiet=True, overwrite=True,
                          max_batch=args.batch, shard=ShardSpec(i, 4), handle_signals=False)
                shard_times.append(time.perf_counter() - t0)
        t_sh = best(shards, 1)
        t_merge = best(lambda: merge_parts([tmp / f"p{i}.h5" for i in range(4)], tmp / "m.h5", overwrite=True),
                       args.repeat)

        n_units = len(units)
        print(f"sweep: {n_rows} rows x {len(methods)} methods (kramers, mfpt), {n_units} work units of "
              f"<= {args.batch} rows; best of {args.repeat}")
        print()
        rows_total = n_rows * len(methods)
        table = Table(f"Sweep machinery: {n_rows} rows x {len(methods)} methods (kramers, mfpt), "
                      f"{n_units} work units of <= {args.batch} rows; best of {args.repeat}",
                      ["run", "wall s", "rows/s", "vs plain NumPy baseline (x)"], ["", ".3f", ".0f", ".2f"])
        for label, t in (("plain NumPy baseline (same method calls, no journal, no HDF5)", t_base),
                         ("sweep, default work units, 1 worker", t_def),
                         (f"sweep, --max-batch {args.batch} ({n_units} units), 1 worker", t1),
                         ("same, 2 workers", t2), ("4 shards one after another (1 worker)", t_sh),
                         ("+ merge of the 4 shards", t_sh + t_merge)):
            table.add(label, t, rows_total / t, t / t_base)
        tables.append(table)
        print(table.markdown())
        print()
        per_unit = (t1 - t_base) / n_units
        facts.update(overhead_per_unit_ms=1e3 * per_unit, speedup_2_workers=t1 / t2,
                     overhead_per_shard_ms=(t_sh - t1) / 4 * 1e3, shard_walls_s=shard_times,
                     merge_4_shards_ms=t_merge * 1e3)
        print(f"overhead per work unit (journal commit, fsync, assembly): {1e3 * per_unit:.2f} ms "
              f"({1e6 * (t1 - t_base) / rows_total:.1f} us per (method, row))")
        print(f"speed-up 2 workers vs 1: {t1 / t2:.2f}x")
        print(f"overhead per shard (start, grid, assignment, own file): {(t_sh - t1) / 4 * 1e3:.0f} ms "
              f"(shards: {', '.join(f'{t:.2f}' for t in shard_times)} s)")
        size = (tmp / "m.h5").stat().st_size
        print(f"merge of 4 shards: {t_merge * 1e3:.0f} ms for {n_rows} rows ({size / 1e6:.2f} MB output, "
              f"{1e6 * t_merge / n_rows:.0f} us per row)")

        # ------------------------------------------------------------------------------
        try:
            get_method("langevin")
            lv_ok = True
        except Exception:  # noqa: BLE001
            lv_ok = False
        if not lv_ok:
            print("\nlangevin not available: no trajectory-cost extrapolation")
            record.write(args.json, tables, facts)
            return
        lcfg = parse_config(langevin_yaml(True))
        ncfg = parse_config(langevin_yaml(False))
        run_sweep(lcfg, tmp / "lw.h5", pool=SerialPool(), quiet=True, handle_signals=False)  # warm-up / compile
        t0 = time.perf_counter()
        run_sweep(lcfg, tmp / "l1.h5", pool=SerialPool(), quiet=True, handle_signals=False)
        t_l = time.perf_counter() - t0
        run_sweep(ncfg, tmp / "l0.h5", pool=SerialPool(), quiet=True, handle_signals=False)
        from noisecontact.store import read_results

        t = read_results(tmp / "l1.h5").tables["langevin"]
        n_traj = int(t["n_trajectories"][0])
        n_steps = float(t["n_steps"][0])
        wt_bytes = ((tmp / "l1.h5").stat().st_size - (tmp / "l0.h5").stat().st_size) / n_traj
        s_per_step = t_l / n_steps
        steps_per_traj = n_steps / n_traj
        print(f"\nlangevin (overdamped default, P/Pc = 0.5, dU/kT = 3): {n_traj} trajectories, "
              f"{steps_per_traj:.0f} steps each, {1e9 * s_per_step:.2f} ns per step, "
              f"{1e6 * t_l / n_traj:.1f} us per trajectory; waiting times stored: {wt_bytes:.2f} B each")
        facts.update(langevin_steps_per_trajectory=steps_per_traj, langevin_ns_per_step=1e9 * s_per_step,
                     langevin_us_per_trajectory=1e6 * t_l / n_traj, waiting_time_bytes=wt_bytes)

        # workers on compute-heavy units (Langevin: 8 rows, 2048 trajectories each)
        wcfg = parse_config(langevin_yaml(False, load=(0.5, 0.7), barriers=(2.5, 3, 3.5, 4),
                                          max_trajectories=2048))
        tw = {}
        for w in (1, 2):
            def go(w=w):
                pool = make_pool(w)
                try:
                    run_sweep(wcfg, tmp / "lw2.h5", pool=pool, quiet=True, overwrite=True, handle_signals=False)
                finally:
                    pool.close()
                    pool.join()
            tw[w] = best(go, 1)
        print(f"langevin sweep, 8 rows x 2048 trajectories: 1 worker {tw[1]:.2f} s, 2 workers {tw[2]:.2f} s "
              f"(speed-up {tw[1] / tw[2]:.2f}x; the machine is shared, so < 2x)")
        facts.update(langevin_sweep_1_worker_s=tw[1], langevin_sweep_2_workers_s=tw[2])

        # merge of ragged data (synthetic: 4 rows x 10^6 exponential waiting times)
        from noisecontact import methods as _methods
        from noisecontact.methods import Method, MethodResult

        wt = np.dtype([("t", "<f8"), ("censored", "u1")])

        def synth(config, rows):
            out = []
            for i in rows.index.tolist():
                a = np.zeros(10**6, dtype=wt)
                a["t"] = np.random.default_rng(i).exponential(1.0, a.size)
                out.append(a)
            return MethodResult({"rate": np.ones(len(rows))}, ragged={"waiting_times": out})

        synth_wt = Method("synth_wt", synth, {"rate": "1/s"}, batch_size=1, description="bench")
        _methods.METHODS["synth_wt"] = lambda: synth_wt
        scfg = parse_config(sweep_yaml(method=["synth_wt"], load=[0.3, 0.6], noise={"barrier_over_kT": [3, 6]}))
        parts = [run_sweep(scfg, tmp / f"sq{i}.h5", pool=SerialPool(), quiet=True, handle_signals=False,
                           shard=ShardSpec(i, 2)) for i in range(2)]
        t_lm = best(lambda: merge_parts(parts, tmp / "sm.h5", overwrite=True), args.repeat)
        mb = (tmp / "sm.h5").stat().st_size / 1e6
        print(f"merge with waiting times (synthetic, 4 x 10^6): {mb:.1f} MB in {t_lm:.3f} s "
              f"({mb / t_lm:.0f} MB/s raw chunk copy)")
        facts.update(ragged_merge_MB=mb, ragged_merge_s=t_lm, ragged_merge_MB_per_s=mb / t_lm)

        points, traj, nodes, cores = 1e4, 1e6, 64, 32
        core_h = points * traj * t_l / n_traj / 3600
        print(f"\nextrapolation: {points:.0e} points x {traj:.0e} trajectories at this per-trajectory cost "
              f"(barrier 3 kT; cost grows ~e^(dU/kT) for higher barriers):")
        print(f"  {core_h:.3g} core-hours; on {nodes} nodes x {cores} cores: {core_h / (nodes * cores):.3g} h wall "
              f"(perfect scaling)")
        size_gb = points * traj * wt_bytes / 1e9
        print(f"  waiting times: {size_gb:.3g} GB stored ({wt_bytes:.2f} B each); without them "
              f"(store_waiting_times: false) the file is ~{points * 600 / 1e6:.0f} MB")
        print(f"  merge: ~{size_gb * 1e3 / max(mb / t_lm, 1e-9) / 60:.3g} min at the measured copy rate "
              f"(bound by disk bandwidth on a real cluster)")
        facts.update(extrapolation_core_hours=core_h, extrapolation_wall_h=core_h / (nodes * cores),
                     extrapolation_waiting_times_GB=size_gb)
        extra = Table("Measured costs", ["quantity", "value"], ["", ".3g"])
        for key in ("overhead_per_unit_ms", "overhead_per_shard_ms", "merge_4_shards_ms", "speedup_2_workers",
                    "langevin_ns_per_step", "langevin_us_per_trajectory", "waiting_time_bytes",
                    "ragged_merge_MB_per_s", "extrapolation_core_hours", "extrapolation_waiting_times_GB"):
            extra.add(key, facts[key])
        tables.append(extra)
        record.write(args.json, tables, facts, notes=[
            "Extrapolation: 1e4 points x 1e6 trajectories at the measured per-trajectory cost "
            "(barrier 3 kT; cost grows ~e^(dU/kT) for higher barriers), 64 nodes x 32 cores, perfect scaling."])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
