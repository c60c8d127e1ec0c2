"""Closed-loop simulation: integrators, references, stop conditions, the loop, results.

``simulate(model, law, x0=..., t_final=..., dt_law=...)`` runs a continuous plant under
a discrete law with zero-order hold (see :mod:`rotorlab.sim.loop` for the order of
operations inside one law period) and returns a :class:`SimResult`. It is two parts:
``bind(...)`` (same arguments) validates the loop once into a frozen :class:`BoundLoop`,
and ``run(bound, rng)`` runs it (:func:`run_numpy`, or the compiled loop when it
applies), as often as needed.

The parts follow the protocols of :mod:`rotorlab.sim.protocols` (:class:`SensorLike`,
:class:`Actuator`, :class:`Disturbance`, :class:`Reference`, :class:`StopConditionLike`
and :class:`BoundStopCondition`). Sensors and disturbances that are not random declare
``needs_rng = False``; any other one makes ``simulate`` require an ``rng`` (a
``numpy.random.Generator``).
"""

from rotorlab.sim.actuators import (
    ActuatorChain,
    DeadZone,
    Delay,
    FirstOrderLag,
    InputOffset,
    RateLimit,
    RotorSaturation,
    Saturation,
)
from rotorlab.sim.bind import BoundLoop, SignalNames, bind
from rotorlab.sim.disturbances import (
    ConstantDisturbance,
    PayloadChange,
    PulseDisturbance,
    StepDisturbance,
    push_002,
    steps_003,
)
from rotorlab.sim.ground import GroundContact
from rotorlab.sim.integrators import RK4, Advance, DormandPrince, Euler, Integrator
from rotorlab.sim.loop import FullStateOutput, run, run_numpy, simulate
from rotorlab.sim.outage import SensorOutage
from rotorlab.sim.pilot import PilotScript
from rotorlab.sim.protocols import (
    Actuator,
    BoundStopCondition,
    Disturbance,
    Reference,
    SensorLike,
    StopConditionLike,
)
from rotorlab.sim.reference import (
    ConstantReference,
    FunctionReference,
    KeyframeProfile,
    MappedReference,
    StepReference,
    ZeroReference,
)
from rotorlab.sim.result import STATUSES, Event, Outcome, SimResult
from rotorlab.sim.sensors import (
    Sensor,
    eagle_accelerometer,
    eagle_attitude,
    eagle_camera,
    eagle_gyro,
    eagle_motor_speeds,
    eagle_sensors,
    eagle_sonar,
    sensors_004,
)
from rotorlab.sim.stop import (
    EstimateDivergence,
    NonFinite,
    Predicate,
    StateBounds,
    StopCondition,
    TiltLimit,
)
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
    "Actuator",
    "ActuatorChain",
    "Advance",
    "BoundLoop",
    "BoundStopCondition",
    "ConstantDisturbance",
    "ConstantReference",
    "DeadZone",
    "Delay",
    "Disturbance",
    "DormandPrince",
    "DrydenWind",
    "EstimateDivergence",
    "Euler",
    "Event",
    "FirstOrderLag",
    "FullStateOutput",
    "FunctionReference",
    "GroundContact",
    "InputOffset",
    "Integrator",
    "KeyframeProfile",
    "LinearDrag",
    "MappedReference",
    "NonFinite",
    "Outcome",
    "PayloadChange",
    "PilotScript",
    "Predicate",
    "PulseDisturbance",
    "QuadraticDrag",
    "RateLimit",
    "Reference",
    "RotorSaturation",
    "Saturation",
    "SeaState",
    "Sensor",
    "SensorLike",
    "SensorOutage",
    "SignalNames",
    "SimResult",
    "StateBounds",
    "SteadyWind",
    "StepDisturbance",
    "StepReference",
    "StopCondition",
    "StopConditionLike",
    "TiltLimit",
    "WindForce",
    "ZeroReference",
    "bind",
    "eagle_accelerometer",
    "eagle_attitude",
    "eagle_camera",
    "eagle_gyro",
    "eagle_motor_speeds",
    "eagle_sensors",
    "eagle_sonar",
    "low_altitude_turbulence",
    "push_002",
    "run",
    "run_numpy",
    "sensors_004",
    "simulate",
    "steps_003",
]
