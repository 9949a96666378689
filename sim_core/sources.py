"""Sources of measurements: the simulated rig (plant + sensors); a connected rig plugs in the same way.

A source is anything with `reset(seed) -> Measurement`, `step(command) -> Measurement`,
`truth() -> PlantState | None` and the rig-floor hook `jam()` (Gymnasium-style: one step verb,
interchangeable sources). A simulated source reads the model parameters from the twin's one
`ParamStore`, so a bent-sub change reaches it without being pushed.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from sim_core.config import Scenario
from sim_core.model import ModelParams, ParamStore, as_store
from sim_core.normal_draws import NormalDraws
from sim_core.plant import Command, Plant, PlantState
from sim_core.sensors import IMU, Measurement
from sim_core.units import RPM_TO_RAD_S


class Source(Protocol):
    def reset(self, seed: int | None = None) -> Measurement: ...
    def step(self, command: Command) -> Measurement: ...
    def truth(self) -> PlantState | None: ...
    def jam(self) -> None: ...


class SimulatedRig:
    """Plant plus sensors, every random draw from one generator seeded by the scenario."""

    def __init__(self, scenario: Scenario, params: ParamStore | ModelParams | None = None):
        self.sc = scenario
        self.store = as_store(params or ModelParams.from_scenario(scenario))
        self.reset(scenario.seed)

    def reset(self, seed: int | None = None) -> Measurement:
        seed = self.sc.seed if seed is None else seed
        root = np.random.SeedSequence(seed)
        plant_seq, imu_seq, meas_seq = root.spawn(3)
        self.plant = Plant(self.sc, np.random.default_rng(plant_seq), self.store)
        self.imu = IMU(self.sc.noise, np.random.default_rng(imu_seq))
        self.rng = np.random.default_rng(meas_seq)
        self._draws = NormalDraws(self.rng)  # the noise of the WOB, encoder and torque readings
        nz = self.sc.noise
        # the noise σ of the WOB, encoder and torque readings, and which are noisy (σ > 0)
        self._sd = (nz.wob_noise_n, nz.encoder_noise_m, nz.td_torque_noise_nm)
        self._n_draws = sum(sd > 0 for sd in self._sd)
        self._gyro = nz.imu_mode != "thesis"  # only the physical IMU's gyro reads body rates
        return self._measure()

    def step(self, command: Command) -> Measurement:
        self.plant.step(command)
        return self._measure()

    def truth(self) -> PlantState:
        return self.plant.snapshot()

    def jam(self) -> None:
        self.plant.jam()

    @property
    def params(self) -> ModelParams:
        """The model parameters now (read from the twin's one store)."""
        return self.store.params

    def _measure(self) -> Measurement:
        p = self.plant
        phi, theta, psi, wob = p.x[3:7].tolist()
        omega_b = None
        if self._gyro:
            omega_b = np.array([RPM_TO_RAD_S * p.td_rpm, self.params.dls_rad_m * p.rop, 0.0])
        ph, th, ps, acc, mag, gyro = self.imu.read(phi, theta, psi, omega_b)
        # normal(0, σ) = 0 + σ·z, in the order WOB, encoder, torque (those with σ > 0)
        sd_wob, sd_enc, sd_torque = self._sd
        z = iter(self._draws.take(self._n_draws))
        if sd_wob > 0:
            wob += 0.0 + sd_wob * next(z)
        hm_pos = p.p_hm + (0.0 + sd_enc * next(z) if sd_enc > 0 else 0.0)
        torque = p.torque + (0.0 + sd_torque * next(z) if sd_torque > 0 else 0.0)
        return Measurement(
            t_s=p.t,
            hm_pos_m=hm_pos,
            hm_rpm=p.hm_rpm,
            td_rpm=p.td_rpm,
            td_angle_rad=p.td_angle,
            td_torque_nm=torque,
            wob_n=wob,
            imu_phi=ph,
            imu_theta=th,
            imu_psi=ps,
            acc_b=acc,
            mag_b=mag,
            gyro_b=gyro,
        )
