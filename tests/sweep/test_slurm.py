"""A real SLURM integration test: array job + dependent merge, including a SIGTERM'd,
requeued and resumed shard.  Skips (with the reason) when no cluster is available.

CI brings up a single-node cluster first (root, ~15 s; docs/cluster.md).
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time

import pytest
from _sweeputil import REPO, SLOW, SMALL, assert_same_results, cli

pytestmark = pytest.mark.slurm

SCRIPT = REPO / "scripts" / "slurm_sweep.sh"


def _cluster_or_skip():
    if shutil.which("sbatch") is None:
        pytest.skip("sbatch not on PATH: no SLURM here (CI starts a single-node cluster; docs/cluster.md)")
    try:
        r = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired) as exc:
        pytest.skip(f"sinfo failed ({exc}): SLURM controller not responding")
    states = r.stdout.split()
    if r.returncode != 0 or not any(s.rstrip("*~#") in ("idle", "mixed", "allocated", "completing") for s in states):
        pytest.skip(f"no usable SLURM node (sinfo rc={r.returncode}: {r.stdout.strip() or r.stderr.strip()})")


def _env(**extra):
    env = dict(os.environ)
    env["NOISECONTACT"] = f"{sys.executable} -m noisecontact.cli"
    env.pop("NOISECONTACT_DEBUG", None)
    env.update(extra)
    return env


def _submit(cwd, config, outdir, n, **env):
    r = subprocess.run(["bash", str(SCRIPT), "submit", config, outdir, str(n)], cwd=cwd, capture_output=True,
                       text=True, env=_env(**env), timeout=60)
    assert r.returncode == 0, r.stderr
    jid, mid = (cwd / outdir / "jobs").read_text().split()
    return jid, mid


def _squeue(jobs):
    r = subprocess.run(["squeue", "-h", "-j", ",".join(jobs), "-o", "%i %T %r"], capture_output=True, text=True,
                       timeout=20)
    return r.stdout.strip()


def _wait_gone(jobs, timeout=240):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if not _squeue(jobs):
            return
        time.sleep(0.5)
    subprocess.run(["scancel", *jobs], timeout=20)
    pytest.fail(f"SLURM jobs {jobs} still queued after {timeout} s: {_squeue(jobs)}")


def _logs(d):
    return "\n".join(f"--- {p.name}\n{p.read_text()}" for p in sorted((d / "logs").glob("*.log")))


def test_array_job_and_merge_match_unsharded(tmp_path):
    _cluster_or_skip()
    (tmp_path / "small.yaml").write_text(SMALL)
    assert cli(["sweep", "small.yaml", "-o", "ref.h5", "--quiet"], tmp_path).returncode == 0
    jid, mid = _submit(tmp_path, "small.yaml", "run", 3)
    _wait_gone([jid, mid])
    run = tmp_path / "run"
    assert (run / "small.h5").exists(), _logs(run)
    assert sorted(p.name for p in (run / "parts").iterdir()) == ["part_0.h5", "part_1.h5", "part_2.h5"]
    assert "merge exited 0" in (run / "logs" / "merge.log").read_text()
    assert_same_results(tmp_path / "ref.h5", run / "small.h5")


def test_sigterm_requeue_resume_on_slurm(tmp_path):
    """SIGTERM to a running array task (as before a time limit, `--signal=B:TERM`): it
    commits, exits 75, requeues itself, resumes, and the merge equals the unsharded run."""
    _cluster_or_skip()
    (tmp_path / "slow.yaml").write_text(SLOW)
    assert cli(["sweep", "slow.yaml", "-o", "ref.h5", "--quiet"], tmp_path).returncode == 0
    jid, mid = _submit(tmp_path, "slow.yaml", "run", 2, NC_MAX_BATCH="1")
    run = tmp_path / "run"
    units = run / "parts" / "part_0.h5.partial.d" / "units"
    t0 = time.monotonic()
    while time.monotonic() - t0 < 120 and len(list(units.glob("*.npz")) if units.exists() else []) < 5:
        time.sleep(0.1)
    if (run / "parts" / "part_0.h5").exists():
        subprocess.run(["scancel", jid, mid], timeout=20)
        pytest.fail("shard 0 finished before it could be signalled; make SLOW slower")
    subprocess.run(["scancel", "-b", "-s", "TERM", f"{jid}_0"], check=True, timeout=20)
    log0 = run / "logs" / "shard_0.log"
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60 and "requeueing" not in (log0.read_text() if log0.exists() else ""):
        time.sleep(0.2)
    assert "requeueing" in log0.read_text(), _logs(run)
    # a requeued job waits ~2 min (BeginTime) before it is eligible again: skip the wait.
    # Only once the old instance has left the node (the task is PENDING again and its
    # batch step is gone) - forcing an immediate restart while the node still holds the
    # old credential makes slurmctld kill the new launch ("Job credential revoked").
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60 and "PENDING" not in _squeue([f"{jid}_0"]):
        time.sleep(0.2)
    time.sleep(3.0)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 30:
        r = subprocess.run(["scontrol", "update", f"jobid={jid}_0", "StartTime=now"], capture_output=True,
                           text=True, timeout=20)
        if r.returncode == 0 and "restart 1" in log0.read_text():
            break
        time.sleep(0.5)
    _wait_gone([jid, mid])
    text = log0.read_text()
    assert "exit 75" in text or "stopped with exit 75" in text, _logs(run)
    assert re.search(r"restart 1", text) and "resuming" in text, _logs(run)
    assert (run / "slow.h5").exists(), _logs(run)
    assert_same_results(tmp_path / "ref.h5", run / "slow.h5")
