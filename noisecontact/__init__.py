"""noisecontact: noise-activated rupture of soft adhesive contacts (Chaudhury & Goohpattader).

Public API (re-exported explicitly; everything else is internal):
"""
from ._version import __version__  # noqa: E402

from .config import Config, load_config, parse_config  # noqa: E402
from .contact import Cone, FlatPunch, Landscape, Sphere  # noqa: E402
from .errors import ConfigError, InputError  # noqa: E402
from .methods import Method, MethodResult, TaskRows, get_method, known_methods  # noqa: E402
from .store import read_results  # noqa: E402
from .sweep.run import run_sweep  # noqa: E402

__all__ = ["__version__", "Config", "load_config", "parse_config", "Landscape", "Sphere",
           "FlatPunch", "Cone", "ConfigError", "InputError", "Method", "MethodResult", "TaskRows",
           "get_method", "known_methods", "read_results", "run_sweep"]
