"""SampleGate: what it accepts, rejects and resets on."""

from wave_control.core.gate import SampleGate


def _arrays(p=0.0, v=0.0, e=0.0):
    return {'position': [p], 'velocity': [v], 'effort': [e]}


def test_gate_rejects_and_counts_bad_samples():
    resets = []
    gate = SampleGate(['motor_joint'], max_gap_s=0.05, on_reset=lambda: resets.append(1))
    assert gate.accept(1_000_000, ['motor_joint'], _arrays(1.0, 2.0, 3.0)) == [(1.0, 2.0, 3.0)]
    assert gate.accept(2_000_000, ['other'], _arrays()) is None
    assert gate.accept(2_000_000, ['motor_joint'], {'position': [], 'velocity': [0.0],
                                                    'effort': [0.0]}) is None
    assert gate.accept(2_000_000, ['motor_joint'], _arrays(float('nan'))) is None
    assert gate.accept(1_000_000, ['motor_joint'], _arrays()) is None  # duplicate stamp
    assert gate.accept(500_000, ['motor_joint'], _arrays()) is not None  # backwards: reset
    assert gate.accept(900_000_000, ['motor_joint'], _arrays()) is not None  # gap: reset
    assert gate.counters == {'accepted': 3, 'rejected_names': 1, 'rejected_length': 1,
                             'rejected_nonfinite': 1, 'rejected_duplicate': 1, 'resets': 2,
                             'gaps': 1}
    assert len(resets) == 2 and gate.rejected == 4


def test_gate_reorders_named_joints():
    gate = SampleGate(['mass_1', 'mass_2'], max_gap_s=1.0, fields=('position',))
    rows = gate.accept(1, ['mass_2', 'extra', 'mass_1'], {'position': [2.0, 9.0, 1.0]})
    assert rows == [(1.0,), (2.0,)]
