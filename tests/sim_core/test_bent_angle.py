"""Parameters are held once: after a bent-angle change every part uses the new α."""

from __future__ import annotations

import math

import pytest

from sim_core.config import scenario_from_dict
from sim_core.twin import Twin


def _twin(scenario, kind: str) -> Twin:
    data = scenario("s3-competition").model_dump()
    data["controller"]["kind"] = kind
    return Twin(scenario_from_dict(data))


@pytest.mark.parametrize("kind", ["pid", "mpc"])
def test_every_part_reads_the_new_bent_angle(scenario, kind):
    twin = _twin(scenario, kind)
    for _ in range(5):
        twin.step()
    twin.set_bent_angle(8.0)
    for _ in range(12):  # past a guidance refresh
        f = twin.step()
    alpha = math.radians(8.0)
    bha = twin.sc.bha
    dls = 2.0 * alpha / (bha.l1_m + bha.l2_m)
    assert twin.source.plant.params.alpha_rad == alpha  # the simulated rig
    assert twin.source.params.dls_rad_m == dls  # its IMU's body rate
    assert twin.estimator.params.alpha_rad == alpha  # the EKF's model
    assert twin.simple.wob.params.alpha_rad == alpha
    assert twin.directional.params.alpha_rad == alpha  # the directional controller
    assert twin.surveys.taker.store.params.alpha_rad == alpha  # the survey taker's bend
    assert f.bent_angle_rad == alpha and f.bha_dls_rad_m == pytest.approx(dls)
    assert f.guidance and all(g.bha_dls_rad_m == pytest.approx(dls) for g in f.guidance)
