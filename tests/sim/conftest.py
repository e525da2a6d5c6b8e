import pytest

from camservo.sim.config import CameraConfig, SimConfig
from camservo.sim.world import Simulation

TINY = CameraConfig(width_px=160, height_px=120, fps=10)


@pytest.fixture
def make_sim():
    """Build simulations that are closed after the test, tiny by default."""
    sims = []

    def make(**kwargs):
        kwargs.setdefault("camera", TINY)
        sim = Simulation(SimConfig(**kwargs))
        sims.append(sim)
        return sim

    yield make
    for sim in sims:
        sim.close()
