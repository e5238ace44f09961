"""jplephem's position of one SPK type-2 segment (`Segment.compute`), the same doubles, faster.

The photon generator asks for the Sun and Jupiter at each dwell's ~600 nodes (922 evaluations a
cruise). jplephem gathers each epoch's coefficients from the kernel's memory map in its
(coefficient, component, record) layout, a strided gather that costs as much as its Chebyshev
sum; here the coefficients are copied once per segment into (coefficient, record, component)
order and gathered with one `take`. Every other operation is jplephem's (2.x `generate`), in
its order and elementwise, so the same doubles (`tests/test_truth_propagator.py` compares
`de421_position_m` with `DE421.posvel` bit for bit).
"""

from __future__ import annotations

import numpy as np
from jplephem.spk import S_PER_DAY, T0

_CONTIGUOUS = {}                    # id(segment) -> (segment, init, intlen, (k, n, 3) coefficients)


def _coefficients(segment):
    entry = _CONTIGUOUS.get(id(segment))
    if entry is None or entry[0] is not segment:
        init, intlen, coef = segment._data              # (k, 3, n), highest degree first
        entry = (segment, init, intlen, np.ascontiguousarray(np.transpose(coef, (0, 2, 1))))
        _CONTIGUOUS[id(segment)] = entry
    return entry[1:]


def segment_position_km(segment, tdb, tdb2):
    """`segment.compute(tdb, tdb2)` for 1-d arrays, transposed: (n_epochs, 3) km."""
    init, intlen, coef = _coefficients(segment)
    n = coef.shape[1]
    index1, offset1 = divmod((tdb - T0) * S_PER_DAY - init, intlen)
    index2, offset2 = divmod(tdb2 * S_PER_DAY, intlen)
    index3, offset = divmod(offset1 + offset2, intlen)
    index = (index1 + index2 + index3).astype(int)
    if (index < 0).any() or (index > n).any():
        return segment.compute(tdb, tdb2).T             # jplephem raises its own error
    omegas = index == n
    index[omegas] -= 1
    offset[omegas] += intlen
    c = np.take(coef, index, axis=1)                    # (k, n_epochs, 3)
    s = (2.0 * offset / intlen - 1.0)[:, None]
    s2 = 2.0 * s
    w0 = w1 = 0.0
    for coefficient in c[:-1]:                          # Clenshaw, as jplephem
        w2 = w1
        w1 = w0
        w0 = coefficient + (s2 * w1 - w2)
    return c[-1] + (s * w0 - w1)
