"""The dynamics seam of MPPI: anything that turns K control sequences into costs."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import warp as wp

__all__ = ["Rollout"]


@runtime_checkable
class Rollout(Protocol):
    """Rolls K control sequences out from the current start state and writes their costs.

    The MPPI core knows nothing else about the dynamics: an analytic kernel, K Newton worlds or
    anything else can stand behind this method. It is called once per iteration and may be recorded in
    a captured graph, so it must only launch device work on arrays that live as long as the object
    (no host synchronisation, no allocation, no reading of device values on the host).
    """

    def rollout(
        self,
        controls: wp.array3d[float],
        step_costs: wp.array2d[float],
        terminal_costs: wp.array[float],
    ) -> None:
        """Roll out every sample and write its costs.

        Args:
            controls: ``(K, T, nu)`` sampled controls, in control units.
            step_costs: ``(K, T)`` output, the running cost ``c_t(k)`` of each step (undiscounted).
            terminal_costs: ``(K,)`` output, the terminal cost of each sample (0 if there is none).
        """
        ...
