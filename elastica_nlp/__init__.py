"""elastica_nlp: a guidewire as a planar elastica in a channel with friction (Liu & Chen 2012).

Quasi-static equilibria are multiple-shooting NLPs in CasADi solved by Ipopt; a stepper carries
the path-dependent friction state and locates contact-pattern transitions exactly.
"""

from ._version import __version__ as __version__
from .drivers.paths import (
    MaxInsertion,
    Path,
    displacement_history,
    load_unload,
    max_insertion,
    sinusoid,
    sinusoid_input,
)
from .mechanics.detector import Detection, DetectionError, Detector, DetectorOptions, detect
from .mechanics.equilibrium import (
    EquilibriumError,
    Guess,
    Reference,
    StepResult,
    arc_guess,
    solve_equilibrium,
)
from .mechanics.patterns import ClampMode, Contact, Control, Pattern, WallMode
from .model.inputs import CircularChannel, Discretisation, Friction, SolverOptions, Wall
from .model.units import PAPER_BENCH, PhysicalSetup
from .runtime.progress import Progress, progress_bar
from .stepping.events import Event, EventKey, EventKind
from .stepping.stepper import StepOutcome, Stepper, StepperError, StepperState
from .studies.calibrate import Calibration, CalibrationError, NonIdentifiableWarning, calibrate
from .studies.measurements import Measurements, MeasurementsError, read_measurements
from .studies.sensitivity import (
    MaxInsertionSensitivity,
    PathSensitivity,
    SensitivityError,
    SinusoidSensitivity,
    load_unload_sensitivities,
    max_insertion_sensitivities,
    path_sensitivities,
    sensitivity_columns,
    sinusoid_sensitivities,
)

__all__ = [
    "Calibration",
    "CalibrationError",
    "CircularChannel",
    "ClampMode",
    "Contact",
    "Control",
    "Detection",
    "DetectionError",
    "Detector",
    "DetectorOptions",
    "Discretisation",
    "EquilibriumError",
    "Event",
    "EventKey",
    "EventKind",
    "Friction",
    "Guess",
    "MaxInsertion",
    "MaxInsertionSensitivity",
    "Measurements",
    "MeasurementsError",
    "NonIdentifiableWarning",
    "PAPER_BENCH",
    "Path",
    "PathSensitivity",
    "Pattern",
    "PhysicalSetup",
    "Progress",
    "Reference",
    "SensitivityError",
    "SinusoidSensitivity",
    "SolverOptions",
    "StepOutcome",
    "StepResult",
    "Stepper",
    "StepperError",
    "StepperState",
    "Wall",
    "WallMode",
    "arc_guess",
    "calibrate",
    "detect",
    "displacement_history",
    "load_unload",
    "load_unload_sensitivities",
    "max_insertion",
    "progress_bar",
    "max_insertion_sensitivities",
    "path_sensitivities",
    "read_measurements",
    "sensitivity_columns",
    "sinusoid",
    "sinusoid_input",
    "sinusoid_sensitivities",
    "solve_equilibrium",
]
