import textwrap

import pytest

from noisecontact.config import parse_config


def rolling_text(*, wavelength=1.0e-6, U_b=1.0e-18, m=1.0e-3, tau_L=1.0, mu=1.4, bias="reduced: [0.5]",
                 noise="barrier_over_kT: [2.0]", method="[drift_exact]", extra=""):
    return textwrap.dedent(f"""
        system: rolling
        rolling: {{wavelength: {wavelength}, U_b: {U_b}, m: {m}, tau_L: {tau_L}, inertia_factor: {mu}}}
        sweep:
          bias: {{{bias}}}
          noise: {{{noise}}}
        method: {method}
        seed: 7
        """) + extra


def fibril_text(*, geometry="sphere: R", single="kramers", count=100, load="[0.5]",
                noise="barrier_over_kT: [10.0]", method="[fibrils_meanfield]", extra="", W=0.04):
    geo, key = geometry.split(": ")
    value = {"R": "100.0e-6", "punch_radius": "20.0e-6", "beta_deg": "20.0"}[key]
    return textwrap.dedent(f"""
        system: fibrils
        contact: {{geometry: {geo}, E_star: 1.0e6, W: {W}, {key}: {value}}}
        particle: {{m: 4.2e-9, tau_L: 0.01}}
        fibrils: {{single_rate: {single}, count: {count}{extra}}}
        sweep:
          load: {{reduced: {load}}}
          noise: {{{noise}}}
        method: {method}
        seed: 11
        """)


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
