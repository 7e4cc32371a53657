import pytest

from noisecontact import parse_config

GEOMETRIES = {
    "sphere": "{geometry: sphere, E_star: 1.0e6, W: 0.04, R: 100.0e-6}",
    "flat": "{geometry: flat, E_star: 1.0e6, W: 0.04, punch_radius: 20.0e-6}",
    "cone": "{geometry: cone, E_star: 1.0e6, W: 0.04, beta_deg: 10}",
}


def make_config(geo="sphere", loads=(0.5,), barriers=(4,), methods=("mfpt", "langevin"), tau_L=0.01,
                langevin="", absorb_at=0.5, seed=3, store_waiting_times=False):
    text = f"""
contact: {GEOMETRIES[geo]}
particle: {{m: 4.2e-9, tau_L: {tau_L}}}
sweep: {{load: {{reduced: {list(loads)}}}, noise: {{barrier_over_kT: {list(barriers)}}}}}
method: [{", ".join(methods)}]
absorb_at: {absorb_at}
langevin: {{store_waiting_times: {str(store_waiting_times).lower()}{", " + langevin if langevin else ""}}}
seed: {seed}
"""
    return parse_config(text)


@pytest.fixture
def config_factory():
    return make_config
