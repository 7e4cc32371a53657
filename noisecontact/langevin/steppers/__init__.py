"""numba first-passage kernels, one per model family, behind one interface:

    steps = run_batch(..., n_traj, ..., out_t, out_cens)

runs `n_traj` trajectories on a block of lanes (a (4, L) xoshiro256++ state from
`langevin.rng.seed_lanes`) to absorption or censoring, writes each trajectory's time
(model time units) and censoring flag, and returns the trajectory-steps done.  Modules
are imported lazily by `langevin.ensemble` so a sweep compiles only what it uses.

    overdamped.py   additive-noise overdamped models (Euler or Heun, Brownian bridge):
                    `overdamped` (x) and `contact_overdamped` (y = x^2/2)
    underdamped.py  BAOAB for the inertial a-coordinate model `underdamped`
    contact.py      BAOAB in momentum with a geodesic drift for eq. A4 (`contact`:
                    position-dependent inertia m (d delta/d a)^2 and friction m a / c_f)
    lanes.py        lane compaction shared by the three (`compact_lanes`)
    vexp.py         a vectorisable exp (our polynomial, the same bits on every machine)
                    and `fma`, for exponentials inside lane loops (contact's O step)

The landscape's force and curvature come from `contact.power_sum` (one polynomial for
every kernel).  Every kernel compiles with the one fastmath flag set `FASTMATH` below.
"""

#: the fastmath flags of every Langevin kernel (steppers, AMS): all of LLVM's fast-math
#: except nnan and ninf, because the kernels compare against inf (no wall: q_wall = inf,
#: no guard: theta = inf) and those flags would let LLVM assume such comparisons away.
#: Functions inlined with inline="always" compile under their caller's flags.
FASTMATH = {"contract", "arcp", "nsz", "afn", "reassoc"}
