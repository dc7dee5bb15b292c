"""A cascade of second-order sections filtered from rest: what `scipy.signal.sosfilt` computes,
bit for bit (the same direct form II transposed, the same order of roundings), compiled, so that
weighting an acceleration does not import scipy.signal, which pulls in scipy.stats, in every
process that weights one (each worker of a sweep, the recorder at a run's end)."""

import numpy as np

from suspension_plant.jit import njit


@njit(cache=True)
def sosfilt(sos, x):
    """`x` (n,) filtered by the sections `sos` (sections, 6), rows [b0 b1 b2 1 a1 a2], from rest."""
    y = np.empty_like(x)
    state = np.zeros((sos.shape[0], 2))
    for n in range(x.size):
        value = x[n]
        for s in range(sos.shape[0]):
            out = sos[s, 0] * value + state[s, 0]
            state[s, 0] = sos[s, 1] * value - sos[s, 4] * out + state[s, 1]
            state[s, 1] = sos[s, 2] * value - sos[s, 5] * out
            value = out
        y[n] = value
    return y
