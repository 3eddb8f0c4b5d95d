"""Guidance: paths, the virtual target, the approach angle and laws C and C' as task stacks.

Data flow: a :class:`VirtualTarget` on a path gives the path-following errors
(:class:`PathErrors`); a law (:class:`LawC` for two or more non-colinear thrusters,
:class:`LawCPrime` for colinear ones with a preferential direction of motion,
:class:`LawVectoring` for colinear ones without) turns them into a :class:`TaskStack` of
tasks on the body accelerations ``(u_dot, v_dot, r_dot)``, which allocation turns into
thruster forces.
:class:`LawSelector` picks the law from the current actuation matrix.

Equations: DESIGN.md (section guidance) and the source report, sections 2.1-3.3.
"""

from varact.guidance import paths
from varact.guidance.approach import ApproachAngle
from varact.guidance.follower import PathFollower
from varact.guidance.frenet import (
    course_error,
    error_accelerations,
    error_rates,
    frenet_errors,
    target_acceleration,
    target_rate,
    wrap_angle,
)
from varact.guidance.kinematic import KinematicCourseLaw, lyapunov
from varact.guidance.law_c import LawC
from varact.guidance.law_c_prime import ForwardTurnModel, LawCPrime, preferential_direction_factor
from varact.guidance.law_vectoring import LawVectoring
from varact.guidance.orientation import (
    AlongPath,
    FacePoint,
    FixedHeading,
    OrientationContext,
    OrientationTarget,
)
from varact.guidance.paths import (
    Arc,
    Circle,
    Composite,
    Line,
    Parametric,
    Path,
    PathPoint,
    Spline,
    seed_test_curve,
)
from varact.guidance.selector import (
    LawDecision,
    LawSelector,
    SwitchEvent,
    actuation_measures,
    forward_axis,
    lateral_capability,
)
from varact.guidance.speed import SpeedReference
from varact.guidance.tasks import Task, TaskStack
from varact.guidance.virtual_target import END_BEHAVIOURS, PathErrors, VirtualTarget

__all__ = [
    "END_BEHAVIOURS",
    "AlongPath",
    "ApproachAngle",
    "Arc",
    "Circle",
    "Composite",
    "FacePoint",
    "FixedHeading",
    "ForwardTurnModel",
    "KinematicCourseLaw",
    "LawC",
    "LawCPrime",
    "LawDecision",
    "LawVectoring",
    "LawSelector",
    "Line",
    "OrientationContext",
    "OrientationTarget",
    "Parametric",
    "Path",
    "PathErrors",
    "PathFollower",
    "PathPoint",
    "SpeedReference",
    "Spline",
    "SwitchEvent",
    "Task",
    "TaskStack",
    "VirtualTarget",
    "actuation_measures",
    "course_error",
    "error_accelerations",
    "error_rates",
    "forward_axis",
    "frenet_errors",
    "lateral_capability",
    "lyapunov",
    "paths",
    "preferential_direction_factor",
    "seed_test_curve",
    "target_acceleration",
    "target_rate",
    "wrap_angle",
]
