"""Random-stream tags: the first word of every SeedSequence a stochastic method draws from.

Each method seeds its streams as SeedSequence([TAG, row, ..., root_seed]), so two
methods with different tags never share a stream.  All tags live in this one table
(bottom layer, importable by the engine and the adapters alike); a test checks that
they are distinct.
"""
LANGEVIN = 0x6C616E67  # "lang": method langevin (and auto's brute-force rows)
AMS = 0x616D7331  # "ams1": method ams (and auto's AMS rows)
FIBRIL_BUNDLE = 0x46494252  # "FIBR": method fibril_bundle
ROLLING_LANGEVIN = 0x524F4C4C  # "ROLL": method rolling_langevin
RAMP_LANGEVIN = 0x52414D50  # "RAMP": method langevin under protocol: ramp (one rupture per pull)

#: name -> tag, for the distinctness test and for readers of a results file
STREAM_TAGS: dict[str, int] = {
    "langevin": LANGEVIN,
    "ams": AMS,
    "fibril_bundle": FIBRIL_BUNDLE,
    "rolling_langevin": ROLLING_LANGEVIN,
    "ramp_langevin": RAMP_LANGEVIN,
}
