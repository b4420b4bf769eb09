"""The vehicle the autopilot believes it flies: what the controllers and the allocation assume.

Loaded from the same vehicle file format as the simulator's physical vehicle
(``sitl_common.vehicle_config``), but the autopilot's own copy: its mass is ``CTRL_MASS`` (the
simulated mass may differ, e.g. the paper's case 2c), and the simulator never needs to agree
with it (the HIL link carries rotor speeds in rad/s, see ``sitl_common.hil``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sitl_common.airframe import Airframe
from sitl_common.vehicle_config import DEFAULT_VEHICLE, VehicleConfig, load_vehicle


@dataclass(frozen=True)
class VehicleModel:
    """What the controller assumes about the vehicle (may differ from the simulated truth).

    Attributes:
        mass_kg: assumed mass m [kg] (parameter CTRL_MASS in the autopilot).
        inertia_kg_m2: J in body FRD [kg m^2], shape (3, 3).
        gravity_m_s2: g [m/s^2], along +z NED.
        airframe: rotor geometry and coefficients (eq. 7) for the allocation; None for laws
            used without one.
        max_speed_rad_s, min_speed_rad_s: rotor speed limits [rad/s] the allocation respects.
    """

    mass_kg: float
    inertia_kg_m2: np.ndarray
    gravity_m_s2: float = 9.81
    airframe: Airframe | None = None
    max_speed_rad_s: float = math.inf
    min_speed_rad_s: float = 0.0

    @classmethod
    def from_config(cls, vehicle: VehicleConfig) -> VehicleModel:
        return cls(
            mass_kg=float(vehicle.mass_kg),
            inertia_kg_m2=np.array(vehicle.inertia_kg_m2, dtype=float),
            gravity_m_s2=float(vehicle.gravity_m_s2),
            airframe=vehicle.airframe,
            max_speed_rad_s=float(vehicle.motor.max_speed_rad_s),
            min_speed_rad_s=float(vehicle.motor.min_speed_rad_s),
        )

    @classmethod
    def of(cls, vehicle: VehicleModel | VehicleConfig) -> VehicleModel:
        """``vehicle`` itself, or the model of a vehicle file's contents."""
        return vehicle if isinstance(vehicle, VehicleModel) else cls.from_config(vehicle)

    def with_mass(self, mass_kg: float) -> VehicleModel:
        return dataclasses.replace(self, mass_kg=float(mass_kg))


def load_model(path: str | Path = DEFAULT_VEHICLE) -> VehicleModel:
    """The model of a vehicle file (``ConfigError`` naming file and key when it is invalid)."""
    return VehicleModel.from_config(load_vehicle(path))
