"""varact: path following of planar marine robots whose actuation changes during a mission.

Sub-packages
------------
plant
    Thrusters, efficiencies, actuator model, dynamics, vehicle integration, presets.
guidance
    Paths, the virtual-target path-following errors, laws C and C' as task stacks.
allocation
    Allocation problems, the allocator registry and the built-in allocators.
control
    The controller: guidance, allocation problem and allocator in one step (for any loop).
sim
    Closed loop, scenario files, metrics, campaigns.
viz
    Matplotlib figures.
bench
    Benchmarks (``varact bench``).
"""

from varact.errors import (
    AllocationError,
    GuidanceError,
    LawUnavailableError,
    ValidationError,
    VaractError,
)

__version__ = "0.1.0"

__all__ = [
    "AllocationError",
    "GuidanceError",
    "LawUnavailableError",
    "ValidationError",
    "VaractError",
    "__version__",
]
