"""intruder.diagnosis.ensemble: the baseline drags, each simulated once, the members split into
fit and held-out packings, and a grown ensemble a new value."""
from intruder.diagnosis.ensemble import FINGERPRINT_PACKINGS, HELDOUT, baseline, members

from diagnosis_toy import ToySimulator


class Counting(ToySimulator):
    """The toy, counting the drags asked of it."""

    def __init__(self):
        self.asked = []

    def drags(self, jobs):
        self.asked += [p for p, _ in jobs]
        return super().drags(jobs)


def test_members_reuse_the_drags_they_have_and_hold_out_the_last_four():
    sim = Counting()
    a = members(sim, 8, log=lambda *x: None)
    assert sim.asked == list(range(8)) and a.n == 8 and sorted(a.series) == list(range(8))
    b = members(sim, 12, a, log=lambda *x: None)
    assert sim.asked == list(range(12))  # packings 0-7 not simulated again
    assert a.n == 8 and sorted(a.series) == list(range(8))  # the first value unchanged
    assert (
        b.packings == list(range(12))
        and b.fit_packings == list(range(8))
        and b.heldout == [8, 9, 10, 11]
    )
    assert HELDOUT == 4 and b.fingerprint_packings == list(range(FINGERPRINT_PACKINGS)) == [0, 1, 2]
    assert b.drags([3])[0] is a.series[3]
    # packings beyond the members (the gate's later looks): drags, but no more members
    c = baseline(sim, [12, 13], b, log=lambda *x: None)
    assert c.n == 12 and sorted(c.series) == list(range(14)) and sim.asked[-2:] == [12, 13]
    assert 12 not in b.series
