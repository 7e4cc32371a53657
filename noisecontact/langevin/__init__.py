"""Langevin first-passage ensembles (`method: langevin`), see docs/sections/langevin.md.

rng.py        lane-parallel xoshiro256++ and an exact ziggurat Gaussian (reusable)
steppers/     numba kernels, one per model family
ensemble.py   one grid row: problem set-up, dt, batches until the target error
estimators.py censored-MLE rate, exact CI, waiting-time moments, exponentiality test
options.py    the `langevin:` config section
method.py     registers Method("langevin")
"""
