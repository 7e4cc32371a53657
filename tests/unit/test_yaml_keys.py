"""A key given twice in the config YAML is an error naming the key and both lines
(plain yaml.safe_load silently keeps the last value)."""
import textwrap

import pytest
from _clirun import cli

from noisecontact import ConfigError, parse_config
from noisecontact.readers import load_yaml

GOOD = textwrap.dedent("""\
    name: dup
    contact: {geometry: sphere, E_star: 1.0e6, W: 0.04, R: 100.0e-6}
    particle: {m: 4.2e-9, tau_L: 0.01}
    sweep:
      load: {reduced: [0.5]}
      noise: {barrier_over_kT: [5]}
    method: kramers
    seed: 1
    """)


def test_top_level_duplicate_names_key_and_both_lines():
    with pytest.raises(ConfigError) as e:
        parse_config(GOOD + "seed: 2\n")
    assert str(e.value) == "seed: given twice (lines 8 and 9); keep one"


def test_nested_duplicate_names_its_path():
    text = GOOD.replace("  noise: {barrier_over_kT: [5]}\n", "  noise: {barrier_over_kT: [5]}\n  load: {reduced: [0.6]}\n")
    with pytest.raises(ConfigError) as e:
        parse_config(text)
    assert str(e.value) == "sweep.load: given twice (lines 5 and 7); keep one"


def test_flow_mapping_and_list_items_are_checked():
    with pytest.raises(ConfigError, match=r"^particle\.m: given twice \(lines 3 and 3\)"):
        parse_config(GOOD.replace("{m: 4.2e-9, tau_L: 0.01}", "{m: 4.2e-9, tau_L: 0.01, m: 1.0e-9}"))
    with pytest.raises(ConfigError, match=r"^a\[1\]\.b: given twice \(lines 3 and 4\)"):
        load_yaml("a:\n  - {b: 1}\n  - b: 2\n    b: 3\n")


def test_same_key_in_different_mappings_and_merge_keys_are_fine():
    assert load_yaml("a: {x: 1}\nb: {x: 2}\n") == {"a": {"x": 1}, "b": {"x": 2}}
    assert load_yaml("base: &b {x: 1, y: 2}\nc:\n  <<: *b\n  x: 3\n") == {"base": {"x": 1, "y": 2},
                                                                          "c": {"x": 3, "y": 2}}
    assert parse_config(GOOD).seed == 1


def test_malformed_yaml_still_names_the_line():
    with pytest.raises(ConfigError, match="malformed YAML at line 2"):
        load_yaml("a: [1\n")


def test_cli_exit_2_one_line_no_file(tmp_path):
    (tmp_path / "c.yaml").write_text(GOOD + "method: mfpt\n")
    r = cli(["sweep", "c.yaml", "-o", "out.h5"], tmp_path, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert lines == ["error: method: given twice (lines 7 and 9); keep one"]
    assert not (tmp_path / "out.h5").exists()
