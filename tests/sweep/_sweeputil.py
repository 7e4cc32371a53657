"""Helpers shared by the sweep tests: configs, CLI runner, bit-for-bit file comparison."""
from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from noisecontact.testing import config_yaml

from _clirun import cli  # noqa: F401  (re-exported for the sweep tests)

REPO = Path(__file__).resolve().parents[2]


def small(**overrides) -> str:
    """SMALL with some keys overridden (testing.config_yaml's keywords)."""
    kw = dict(name="small", load=[0.2, 0.4, 0.6, 0.8, 0.9], noise={"barrier_over_kT": [2, 5, 10, 20]},
              method=["kramers", "mfpt"], seed=7)
    return config_yaml(**{**kw, **overrides})


#: 5 loads x 4 noise values = 20 rows, kramers + mfpt: well under a second
SMALL = small()

#: 3 rows: fewer points than most shard counts tested
TINY = small(load=[0.5], noise={"barrier_over_kT": [3, 6, 9]})

#: a slower sweep for fault injection: 20 x 20 = 400 rows, run with --max-batch 1
SLOW = config_yaml(name="slow", load={"reduced": {"start": 0.1, "stop": 0.95, "num": 20}},
                   noise={"barrier_over_kT": {"start": 2, "stop": 20, "num": 20}}, method=["kramers", "mfpt"],
                   seed=11)

#: a tiny Langevin ensemble sweep (ragged waiting times, stochastic rows)
LANGEVIN = config_yaml(name="lv", load=[0.5, 0.8], noise={"barrier_over_kT": [2, 3]}, method=["langevin", "kramers"],
                       seed=3, langevin={"max_trajectories": 128, "batch_trajectories": 64, "lanes": 64,
                                         "target_rel_error": 0.3})

#: root attributes that legitimately differ between an unsharded run and a merge
VOLATILE_ATTRS = {"created", "merged_from", "shard", "shard_index", "shard_count",
                  "shard_assignment_sha256", "merge_allow_partial", "n_missing"}


class _Result:
    def __init__(self, returncode, stdout, stderr):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


def cli_inproc(args, cwd, capsys, monkeypatch):
    """The CLI in this process (fast): same exit codes and messages as the console script."""
    from noisecontact.cli import main

    monkeypatch.chdir(cwd)
    monkeypatch.delenv("NOISECONTACT_DEBUG", raising=False)
    capsys.readouterr()
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return _Result(code, out.out, out.err)


def one_line_error(r) -> str:
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr
    return lines[0]


def _items(h5):
    out = {}

    def visit(name, obj):
        if name.split("/")[0] in ("shard", "merge"):
            return
        out[name] = obj

    h5.visititems(visit)
    return out


#: columns that measure the run, not the physics (wall-clock seconds): never reproducible
TIMING_COLUMNS = {"wall_time"}


def assert_same_results(a_path, b_path):
    """Every dataset (grid, results, ragged) equal bit for bit, same dtype and shape, same
    dataset/group attributes; root attributes equal except the documented volatile ones."""
    with h5py.File(a_path, "r") as a, h5py.File(b_path, "r") as b:
        ia, ib = _items(a), _items(b)
        assert sorted(ia) == sorted(ib), set(ia) ^ set(ib)
        for name, x in ia.items():
            y = ib[name]
            assert type(x) is type(y), name
            if isinstance(x, h5py.Dataset):
                if name.startswith("results/") and name.rsplit("/", 1)[-1] in TIMING_COLUMNS:
                    assert x.dtype == y.dtype and x.shape == y.shape, name
                    continue
                assert x.dtype == y.dtype, (name, x.dtype, y.dtype)
                assert x.shape == y.shape, name
                assert x[...].tobytes() == y[...].tobytes(), f"{name} differs"
            xa = {k: _norm(v) for k, v in x.attrs.items()}
            ya = {k: _norm(v) for k, v in y.attrs.items()}
            assert xa == ya, name
        ra = {k: _norm(v) for k, v in a.attrs.items() if k not in VOLATILE_ATTRS}
        rb = {k: _norm(v) for k, v in b.attrs.items() if k not in VOLATILE_ATTRS}
        assert ra == rb
        ga = {k: _norm(v) for k, v in a["results"].attrs.items()}
        assert ga == {k: _norm(v) for k, v in b["results"].attrs.items()}


def _norm(v):
    if isinstance(v, np.ndarray):
        return ("arr", v.dtype.str, v.tobytes()) if v.dtype.kind not in "OS" else tuple(_norm(x) for x in v)
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.generic):
        return v.item()
    return v
