"""Lane bookkeeping shared by the first-passage kernels (overdamped, underdamped, contact)."""
from __future__ import annotations

import numba as nb
import numpy as np

#: minus the age of an idle lane: it never reaches n_max
IDLE_AGE = np.int64(1) << np.int64(62)
#: the budget of a kernel call that should run its batch to the end
UNBOUNDED = np.int64(1) << np.int64(62)


@nb.njit(cache=True)
def new_lane_state(n_fields, L):
    """The between-calls state of a chunked batch on L lanes: (fields (n_fields, L)
    float64, age (L,) int64, traj (L,) int64, ctl (4,) int64), all zero = not started.
    ctl = (initialised, trajectories started, active lanes, swept width)."""
    return (np.zeros((n_fields, L)), np.zeros(L, dtype=np.int64), np.full(L, -1, dtype=np.int64),
            np.zeros(4, dtype=np.int64))


@nb.njit(cache=True)
def restore_lanes(flds, age, traj, fields, age_s, traj_s, ctl):
    """A chunked batch resumes: copy the saved walkers (`fields`, `age_s`, `traj_s`, the
    state `new_lane_state` made) into the kernel's local lanes (`flds`, `age`, `traj`).
    Returns (trajectories started, active lanes, swept width) from ctl."""
    for l in range(age.size):
        for w in range(flds.shape[0]):
            flds[w, l] = fields[w, l]
        age[l] = age_s[l]
        traj[l] = traj_s[l]
    return ctl[1], ctl[2], ctl[3]


@nb.njit(cache=True)
def save_lanes(fields, age_s, traj_s, ctl, flds, age, traj, started, active, Le):
    """A kernel call ends: keep its local lanes for the next call (`restore_lanes`)."""
    for l in range(age.size):
        for w in range(flds.shape[0]):
            fields[w, l] = flds[w, l]
        age_s[l] = age[l]
        traj_s[l] = traj[l]
    ctl[0] = 1
    ctl[1] = started
    ctl[2] = active
    ctl[3] = Le


@nb.njit(inline="always")
def refill_lane(l, traj, age, started, n_traj):
    """After lane l's trajectory ended: give it the next trajectory (age 0), or idle it
    once all n_traj are started.  Returns (trajectories started, 1 if the lane idled)."""
    if started < n_traj:
        traj[l] = started
        age[l] = 0
        return started + 1, 0
    traj[l] = -1
    age[l] = -IDLE_AGE
    return started, 1


@nb.njit(cache=True)
def compact_lanes(state, traj, age, fields, Le):
    """Move the live lanes (traj >= 0) among the first Le to the front.

    Each move swaps two lanes in every row of `fields` ((n, L) float64, the walkers'
    per-lane values), in the generator state ((4, L) xoshiro words, so every lane keeps
    its own stream), in `traj` and in `age`.  Returns the new swept width max(live, 8):
    lanes past it are idle and are no longer stepped.  Kernels call it once at most half
    the swept lanes are live, so that the tail of a batch does not sweep dead lanes.
    """
    j = 0
    for l in range(Le):
        if traj[l] >= 0:
            if j != l:
                for w in range(state.shape[0]):
                    tmp = state[w, j]
                    state[w, j] = state[w, l]
                    state[w, l] = tmp
                for f in range(fields.shape[0]):
                    tmp_f = fields[f, j]
                    fields[f, j] = fields[f, l]
                    fields[f, l] = tmp_f
                age[j], age[l] = age[l], age[j]
                traj[j], traj[l] = traj[l], traj[j]
            j += 1
    return max(j, 8)
