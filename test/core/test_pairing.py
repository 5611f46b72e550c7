# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""StampPairer: pairs by stamp, drops what can no longer pair."""

from wave_control.core.pairing import StampPairer


def test_pairs_in_any_order_and_drops_stale_samples():
    pairer = StampPairer(window=2)
    assert pairer.add(0, 1, 'a1') is None
    assert pairer.add(1, 1, 'b1') == (1, 'a1', 'b1')
    assert pairer.add(1, 2, 'b2') is None      # its partner never comes
    assert pairer.add(0, 3, 'a3') is None
    assert pairer.add(1, 3, 'b3') == (3, 'a3', 'b3')
    assert pairer.dropped == 1                 # b2
    for stamp in (10, 11, 12):
        pairer.add(0, stamp, 'x')
    assert pairer.dropped == 2                 # the window keeps two
