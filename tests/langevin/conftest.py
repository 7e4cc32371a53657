import pytest

from noisecontact.testing import Verbatim, build_config


def make_config(geo="sphere", loads=(0.5,), barriers=(4,), methods=("mfpt", "langevin"), tau_L=0.01,
                langevin="", absorb_at=0.5, seed=3, store_waiting_times=False):
    """A contact config (GEOMETRIES[geo], the paper's particle with this tau_L); `langevin`
    is extra YAML text for the langevin: section."""
    section = ("{store_waiting_times: " + str(store_waiting_times).lower()
               + (", " + langevin if langevin else "") + "}")
    return build_config(geo, particle={"tau_L": tau_L}, load=loads, noise={"barrier_over_kT": list(barriers)},
                        method=list(methods), absorb_at=absorb_at, langevin=Verbatim(section), seed=seed)


@pytest.fixture
def config_factory():
    return make_config
