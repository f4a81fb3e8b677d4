"""What a controller may know of an env (single or vector): nominal robot, torque limit, control period."""

from __future__ import annotations

from mecanum_gym.envs.simulator import SimulationConfig
from mecanum_gym.scenario.robot import RobotParams
from mecanum_gym.scenario.scenarios import Scenario

__all__ = ["ControlInterface"]


class ControlInterface:
    """What a controller may know of an env (single or vector) besides the observation."""

    scenario: Scenario
    config: SimulationConfig

    @property
    def nominal_robot(self) -> RobotParams:
        """The nominal robot parameters: all that a controller may know of the plant."""
        return self.scenario.robot

    @property
    def torque_limit(self) -> float:
        """N m that the action 1.0 maps to."""
        return self.scenario.torque_limit

    @property
    def control_period(self) -> float:
        """S between two actions."""
        return self.config.control_period
