import pytest

from noisecontact.config import parse_config
from noisecontact import testing
from noisecontact.testing import Verbatim


def rolling_text(*, wavelength=1.0e-6, U_b=1.0e-18, m=1.0e-3, tau_L=1.0, mu=1.4, bias="reduced: [0.5]",
                 noise="barrier_over_kT: [2.0]", method="[drift_exact]", extra=""):
    """A small rolling config; bias and noise are the YAML text inside their braces."""
    rolling = {"wavelength": wavelength, "U_b": U_b, "m": m, "tau_L": tau_L, "inertia_factor": mu}
    return testing.rolling_yaml(rolling=rolling, bias=Verbatim("{" + bias + "}"), noise=Verbatim("{" + noise + "}"),
                                method=Verbatim(method), seed=7) + extra


#: the value of each fibril geometry's size key
_SIZES = {"R": 100.0e-6, "punch_radius": 20.0e-6, "beta_deg": 20.0}


def fibril_text(*, geometry="sphere: R", single="kramers", count=100, load="[0.5]",
                noise="barrier_over_kT: [10.0]", method="[fibrils_meanfield]", extra="", W=0.04):
    """A small fibril config; `extra` is YAML text appended inside the fibrils: braces."""
    geo, key = geometry.split(": ")
    fibrils = Verbatim(f"{{single_rate: {single}, count: {count}{extra}}}")
    return testing.fibrils_yaml(geo, contact={"W": W, key: _SIZES[key]}, fibrils=fibrils,
                                load=Verbatim(f"{{reduced: {load}}}"), noise=Verbatim("{" + noise + "}"),
                                method=Verbatim(method), seed=11)


@pytest.fixture
def parse():
    return parse_config


@pytest.fixture
def rolling_cfg():
    """rolling_cfg(**kw) -> parsed Config of a small rolling system."""
    return lambda **kw: parse_config(rolling_text(**kw))


@pytest.fixture
def fibril_cfg():
    """fibril_cfg(**kw) -> parsed Config of a small fibril system."""
    return lambda **kw: parse_config(fibril_text(**kw))


@pytest.fixture
def rolling_yaml():
    return rolling_text


@pytest.fixture
def fibril_yaml():
    return fibril_text
