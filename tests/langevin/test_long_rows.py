"""Long rows in a real sweep process: stop signals are honoured within a second or two
(serial and pool mode, also with a kernel call that would never end on its own), the
finished part of a stopped row is checkpointed, and --resume ends bit-identical to an
uninterrupted run.  Subprocesses, because a real signal to a real process is the point.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import h5py
import pytest

from noisecontact import rowstate
from noisecontact.config import parse_config
from noisecontact.langevin import ensemble
from noisecontact.sweep.executors import SerialPool
from noisecontact.sweep.run import run_sweep
from noisecontact.testing import config_yaml, build_config

#: one overdamped row of several seconds (~15600 events at 5 kT: 7e8 steps, ~7 s on a quiet
#: core at 110 M steps/s; at target 0.02 it finished in 1.1 s, before its first periodic
#: checkpoint at ~2 s, once the machine was quiet)
ONE_ROW = config_yaml(name="long", load=[0.5], noise={"barrier_over_kT": [5]}, method=["langevin"], seed=3,
                      langevin={"target_rel_error": 0.008, "batch_trajectories": 1024})
#: rows whose kernel calls would never return without a step budget (dt = 1e-12 s)
ENDLESS = config_yaml(name="endless", load=[0.5], noise={"barrier_over_kT": [4, 5]}, method=["langevin"], seed=3,
                      langevin={"dt": 1e-12})


def _start(cwd, workers, *extra):
    env = dict(os.environ)
    env.pop("NOISECONTACT_DEBUG", None)
    return subprocess.Popen([sys.executable, "-m", "noisecontact.cli", "sweep", "c.yaml", "-o", "out.h5",
                             "--workers", str(workers), "--resume", *extra], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_for(pred, proc, timeout=60.0):
    t0 = time.monotonic()
    while not pred() and proc.poll() is None and time.monotonic() - t0 < timeout:
        time.sleep(0.02)
    assert pred(), proc.communicate(timeout=30)


def _checkpoints(d):
    return list((d / "out.h5.partial.d" / "rows").glob("*.npz"))


def _stop(proc, sig, group):
    t0 = time.monotonic()
    (os.killpg if group else os.kill)(proc.pid, sig)
    _, err = proc.communicate(timeout=30)
    return time.monotonic() - t0, err


def _datasets(path):
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda n, o: out.__setitem__(n, o[...].tobytes()) if isinstance(o, h5py.Dataset)
                     and not n.endswith("wall_time") else None)
    return out


def test_sigterm_mid_row_serial_checkpoints_then_resume_is_bit_identical(tmp_path):
    (tmp_path / "c.yaml").write_text(ONE_ROW)
    proc = _start(tmp_path, 1, "--quiet")
    _wait_for(lambda: _checkpoints(tmp_path), proc)  # the row's first periodic checkpoint (~2 s in)
    took, err = _stop(proc, signal.SIGTERM, group=False)
    assert proc.returncode == 75, err
    assert took < 5.0, took  # at the next kernel return (~0.2 s, longer on a loaded machine), not the batch's end
    assert "stopped after committing 0 of 1" in err
    assert len(_checkpoints(tmp_path)) == 1
    r = subprocess.run([sys.executable, "-m", "noisecontact.cli", "sweep", "c.yaml", "-o", "out.h5", "--resume",
                        "--workers", "1"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "done: 1 rows x 1 method(s)" in r.stderr  # the summary line
    assert not (tmp_path / "out.h5.partial.d").exists()
    ref = run_sweep(parse_config(ONE_ROW), tmp_path / "ref.h5", pool=SerialPool(), quiet=True, handle_signals=False)
    a, b = _datasets(ref), _datasets(tmp_path / "out.h5")
    assert a.keys() == b.keys() and "waiting_times/langevin/0" in a
    assert [k for k in a if a[k] != b[k]] == []


@pytest.mark.parametrize("workers,sig", [(1, signal.SIGINT), (2, signal.SIGTERM), (2, signal.SIGUSR1)])
def test_stop_signal_inside_an_endless_kernel_call_exits_75_at_once(tmp_path, workers, sig):
    (tmp_path / "c.yaml").write_text(ENDLESS)
    proc = _start(tmp_path, workers, "--quiet")
    _wait_for(lambda: (tmp_path / "out.h5.partial.d").exists(), proc)
    time.sleep(1.5)  # inside the first kernel calls (workers: forked, importing, compiled from cache)
    took, err = _stop(proc, sig, group=True)  # SLURM style: every process of the job
    assert proc.returncode == 75, err
    assert took < 5.0, took  # ~0.3 s on an idle machine; a loaded one runs each kernel call longer


def test_row_progress_lines(capfd):
    cfg = build_config(load=[0.5], noise={"barrier_over_kT": [3]}, method=["langevin"], seed=1,
                       langevin={"target_rel_error": 0.1, "lanes": 16, "batch_trajectories": 64})
    ctrl = rowstate.RowControl(quiet=False, report_every_s=0.0, chunk_s=1e-9)
    ensemble.run_langevin_row(cfg.setup, cfg.section("langevin"), 1, 0, 0.5, float(cfg.grid().K[0]), control=ctrl)
    lines = [ln for ln in capfd.readouterr().err.splitlines() if ln.startswith("progress: langevin row 0:")]
    assert lines and "events, rel. error" in lines[-1] and "(target 0.1)" in lines[-1]
    quiet = rowstate.RowControl(quiet=True, report_every_s=0.0, chunk_s=1e-9)
    ensemble.run_langevin_row(cfg.setup, cfg.section("langevin"), 1, 0, 0.5, float(cfg.grid().K[0]), control=quiet)
    assert "progress:" not in capfd.readouterr().err
