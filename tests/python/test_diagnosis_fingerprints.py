"""intruder.diagnosis.fingerprints: a deck effect's table from paired drags on the first three
packings across its whole prior, a chain effect's from the fit packings, an edge that fails left
out and said."""
import numpy as np
import pytest

from intruder.diagnosis import effects as fx
from intruder.diagnosis import fit, stats
from intruder.diagnosis import recording as rec
from intruder.diagnosis.ensemble import members
from intruder.diagnosis.fingerprints import fingerprints
from intruder.diagnosis.observation import feature_matrix, observe
from intruder.diagnosis.simulator import CacheError

from diagnosis_toy import ToySimulator, toy_drag, write_recording


class Jammed(ToySimulator):
    """The toy, whose drags with the ramp at its prior's edge (0.4 s) fail."""

    def drags(self, jobs):
        if any(float(v.get("ramp", 0)) == 0.4 for _, v in jobs):
            raise CacheError("the bed jammed")
        return super().drags(jobs)


def test_deck_and_chain_tables_and_a_failed_edge(tmp_path):
    sim, logged = Jammed(), []
    ens = members(sim, 12, log=lambda *a: None)
    recording = rec.load(write_recording(tmp_path / "r.csv", toy_drag(610)))
    obs = observe(recording, ens, 1.0, False, False)
    X = feature_matrix(obs, ens.drags(ens.packings), ens.packings)
    ramp, pulley = fx.EFFECTS["drag_ramp"], fx.EFFECTS["pulley_friction"]
    fp = fingerprints(sim, obs, ens, X, [ramp, pulley], sim.base_settings(), logged.append)
    # the ramp: paired drags on packings 0-2 at 0.05 and 0.15 s; its edge 0.4 s failed, said
    assert [u for u, _ in fp.tables["drag_ramp"]] == pytest.approx([0.05**0.5, 0.15**0.5])
    assert fp.failed_edges == ("drag_ramp 0.4",) and any("0.4 failed" in m for m in logged)
    rows = fp.rows["drag_ramp"][1]
    want = feature_matrix(obs, sim.drags([(p, {"ramp": 0.15}) for p in range(3)]), range(3)) - X[:3]
    assert rows.shape == (3, len(obs.names)) and np.allclose(rows, want, equal_nan=True)
    assert np.allclose(fp.tables["drag_ramp"][1][1], stats.colmean(rows, axis=0), equal_nan=True)
    # the pulley: the fit packings' drags through the capstan at every chain coordinate
    assert [u for u, _ in fp.tables["pulley_friction"]] == pytest.approx(
        fit.chain_coordinates(pulley)
    )
    assert all(R.shape[0] == len(ens.fit_packings) for R in fp.rows["pulley_friction"])
    # a gain raises the mean tension by (e^(mu pi/2) - 1) of it on every packing
    u, shift = fp.tables["pulley_friction"][-1]
    j = obs.names.index("mean")
    gain = np.exp(fx.from_coordinate(pulley, u) * fx.PULLEY_WRAP) - 1
    assert shift[j] == pytest.approx(gain * X[:8, j].mean(), rel=0.02)
    labels = fp.directions()
    assert set(labels) == {f"drag_ramp {v:.3g}" for v in (0.05, 0.15)} | {
        f"pulley_friction {fx.from_coordinate(pulley, u):.3g}"
        for u, _ in fp.tables["pulley_friction"]
    }
