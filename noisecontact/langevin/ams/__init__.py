"""Rare-event rates by adaptive multilevel splitting (AMS), on the Langevin steppers.

At weak noise the mean waiting time grows like exp(dU / kT_eff) and brute force costs
~T/dt steps per trajectory.  AMS estimates the same quantity at a cost polynomial in
the barrier, with the same discrete-time dynamics (same jitted step functions, same dt,
same Brownian-bridge absorption) as `method: langevin`, so it converges to the same
number as a brute-force ensemble of that model.

Decomposition (renewal-reward; no independence of successive cycles is assumed).
Score xi(q) = (q0 - q) / (q0 - b): 0 at the
well q0 (x2), 1 at the absorbing point b (absorb_at * x1), in the model coordinate q
(x, or y = x^2/2 for contact_overdamped).  Region A = {xi <= z_A} around the well and an
interface Sigma = {xi >= z_1} with z_A < z_1.  A *cycle* starts at an entry into Sigma
(the first step with xi >= z_1 after a visit to A) and ends at the next entry (failure)
or at absorption (success).  With p = P(absorbed before A | Sigma entry), averaged over
the entry states,

    T = t0 + E[tau_fail] (1 - p) / p + E[tau_success],         rate = 1 / T,

t0 the time from the start (x2) to the first entry.  A *flux run* (one trajectory
restarted at x2 after an absorption) samples t0, the failed-cycle durations and the
entry states; p is estimated by AMS started from those entry states.  Why this is exact
for the restarted process even when successive entries are correlated (underdamped
walkers remember their energy): over a long run with S absorptions and n_t0 = S first
entries, n_fail failed cycles and n_ent = S + n_fail entries, the fraction of entries
followed by success tends to the entry-averaged p (strong Markov property at each
entry: a martingale law of large numbers), so (1 - p) / p -> n_fail / S and the
formula equals total time / S, the mean first-passage time.  What remains is an edge
term O(1/flux_cycles) from the flux run's single start at x2.

AMS (Cerou & Guyader 2007, in the generalised unbiased form of Brehier, Gazeau, Goudenege,
Lelievre & Rousset 2016, Ann. Appl. Probab. 26:3559): N particles run from entry states
until they return to A or are absorbed; each keeps its running maximum score M_i.  At
each iteration the level Z is the k-th smallest M_i; *every* particle with M_i <= Z is
killed (ties included: this is what keeps the estimator unbiased in discrete time, where
several particles can share a level), and each is replaced by a copy of a survivor
(chosen uniformly among those with M > Z) up to the survivor's first state with score
> Z, continued with fresh random numbers.  Stop when Z >= 1 (absorbed) or all particles
share the level (extinction, p = 0).  The estimator

    p_hat = prod_j (1 - K_j / N) * (#absorbed / N)

is unbiased for p for any N, k and score.  Branch points are exact: each particle keeps
its record states (each step where its running maximum increased, with velocity and age),
and the first state of a path with score > Z is always such a record.

Error bars: R independent replicas (each: its own flux run and AMS run, its own stream
SeedSequence([AMS_ID, row, replica, root_seed])).  The pooled estimate uses the pooled
flux statistics and the mean of the replica p_hat (unbiased); its standard error is the
jackknife over replicas of log T, bounded below by the idealised-AMS error (`ideal_se`).
Replicas are added until the relative standard error reaches the target (at least
`min_replicas`, for a stable error estimate).

Modules: options (the `ams:` section), params (score, levels z_A / z_1 and the kernels'
typed parameters), kernels (numba: replicas - flux run and AMS run - stepped in lanes), levels (the level step),
driver (one grid row: replicas until the target), statistics (pooled ln T, jackknife,
ideal floor), cost (a-priori steps for `auto` and --dry-run).  The method adapter is
`methods/ams.py`.
"""
from .cost import STEPS_PER_CPU_S, expected_cpu_s, expected_steps
from .driver import (AMS_ID, AMSRow, ln_inv_p_estimate, prepare_ams_row, replica_size, replica_stream,
                     run_ams_row, run_replica, run_replicas)
from .levels import select_level
from .options import AMSOptions, parse_ams
from .params import AMSParams, build_params, choose_score, score_levels
from .statistics import ideal_se, jackknife_se, pooled_log_p, pooled_log_T, reported_se

__all__ = ["AMS_ID", "AMSOptions", "AMSParams", "AMSRow", "STEPS_PER_CPU_S", "build_params", "choose_score",
           "expected_cpu_s", "expected_steps", "ideal_se", "jackknife_se", "ln_inv_p_estimate", "parse_ams", "pooled_log_T",
           "pooled_log_p", "prepare_ams_row", "replica_size", "replica_stream", "reported_se", "run_ams_row",
           "run_replica", "run_replicas",
           "score_levels", "select_level"]
