"""Command line: thin wrappers that parse, call the library and report.

Exit codes: 0 success, 1 runtime failure, 2 bad input (one line on stderr, no traceback,
no result file created or touched).  Set NOISECONTACT_DEBUG=1 for tracebacks.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import click
import numpy as np

from ._version import __version__, build_label
from .cli_collapse import collapse, landscape, plot
from .cli_events import fit_events_command
from .cli_export import export
from .cli_merge import merge
from .store.fits import saved_fits
from .errors import InputError, Interrupted, RunError

EXIT_OK, EXIT_FAILURE, EXIT_INPUT = 0, 1, 2
#: exit code of a sweep stopped by SIGTERM/SIGINT after committing its finished rows
EXIT_INTERRUPTED = 75


def _fail_input(message: str):
    raise InputError(message)


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100},
             epilog="""Examples:

\b
  noisecontact sweep configs/quickstart.yaml --dry-run
  noisecontact sweep configs/quickstart.yaml         # -> quickstart.h5
  noisecontact info quickstart.h5
  noisecontact COMMAND --help                        # options and examples of one command
""")
@click.version_option(__version__, prog_name="noisecontact")
def cli():
    """Noise-activated rupture of soft adhesive contacts: batch sweeps of escape rates."""


# ----------------------------------------------------------------------------------
@cli.command(short_help="Run the sweep of a YAML config and write its rates to an HDF5 file.",
             epilog="""Examples:

\b
  noisecontact sweep configs/quickstart.yaml --dry-run      # grid, methods, cost; writes nothing
  noisecontact sweep configs/quickstart.yaml                # -> ./quickstart.h5
  noisecontact sweep big.yaml -o runs/big.h5 --workers 8 --max-batch 64
  noisecontact sweep big.yaml --resume                      # continue after a kill or SIGTERM
  noisecontact sweep big.yaml --shard 3/10                  # -> big.shard-3-of-10.h5
