"""Fault injection: kill -9 and SIGTERM/SIGINT at random moments, then --resume.

Invariants asserted (never timings): after every kill the journal holds only verifiable
records, no row twice, and everything committed before the kill is still there; a stop
signal exits 75 having committed exactly what its message says; the resumed file is
bit-identical to an uninterrupted run.  The sweep is made slow enough to be killed
midway by many rows and tiny work units (--max-batch 1: 800 units); kill moments are
random numbers of committed units plus a few random milliseconds, so they land mid-run
on fast and slow machines alike.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from _sweeputil import SLOW, assert_same_results, cli

from noisecontact.config import parse_config
from noisecontact.store import journal_path
from noisecontact.store.journal import CorruptRecord, Journal


def _start(cwd, workers, extra=()):
    env = dict(os.environ)
    env.pop("NOISECONTACT_DEBUG", None)
    return subprocess.Popen([sys.executable, "-m", "noisecontact.cli", "sweep", "c.yaml", "-o", "out.h5",
                             "--max-batch", "1", "--workers", str(workers), "--resume", *extra],
                            cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def _journal_rows(out, sha):
    """method -> sorted committed rows; asserts every record verifies and no row is twice."""
    j = Journal(journal_path(out))
    if not j.units.exists():
        return {}
    rows: dict[str, list] = {}
    for p in j.record_paths():
        try:
            meta, npz = j.load(p, sha, lazy=False)
        except CorruptRecord as exc:  # pragma: no cover - the failure this test exists for
            raise AssertionError(f"{p.name}: {exc}") from None
        rows.setdefault(meta["method"], []).extend(npz["index"].tolist())
    assert not list(j.units.glob("*.corrupt"))
    for m, r in rows.items():
        assert len(r) == len(set(r)), f"{m}: a row committed twice"
    return {m: sorted(r) for m, r in rows.items()}


def _n_records(out):
    d = journal_path(out) / "units"
    return len(list(d.glob("*.npz"))) if d.exists() else 0


def _wait_for_records(proc, out, n, timeout=60.0):
    t0 = time.monotonic()
    while proc.poll() is None and _n_records(out) < n and time.monotonic() - t0 < timeout:
        time.sleep(0.01)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    (d / "c.yaml").write_text(SLOW)
    r = cli(["sweep", "c.yaml", "-o", "ref.h5", "--quiet", "--workers", "1"], d)
    assert r.returncode == 0, r.stderr
    return d / "ref.h5"


@pytest.fixture
def setup(tmp_path, reference):
    (tmp_path / "c.yaml").write_text(SLOW)
    (tmp_path / "ref.h5").symlink_to(reference)
    return tmp_path, parse_config(SLOW).sha256


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_kill9_at_random_moments_then_resume(setup, workers):
    tmp, sha = setup
    out = tmp / "out.h5"
    rng = np.random.default_rng(20261212 + workers)
    before: dict = {}
    killed_midway = 0
    for k in range(4):
        proc = _start(tmp, workers)
        if k == 0:
            time.sleep(rng.uniform(0.0, 1.0))  # anywhere from start-up on
        else:
            # a random moment measured in committed units (not seconds), plus a few ms
            _wait_for_records(proc, out, _n_records(out) + int(rng.integers(1, 40)))
            time.sleep(rng.uniform(0.0, 0.02))
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)  # the whole job: parent and workers
            killed_midway += 1
        proc.communicate(timeout=60)
        if out.exists():
            break
        after = _journal_rows(out, sha)
        for m, rows in before.items():  # nothing committed is ever lost
            assert set(rows) <= set(after.get(m, [])), m
        before = after
    assert killed_midway >= 3
    assert sum(len(r) for r in before.values()) > 0  # some work survived the kills
    # finish in big units (a resume may split the rest differently: rows are pure)
    r = cli(["sweep", "c.yaml", "-o", "out.h5", "--resume"], tmp)
    assert r.returncode == 0, r.stderr
    assert_same_results(tmp / "ref.h5", out)
    assert not journal_path(out).exists() and not (tmp / "out.h5.partial").exists()


@pytest.mark.slow
@pytest.mark.parametrize("sig,group,workers", [
    (signal.SIGTERM, False, 1),  # `kill PID`
    (signal.SIGTERM, True, 2),  # SLURM: SIGTERM to every process of the job
    (signal.SIGINT, True, 2),  # Ctrl-C in a terminal
])
def test_stop_signal_commits_and_exits_75_then_resume(setup, sig, group, workers):
    tmp, sha = setup
    out = tmp / "out.h5"
    rng = np.random.default_rng(int(sig) * 10 + workers)
    stops = 0
    for _ in range(2):
        proc = _start(tmp, workers)
        _wait_for_records(proc, out, _n_records(out) + int(rng.integers(2, 40)))
        time.sleep(rng.uniform(0.0, 0.02))
        if proc.poll() is not None:
            break
        (os.killpg if group else os.kill)(proc.pid, sig)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 75, err
        assert "stopped after committing" in err or "interrupted after committing" in err, err
        committed = int(err.split("committing ")[1].split(" of ")[0])
        rows = _journal_rows(out, sha)
        assert sum(len(r) for r in rows.values()) == committed  # exactly what it reported
        stops += 1
    assert stops >= 1
    # finish in big units (a resume may split the rest differently: rows are pure)
    r = cli(["sweep", "c.yaml", "-o", "out.h5", "--resume"], tmp)
    assert r.returncode == 0, r.stderr
    assert "resuming" in r.stderr
    assert_same_results(tmp / "ref.h5", out)
