"""Shared fixtures: the presets as parameter vectors and their static states."""

import warnings

import numpy as np
import pytest

from suspension_plant import equilibrium, parameters
from suspension_sil.config import ConfigWarning, load_config


def preset_config(name, sets=()):
    """A preset's configuration, the paper preset's known precharge warning silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return load_config(name, sets=sets)


@pytest.fixture(params=["paper", "realistic"])
def preset(request):
    """(name, config, parameter vector, static state, static forces) of each preset."""
    config = preset_config(request.param)
    p = parameters.pack(config.shared)
    x0, f0 = equilibrium.static_state(p)
    return request.param, config, p, x0, f0


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
