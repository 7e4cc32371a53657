"""The langevin: section: defaults, validation with key paths, CLI exit code 2."""
import subprocess
import sys

import pytest

from noisecontact import ConfigError
from noisecontact.langevin.options import LangevinOptions, parse_langevin
from noisecontact.testing import config_yaml


def test_defaults():
    o = parse_langevin(None)
    assert o == LangevinOptions()
    assert o.model == "overdamped" and o.scheme == "heun" and o.dt is None and o.max_bias == 0.005
    assert o.interpretation == "stratonovich" and o.crossing_correction


@pytest.mark.parametrize("raw, key, text", [
    ({"modle": "overdamped"}, "langevin.modle", "did you mean 'model'"),
    ({"model": "brownian"}, "langevin.model", "not one of"),
    ({"dt": -1}, "langevin.dt", "out of range"),
    ({"dt": "fast"}, "langevin.dt", "expected a number"),
    ({"max_bias": 0.5}, "langevin.max_bias", "out of range"),
    ({"target_rel_error": 0}, "langevin.target_rel_error", "out of range"),
    ({"lanes": 100}, "langevin.lanes", "power of two"),
    ({"max_trajectories": 0}, "langevin.max_trajectories", "out of range"),
    ({"interpretation": "ito"}, "langevin.interpretation", "only to model contact_overdamped"),
    ({"store_waiting_times": "yes"}, "langevin.store_waiting_times", "true or false"),
])
def test_bad_values_name_their_key(raw, key, text):
    with pytest.raises(ConfigError) as exc:
        parse_langevin(raw, "langevin")
    assert str(exc.value).startswith(key) and text in str(exc.value)


def test_explicit_values():
    o = parse_langevin({"dt": 1e-6, "t_max": "auto", "model": "contact_overdamped",
                        "interpretation": "ito", "max_wall_s": 5})
    assert o.dt == 1e-6 and o.t_max is None and o.max_wall_s == 5.0


def test_cli_exits_2_on_bad_section(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(config_yaml(load=[0.5], noise={"barrier_over_kT": [4]}, method="langevin", langevin={"lanes": 3}))
    p = subprocess.run([sys.executable, "-m", "noisecontact.cli", "sweep", str(cfg), "-o", str(tmp_path / "o.h5")],
                       capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    assert "langevin.lanes" in p.stderr and len(p.stderr.strip().splitlines()) == 1
