"""Closed-loop simulation: integrators, references, stop conditions, the loop, results.

``simulate(model, law, x0=..., t_final=..., dt_law=...)`` runs a continuous plant under
a discrete law with zero-order hold (see :mod:`rotorlab.sim.loop` for the order of
operations inside one law period) and returns a :class:`SimResult`.

Sensors and disturbances that are not random declare ``needs_rng = False``; any other
one makes ``simulate`` require an ``rng`` (a ``numpy.random.Generator``).
"""

from rotorlab.sim.actuators import (
    ActuatorChain,
    DeadZone,
    FirstOrderLag,
    InputOffset,
    RateLimit,
    RotorSaturation,
    Saturation,
)
from rotorlab.sim.disturbances import (
    ConstantDisturbance,
    PayloadChange,
    PulseDisturbance,
    StepDisturbance,
    push_002,
    steps_003,
)
from rotorlab.sim.integrators import RK4, Advance, DormandPrince, Euler, Integrator
from rotorlab.sim.loop import FullStateOutput, simulate
from rotorlab.sim.reference import (
    ConstantReference,
    FunctionReference,
    KeyframeProfile,
    Reference,
    StepReference,
    ZeroReference,
)
from rotorlab.sim.result import STATUSES, Event, Outcome, SimResult
from rotorlab.sim.sensors import (
    Sensor,
    eagle_attitude,
    eagle_camera,
    eagle_gyro,
    eagle_sensors,
    eagle_sonar,
    sensors_004,
)
from rotorlab.sim.stop import NonFinite, Predicate, StateBounds, StopCondition
from rotorlab.sim.wind import (
    SEA_STATES_003,
    DrydenWind,
    LinearDrag,
    QuadraticDrag,
    SeaState,
    SteadyWind,
    WindForce,
    low_altitude_turbulence,
)

__all__ = [
    "RK4",
    "SEA_STATES_003",
    "STATUSES",
    "ActuatorChain",
    "Advance",
    "ConstantDisturbance",
    "ConstantReference",
    "DeadZone",
    "DormandPrince",
    "DrydenWind",
    "Euler",
    "Event",
    "FirstOrderLag",
    "FullStateOutput",
    "FunctionReference",
    "KeyframeProfile",
    "InputOffset",
    "Integrator",
    "LinearDrag",
    "NonFinite",
    "Outcome",
    "PayloadChange",
    "Predicate",
    "PulseDisturbance",
    "QuadraticDrag",
    "RateLimit",
    "RotorSaturation",
    "Reference",
    "Saturation",
    "SeaState",
    "Sensor",
    "SimResult",
    "StateBounds",
    "SteadyWind",
    "StepDisturbance",
    "StepReference",
    "StopCondition",
    "WindForce",
    "ZeroReference",
    "eagle_attitude",
    "eagle_camera",
    "eagle_gyro",
    "eagle_sensors",
    "eagle_sonar",
    "low_altitude_turbulence",
    "push_002",
    "sensors_004",
    "simulate",
    "steps_003",
]
