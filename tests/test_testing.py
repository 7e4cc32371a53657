"""The test helpers themselves: what the builders write parses back to the values given."""
import math

import yaml
from hypothesis import given
from hypothesis import strategies as st

from noisecontact.testing import SPHERE, Verbatim, build_config, config_yaml, flow


@given(st.floats(allow_nan=False))
def test_every_float_reads_back_as_the_same_float(x):
    # PyYAML (YAML 1.1) reads 1e-05 as a string: the writer must add the dot and the sign
    back = yaml.safe_load(f"v: {flow(x)}")["v"]
    assert isinstance(back, float) and (back == x or (math.isinf(x) and back == x))
    assert math.copysign(1, back) == math.copysign(1, x)


def test_flow_of_containers_none_and_verbatim():
    assert flow({"a": [1, 2.5, True], "b": None, "c": "x"}) == "{a: [1, 2.5, true], c: x}"
    assert flow(Verbatim("{k: [1e-3]}")) == "{k: [1e-3]}"


def test_default_config_is_the_papers_sphere():
    cfg = build_config()
    ls = cfg.setup.landscape
    assert (ls.R, ls.E_star, ls.W) == (SPHERE["R"], SPHERE["E_star"], SPHERE["W"])
    assert (cfg.setup.m, cfg.setup.tau_L) == (4.2e-9, 0.01)
    assert list(cfg.grid().reduced_load) == [0.5]


def test_overrides_replace_and_drop_keys():
    raw = yaml.safe_load(config_yaml("flat", contact={"W": 0.02, "punch_radius": None}, particle={"tau_L": 1e-3},
                                     load={"newton": [-1.0e-6]}, method="mfpt", seed=4, absorb_at=0.7))
    assert raw["contact"] == {"geometry": "flat", "E_star": 1.0e6, "W": 0.02}
    assert raw["particle"] == {"m": 4.2e-9, "tau_L": 1e-3}
    assert raw["sweep"]["load"] == {"newton": [-1.0e-6]}
    assert (raw["method"], raw["seed"], raw["absorb_at"]) == ("mfpt", 4, 0.7)
