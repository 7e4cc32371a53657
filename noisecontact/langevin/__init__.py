"""The stochastic engine: Langevin first-passage ensembles and AMS on the same steppers
(docs/langevin.md, docs/rare-events.md).  The method adapters (`method: langevin`,
`ams`, `auto`) are in `methods/`; nothing here imports methods, config, store or sweep.

rng.py        lane-parallel xoshiro256++ and an exact ziggurat Gaussian (reusable)
steppers/     numba kernels, one per model family
models.py     one descriptor per Langevin model (the table MODELS): problem, dt, kernel
ensemble.py   one grid row of brute force: batches until the target error
estimators.py censored-MLE rate, exact CI, waiting-time moments, exponentiality test
options.py    the `langevin:` config section
ams/          adaptive multilevel splitting (options, params, kernels, levels, driver,
              statistics, cost)
"""
