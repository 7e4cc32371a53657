"""The methods room: what a method is (`base`) and the one table of them (`table`).

Adapters (`run(config, rows) -> MethodResult`) sit beside the table, one module per
family; the physics they call lives in `rates/` and `langevin/`.
"""
from ..rows import TaskRows
from .base import COMMON_COLUMNS, Method, MethodResult, stack_row_values
from .table import METHODS, get_method, known_methods

__all__ = ["COMMON_COLUMNS", "METHODS", "Method", "MethodResult", "TaskRows", "get_method",
           "known_methods", "stack_row_values"]
