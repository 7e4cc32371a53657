"""A RowControl for the bounded-call tests (test_chunked, test_ramp_rows): rows are told to
stop at their k-th kernel return, as a signal arriving then would."""
from __future__ import annotations

import signal

from noisecontact import rowstate


class StopAfter(rowstate.RowControl):
    """Rows stop (SIGTERM) at their k-th kernel return; calls of the 1e4 lane-step budget floor."""

    def __init__(self, journal_dir, k, **kw):
        super().__init__(journal_dir, "cfg", every_s=1e9, chunk_s=1e-9, **kw)  # budget floor: 1e4 lane-steps
        self.k = k
        self.calls = 0

    def row(self, engine, row):
        cm = super().row(engine, row)
        ctrl = self

        class _Wrap:
            def __enter__(self):
                rr = cm.__enter__()
                real = rr.between

                def between(snapshot, progress=None):
                    ctrl.calls += 1
                    if ctrl.calls == ctrl.k:
                        ctrl.stop_signum = signal.SIGTERM
                    return real(snapshot, progress)

                rr.between = between
                return rr

            def __exit__(self, *exc):
                return cm.__exit__(*exc)

        return _Wrap()
