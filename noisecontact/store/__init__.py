"""The store: the HDF5 results contract and the crash-safe journal behind it.

    layout.py   the file layout, `write_results` (the one function that writes a results
                file, for runs, resumes and merges alike), paths and atomic publishing
    journal.py  the crash-safe journal of committed work units (`<out>.partial.d/`)
    writer.py   `ResultsWriter`: commits a sweep's rows to the journal, assembles the file
    reader.py   `open_results_file`, `read_results`, `read_ragged`
    merge.py    `merge_parts`: the shards of one sweep -> one results file
    fits.py     collapse fits saved into a results file (`save_fit`, `saved_fits`, `read_saved_fit`)

The store imports nothing from `sweep`: the sweep decides what to compute and hands the
rows to the store.
"""
from .journal import CorruptRecord, Journal
from .layout import (FORMAT, FORMAT_VERSION, MethodData, base_attrs, has_partial, journal_path,
                     merge_column_dtype, partial_path, publish, write_results)
from .merge import merge_parts
from .reader import (Results, decode_attr, describe_rows, journal_summary, open_results_file, read_ragged,
                     read_results)
from .writer import ResultsWriter

__all__ = ["FORMAT", "FORMAT_VERSION", "CorruptRecord", "Journal", "MethodData", "Results", "ResultsWriter",
           "base_attrs", "decode_attr", "describe_rows", "has_partial", "journal_path", "journal_summary", "merge_column_dtype",
           "merge_parts", "open_results_file", "partial_path", "publish", "read_ragged", "read_results",
           "write_results"]
