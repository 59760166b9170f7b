"""wmppi: sampling-based MPC (MPPI) on hand-written Warp kernels, with Newton's batched worlds as the model.

The MPPI core (:class:`MPPI`, :class:`MPPIConfig`) is dynamics-agnostic: it sees the dynamics only through
the :class:`Rollout` seam. Importing this package does not import Newton.
"""

from wmppi.config import ConfigError, MPPIConfig
from wmppi.mppi import MPPI, MPPIDiagnostics
from wmppi.rollout import Rollout

__all__ = ["MPPI", "MPPIConfig", "MPPIDiagnostics", "ConfigError", "Rollout"]
__version__ = "0.1.0"
