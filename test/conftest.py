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


def recovered_bag_counts(path):
    """Per-topic message counts of a bag that `bag recover` wrote, after checking it is complete
    and indexed (a summary, chunk indexes with message indexes) and that its statistics agree
    with a full read."""
    from mcap.reader import make_reader

    from metrics.bag import read_messages
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.chunk_indexes
    assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
    stated = {summary.channels[c].topic: k for c, k in summary.statistics.channel_message_counts.items() if k}
    read = {}
    for m in read_messages(path):
        read[m.topic] = read.get(m.topic, 0) + 1
    assert read == stated
    return read

