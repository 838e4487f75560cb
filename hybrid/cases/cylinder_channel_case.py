"""The ``cylinder-channel`` case: Schäfer-Turek 2D-1, SPH around the cylinder, FV over the
channel (:mod:`hybrid.cases.cylinder_channel`), reported as Cd, Cl and Delta p."""
from __future__ import annotations

from hybrid.cases.registry import register_case
from hybrid.simulation.case import Case, Parameter


@register_case(
    "cylinder-channel",
    description="Schäfer-Turek 2D-1 (Re = 20): a cylinder in a channel, SPH in a box around "
                "it, FV over the rest; drag, lift and pressure difference against the benchmark",
    parameters=(
        Parameter("d_over_dx", int, 10, "particles across the cylinder's diameter (D/dx), "
                  "a multiple of 10", "particles", 10, 200, cli_flag="resolution"),
        Parameter("um", float, 0.3, "centre speed of the parabolic inflow", "m/s", 0.01, 3.0),
    ),
    stop_time=8.0, max_stop_time=1e3, time_unit="s",
    requires=("hybrid.cases.cylinder_channel",))
def cylinder_channel_case(d_over_dx: int = 10, um: float = 0.3) -> Case:
    from hybrid.cases.cylinder_channel import make_cylinder_channel

    return make_cylinder_channel(d_over_dx, um)