""")
@click.argument("config_path", metavar="CONFIG", type=click.Path())
@click.option("-o", "--output", "output", type=click.Path(),
              help="Results file (HDF5). Default: the config file's stem + .h5 (configs/x.yaml -> x.h5; "
                   "x.shard-I-of-N.h5 with --shard I/N) in the current folder.")
@click.option("--overwrite", is_flag=True, help="Replace an existing results file (and discard unfinished work).")
@click.option("--resume", is_flag=True,
              help="Continue an interrupted run of the same config/seed/shard from its journal "
                   "(<output>.partial.d); starts fresh if there is none; exits 0 if OUTPUT is already complete.")
@click.option("--shard", "shard_text", metavar="I/N|slurm", default=None,
              help="Compute only shard I of N (0 <= I < N; cost-balanced, deterministic); 'slurm' reads "
                   "SLURM_ARRAY_TASK_ID/COUNT/MIN. Combine the parts with `noisecontact merge`.")
@click.option("--max-batch", type=click.IntRange(min=1), default=None,
              help="At most this many rows per work unit (commit granularity: a kill loses less).")
@click.option("--dry-run", is_flag=True, help="Print the grid, methods and cost estimate; write nothing.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Worker processes (default: all cores).")
@click.option("--quiet", is_flag=True, help="No progress output.")
def sweep(config_path, output, overwrite, resume, shard_text, max_batch, dry_run, workers, quiet):
    """Run the sweep described by CONFIG (YAML) and write rates to an HDF5 file.

    SIGTERM, SIGINT (Ctrl-C) and SIGUSR1 (SLURM's warning signal with --signal=USR1) stop the
    sweep after committing its finished work to the journal <output>.partial.d; rerun with
    --resume to continue.

    Exit codes: 0 done, 2 bad input (one line naming the key and its allowed range; nothing
    written), 75 stopped by SIGTERM/SIGINT/SIGUSR1 after committing finished work (rerun with
    --resume), 1 rows that failed at runtime (the file is written with status = error for
    them, the rest complete) or another failure (committed work stays in the journal).
    """
    from .config import load_config
    from .methods.dispatch import method_dry_run_lines
    from .sweep.run import check_output, plan, run_sweep
    from .sweep.executors import default_workers
    from .sweep.shard import parse_shard
    from .store import describe_rows

    if resume and overwrite:
        _fail_input("--resume and --overwrite contradict each other; pick one")
    config = load_config(config_path)
    shard = parse_shard(shard_text) if shard_text is not None else None
    if output:
        out = Path(output)
    elif shard is not None and shard.count > 1:
        out = Path(f"{Path(config_path).stem}.shard-{shard.index}-of-{shard.count}.h5")
    else:
        out = Path(Path(config_path).stem + ".h5")
    if dry_run:
        grid = config.grid()
        setup = config.setup
        click.echo(f"config   {config_path}  (name: {config.name or '-'}, system: {config.system}, seed: {config.seed})")
        counts = setup.grid_counts() if hasattr(setup, "grid_counts") else None
        if counts is None:
            n_load = len(set(np.round(grid.reduced_load, 15)))
            counts = {"loads": n_load, "noise values": len(grid) // max(n_load, 1)}
        click.echo(f"grid     {len(grid)} rows = " + " x ".join(f"{c} {name}" for name, c in counts.items()))
        click.echo(f"         P/Pc in [{grid.reduced_load.min():.6g}, {grid.reduced_load.max():.6g}], "
                   f"K in [{grid.K.min():.6g}, {grid.K.max():.6g}] m^2/s^3")
        if grid.loading_rate is not None:  # protocol: ramp (docs/ramps.md)
            click.echo(f"ramp     from P0/Pc = {setup.s0:.6g} toward Pc at loading rates in "
                       f"[{grid.loading_rate.min():.6g}, {grid.loading_rate.max():.6g}] N/s "
                       f"(x tau0/|Pc| in [{setup.reduced_rate(grid.loading_rate).min():.4g}, "
                       f"{setup.reduced_rate(grid.loading_rate).max():.4g}]); rate method {setup.rate_method}")
        if grid.tau_L is not None:
            d = np.asarray(setup.damping_values, dtype=float)
            key = "omega_b*tau_L" if setup.damping_kind == "omega_b_tau" else "tau_L (s)"
            click.echo(f"damping  sweep.damping.{setup.damping_kind}: {d.size} values, {key} in "
                       f"[{d.min():.6g}, {d.max():.6g}]; tau_L per row in [{grid.tau_L.min():.6g}, "
                       f"{grid.tau_L.max():.6g}] s")
        if hasattr(setup, "landscape"):
            ls = setup.landscape
            click.echo(f"geometry {ls.geometry}: Pc = {ls.critical_load:.6g} N, U_b = {ls.energy_scale:.6g} J, "
                       f"a2(0) = {ls.length_scale:.6g} m")
        w = workers or default_workers()
        total = 0.0
        steps = plan(config, shard)
        if shard is not None:
            click.echo(f"shard    {shard} ({shard.source}): {len(steps[0][1]) if steps else 0} of {len(grid)} rows")
        for method, rows, cost in steps:
            total += float(np.sum(cost))
            click.echo(f"method   {method.name:<18} {len(rows)} rows, est. {np.sum(cost):.3g} CPU-s"
                       f"  ({method.description})")
            for line in method_dry_run_lines(method, config, rows):
                click.echo(f"         {line}")
        click.echo(f"estimate {total:.3g} CPU-s, ~{total / w:.3g} s wall on {w} worker(s)")
        click.echo(f"output   {out} (not written: dry run)")
        return
    done = check_output(out, config, shard, overwrite=overwrite, resume=resume, config_path=config_path)
    if done is not None:
        if not quiet:
            click.echo(done, err=True)
        return
    report: dict = {}
    path = run_sweep(config, out, workers=workers, overwrite=overwrite, quiet=quiet, resume=resume,
                     shard=shard, max_batch=max_batch, report=report)
    if not quiet:
        click.echo(f"wrote {path}", err=True)
    failed = report.get("failed") or {}
    if failed:
        n = sum(len(r) for r in failed.values())
        which = "; ".join(f"{m}: rows {describe_rows(r)}" for m, r in failed.items())
        raise RunError(f"{n} of {report.get('n_target')} (method, row) results failed ({which}); they are stored "
                       f"with status = error and their reason in the error column of {path}, everything else "
                       "is complete")


# ----------------------------------------------------------------------------------
@cli.command(short_help="Print a readable summary of a results file.",
             epilog="""Example:

\b
  noisecontact info quickstart.h5
""")
@click.argument("path", metavar="FILE", type=click.Path())
def info(path):
    """Print a readable summary of a results file (or of an unfinished run: FILE.partial.d,
    or FILE while its journal exists: the rows committed so far)."""
    from .store import journal_summary, read_results

    if not Path(path).is_file() or Path(path).name.endswith(".partial.d"):
        summary = journal_summary(path)
        if summary is not None:
            _info_journal(path, summary)
            return
    res = read_results(path, allow_incomplete=True)
    a = res.attrs
    click.echo(f"file      {path}")
    click.echo(f"format    {a.get('format')} v{a.get('format_version')} (noisecontact {build_label(a)}), "
               f"created {a.get('created')}, {'complete' if a.get('complete') else 'INCOMPLETE'}")
    click.echo(f"config    name: {a.get('name') or '-'}, system: {a.get('system')}, seed: {a.get('seed')}, "
               f"sha256 {str(a.get('config_sha256'))[:12]}")
    if a.get("shard"):
        click.echo(f"shard     {a.get('shard')} of one sweep: combine the parts with `noisecontact merge`")
    consts = ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}" for k, v in res.constants.items())
    click.echo(f"constants {consts}")
    g = res.grid
    click.echo(f"grid      {len(g['K'])} rows; reduced load in [{g['reduced_load'].min():.6g}, "
               f"{g['reduced_load'].max():.6g}], K in [{g['K'].min():.6g}, {g['K'].max():.6g}] m^2/s^3")
    if "loading_rate" in g:  # protocol: ramp (docs/ramps.md): reduced_load is the start load
        click.echo(f"ramp      loading rates in [{g['loading_rate'].min():.6g}, {g['loading_rate'].max():.6g}] N/s "
                   f"from P0 = {res.grid_attrs.get('start_load', float('nan')):.6g} N toward Pc; "
                   f"ramp.rate_method {res.grid_attrs.get('rate_method', '?')}")
    if res.has_damping:
        shape = res.shape()
        click.echo(f"damping   axis sweep.damping.{res.grid_attrs.get('damping_key', '?')}: "
                   f"{' x '.join(f'{n} {k}' for k, n in shape.items())}; tau_L in "
                   f"[{g['tau_L'].min():.6g}, {g['tau_L'].max():.6g}] s")
    for m in res.methods:
        t = res.tables[m]
        done = t["done"].astype(bool)
        line = f"method    {m:<18} {int(done.sum())}/{done.size} rows done"
        if "status" in t:  # rows that raised alone: stored, counted as done, but carry no rate
            failed = t["status"] == b"error"
            if failed.any():
                line += f" ({int(failed.sum())} failed: status = error, reason in the error column)"
                done = done & ~failed
        if "log_rate" in t and done.any():
            lr = t["log_rate"][done]
            line += f"; ln(rate/s^-1) in [{lr.min():.4g}, {lr.max():.4g}]"
        if "mean_rupture_load" in t and done.any():
            mr = t["mean_rupture_load"][done]
            line += f"; mean rupture load in [{mr.min():.4g}, {mr.max():.4g}] N"
        if "damping_ratio" in t and done.any():
            line += f"; omega_b*tau_L in [{t['damping_ratio'][done].min():.3g}, {t['damping_ratio'][done].max():.3g}]"
        click.echo(line)
    for line in saved_fits(path):
        click.echo(line)
    from .events.save import saved_event_fits

    for line in saved_event_fits(path):
        click.echo(line)
    for w in res.warnings:
        click.echo(f"warning   {w}")


def _info_journal(path, s: dict) -> None:
    """`info` on an unfinished run: what its journal holds (read-only, no lock taken)."""
    h = s["header"]
    click.echo(f"file      {path}")
    click.echo(f"journal   {s['journal']}: UNFINISHED run (noisecontact {build_label(h)}, "
               f"started {h.get('created')}); {s['records']} committed work units")
    click.echo(f"config    seed: {h.get('seed')}, sha256 {str(h.get('config_sha256'))[:12]}"
               + (f", shard {h.get('shard')}" if h.get("shard") else ""))
    owned = int(h.get("n_owned", s["n_rows"]) or 0)
    click.echo(f"grid      {s['n_rows']} rows" + (f" ({owned} owned by this shard)" if owned != s["n_rows"] else ""))
    for m in s["methods"]:
        click.echo(f"method    {m:<18} {s['rows_done'][m]}/{owned} rows committed")
    for bad in s["corrupt"]:
        click.echo(f"warning   unverifiable record {bad} (its rows are recomputed on --resume)")
    click.echo("finish it with `noisecontact sweep CONFIG -o <output> --resume`")


# the commands of the other CLI modules (they always ship: a failing import is a real error)
cli.add_command(collapse)
cli.add_command(plot)
cli.add_command(landscape)
cli.add_command(merge)
cli.add_command(export)
cli.add_command(fit_events_command)


def main(argv=None) -> int:
    """Entry point: maps exceptions to exit codes and one-line messages."""
    try:
        cli.main(args=argv, prog_name="noisecontact", standalone_mode=False)
        return EXIT_OK
    except click.exceptions.Exit as exc:
        return exc.exit_code
    except click.ClickException as exc:
        exc.show()
        return EXIT_INPUT
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        return EXIT_FAILURE
    except InputError as exc:
        click.echo(f"error: {exc}", err=True)
        return EXIT_INPUT
    except Interrupted as exc:
        click.echo(f"interrupted: {exc}", err=True)
        return EXIT_INTERRUPTED
    except RunError as exc:  # a runtime failure with a complete message (committed work kept)
        if os.environ.get("NOISECONTACT_DEBUG"):
            raise
        click.echo(f"error: {exc}", err=True)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        click.echo("interrupted", err=True)
        return 130
    except Exception as exc:  # runtime failure: one line unless debugging
        if os.environ.get("NOISECONTACT_DEBUG"):
            raise
        click.echo(f"error: {type(exc).__name__}: {exc} (set NOISECONTACT_DEBUG=1 for a traceback)", err=True)
        return EXIT_FAILURE


def entry() -> None:  # console script
    sys.exit(main())


if __name__ == "__main__":  # pragma: no cover
    entry()
