import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture(scope="session")
def model():
    """The Archie model from the packaged parameter file (one load for the whole suite)."""
    from archie_description import load_model
    return load_model()


@pytest.fixture(scope="session")
def pin_dyn(model):
    """Pinocchio cross-check dynamics on the generated URDF (shared by the dynamics tests)."""
    from fixtures.pinocchio_dynamics import PinocchioDynamics
    return PinocchioDynamics(model)
