"""Likelihood fits of rate laws to per-event data (`noisecontact fit-events`, docs/events.md).

data (EventData) <- hdf5 / csvfile readers; models (the laws and the ramp integral);
likelihood; fitting (maximum likelihood, covariance); intervals (profile, bootstrap);
simulate (synthetic events, the bootstrap's resampling); binned (binned-rate estimator);
estimate (one fit, the nu comparison); result (EventFit, JSON); report (text); plot; save.
"""
