import os

import pytest

# hypothesis: deterministic, bounded runs in CI
try:
    from hypothesis import settings

    settings.register_profile("ci", max_examples=200, deadline=None, derandomize=True)
    settings.load_profile("ci")
except ImportError:  # pragma: no cover
    pass

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture
def repo():
    return REPO


def pytest_configure(config):
    """With pytest-xdist workers (-n N, N > 1), compile the numba kernel families once,
    spread over N processes, before the workers start: otherwise every worker compiles
    every family it meets (minutes of CPU each on a cold cache, docs/contributing.md).
    Runs on the controller only; NOISECONTACT_NO_WARM=1 skips it."""
    if hasattr(config, "workerinput") or os.environ.get("NOISECONTACT_NO_WARM"):
        return
    jobs = getattr(config.option, "numprocesses", None)
    if not isinstance(jobs, int) or jobs < 2:
        return
    from noisecontact.warm import warm_in_parallel

    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (REPO, os.environ.get("PYTHONPATH")) if p))
    warm_in_parallel(jobs, env=env)
