"""`noisecontact merge PARTS... -o ALL.h5`: combine the shards of a sweep into one file
(the library does it: `store.merge.merge_parts`; this module parses, calls and prints)."""
from __future__ import annotations

import click

from .store import describe_rows, merge_parts
from .sweep.shard import shard_owners


@click.command(short_help="Combine the shard files of one sweep into one results file.",
               epilog="""Examples:

\b
  noisecontact merge big.shard-*-of-10.h5 -o big.h5
  noisecontact merge parts/*.h5 -o big.h5 --allow-partial --overwrite --quiet
""")
@click.argument("parts", metavar="PARTS...", nargs=-1, required=True, type=click.Path(dir_okay=True))
@click.option("-o", "--output", "output", required=True, type=click.Path(dir_okay=False),
              help="Merged results file (HDF5).")
@click.option("--allow-partial", is_flag=True,
              help="Merge even if rows are missing (listed on stderr and recorded in the file).")
@click.option("--overwrite", is_flag=True, help="Replace an existing output file.")
@click.option("--quiet", is_flag=True, help="No summary line.")
def merge(parts, output, allow_partial, overwrite, quiet):
    """Combine the shard files of one sweep (from `sweep --shard I/N`) into one results file.

    Refuses parts of different configs, seeds or code versions, duplicate rows, and
    missing rows (listed; exit 2) unless --allow-partial.
    """
    summary = merge_parts(parts, output, allow_partial=allow_partial, overwrite=overwrite,
                          shard_owners=shard_owners)
    if summary["missing"]:
        click.echo(f"warning: {len(summary['missing'])} rows missing, merged anyway (--allow-partial): "
                   f"{describe_rows(summary['missing'])}", err=True)
    if not quiet:
        click.echo(f"merged {summary['parts']} parts ({summary['rows']} rows, methods: "
                   f"{', '.join(summary['methods'])}) into {output}", err=True)
