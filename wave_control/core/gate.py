"""Input checks on joint-state samples, shared by every node that consumes them.

A :class:`SampleGate` accepts a sample (stamp, names, arrays) or says why not, and counts.
It never raises: bad input is rejected, and a stamp that goes backwards (or, with
``reset_on_gap``, a gap longer than ``max_gap_s``) is accepted as a fresh start after asking
the caller to reset. Gaps are counted either way.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

COUNTERS = ('accepted', 'rejected_names', 'rejected_length', 'rejected_nonfinite',
            'rejected_duplicate', 'resets', 'gaps')


class SampleGate:
    """Validate samples of the joints ``expected`` (in that order)."""

    def __init__(self, expected: Sequence[str], *, max_gap_s: float,
                 on_reset: Callable[[], None] | None = None,
                 fields: tuple[str, ...] = ('position', 'velocity', 'effort'),
                 reset_on_gap: bool = True) -> None:
        self.expected = list(expected)
        self.reset_on_gap = reset_on_gap
        self.max_gap_s = max_gap_s
        self.fields = fields
        self._on_reset = on_reset
        self.last_stamp_ns: int | None = None
        self.counters = dict.fromkeys(COUNTERS, 0)
        self.last_reason = ''

    @property
    def rejected(self) -> int:
        """Total rejected samples."""
        return sum(v for k, v in self.counters.items() if k.startswith('rejected'))

    def _reject(self, counter: str, reason: str) -> None:
        self.counters[counter] += 1
        self.last_reason = reason

    def accept(self, stamp_ns: int, names: Sequence[str],
               arrays: dict[str, Sequence[float]]) -> list[tuple[float, ...]] | None:
        """Rows ``(field values…)`` for each expected joint, or None (rejected, counted)."""
        names = list(names)
        if names != self.expected:
            try:
                index = [names.index(name) for name in self.expected]
            except ValueError:
                self._reject('rejected_names',
                             f'joint names {names} do not include {self.expected}')
                return None
        else:
            index = list(range(len(names)))
        for field in self.fields:
            if len(arrays[field]) != len(names):
                self._reject('rejected_length', f'{field} has {len(arrays[field])} entries '
                             f'for {len(names)} names')
                return None
        rows = [tuple(float(arrays[field][i]) for field in self.fields) for i in index]
        if not all(math.isfinite(v) for row in rows for v in row):
            self._reject('rejected_nonfinite', 'non-finite value (NaN or Inf)')
            return None
        last = self.last_stamp_ns
        if last is not None:
            if stamp_ns == last:
                self._reject('rejected_duplicate', f'repeated stamp {stamp_ns} ns')
                return None
            gap = (stamp_ns - last) * 1e-9 > self.max_gap_s
            if gap:
                self.counters['gaps'] += 1
                self.last_reason = f'gap of {(stamp_ns - last) * 1e-9:.3f} s'
            if stamp_ns < last or (gap and self.reset_on_gap):
                self.counters['resets'] += 1
                if stamp_ns < last:
                    self.last_reason = 'stamp went backwards'
                if self._on_reset is not None:
                    self._on_reset()
        self.last_stamp_ns = stamp_ns
        self.counters['accepted'] += 1
        return rows
