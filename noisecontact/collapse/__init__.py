"""Collapse fits of rate tables: the laws (models), tables (data) and fitting (fit)."""
from .data import RateTable, load_table
from .fit import FitResult, compare, fit, standard_variants
from .models import MODELS, ModelSpec

__all__ = ["RateTable", "load_table", "FitResult", "fit", "compare", "standard_variants", "ModelSpec", "MODELS"]
