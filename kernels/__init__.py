"""Hand-written Warp kernels of wmppi, one file per stage of the MPPI iteration.

- :mod:`wmppi.kernels.sampling`: Halton points, the normal mapping, spline noise, clamping.
- :mod:`wmppi.kernels.weighting`: discounted costs, importance weights and the adaptive beta.
- :mod:`wmppi.kernels.update`: the weighted mean, the covariance update and the time shift.
- :mod:`wmppi.kernels.analytic`: analytic dynamics models (point mass, unicycle) for MPPI without a simulator.
- :mod:`wmppi.kernels.xpbd`: ``FusedXPBD``'s delta applications; :mod:`wmppi.kernels.xpbd_lean` and
  :mod:`wmppi.kernels.xpbd_listed_mimics` are generated from Newton's XPBD solves by ``tools/vendor_newton_xpbd.py``.

Kernels hold no Python-side state: every input is an argument.
"""
