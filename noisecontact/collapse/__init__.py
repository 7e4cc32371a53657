"""Collapse fits of rate tables.

The laws (`models`), the tables (`data`), and the fit by job: `problem` (points,
weights, coordinates), `start` (staged start), `solve` (global least squares),
`uncertainty` (covariance, bootstrap, profiles), `result` (FitResult and its JSON),
`fitting` (`fit`, which runs them), `compare` (variants ranked by AIC) and `saved`
(fits stored in a results file).
"""
from .compare import compare, compare_to_dict, standard_variants
from .data import RateTable, load_table
from .fitting import fit
from .models import COLLAPSE_MODELS, ModelSpec
from .problem import CollapseProblem, prepare_problem
from .result import FitResult
from ..store.fits import read_saved_fit, save_fit, saved_fits

__all__ = ["RateTable", "load_table", "ModelSpec", "COLLAPSE_MODELS", "CollapseProblem", "prepare_problem", "fit",
           "FitResult", "compare", "compare_to_dict", "standard_variants", "save_fit", "saved_fits", "read_saved_fit"]
