"""Compiled loops (numba) of the band solver in ``linear.py``.

- ``fill_band``: the band's stored entries, equilibrated, written into a fresh array in
  LAPACK's band storage column by column (zeros where the pattern has none): one pass in
  memory order, where numpy's zeros and scatter took two and a random one (on 10,000
  elements 1.5 ms against 3.9 ms; the LU itself takes 7).

Band storage: entry (r, c) of the matrix sits in ``ab[kl + ku + r - c, c]``; the first kl
rows hold the fill-in of U, which gbtrf zeroes before use.  A compiled gbtrf (LAPACK's
``dgbtf2`` loops written out) was measured too: faster than LAPACK only where it pivots on
most rows (0.78 of its time at 29,000 swaps of 40,000 rows), not at the fewer swaps in the
order of ``linear._band_order`` (1.0-1.2 of its time), so LAPACK's stays.
"""
from numba import njit


@njit(cache=True)
def fill_band(data, entries, rows, columns, scale, kl, ku, ab):
    """ab[kl + ku + r - c, c] = scale[r] data[e] scale[c] for the stored entries e at
    (rows, columns), which are sorted by column; every other entry is zero, but for the first
    kl rows of columns from kl + ku on, which gbtrf zeroes as it reaches them."""
    width, n = ab.shape
    k = 0
    for c in range(n):
        for i in range(kl if c >= kl + ku else 0, width):
            ab[i, c] = 0.0
        while k < entries.size and columns[k] == c:
            r = rows[k]
            ab[kl + ku + r - c, c] = scale[r] * data[entries[k]] * scale[c]
            k += 1
