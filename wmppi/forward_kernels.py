"""Forward-only copies of a library's kernels, each alone in its own Warp module.

Warp compiles a whole module when one of its kernels is first launched, with the adjoint of every kernel unless
the module turns it off. Newton's XPBD module holds 19 kernels; the fused XPBD step launches a few of them and
never differentiates them. A copy made here compiles just that kernel's forward code: the same function, so the
same results, at a fraction of the compile (``benchmarks/bench_cold_start.py`` prints the modules).
"""

from __future__ import annotations

import warp as wp

__all__ = ["forward_only"]

_COPIES: dict = {}


def forward_only(kernel: wp.Kernel, options: dict | None = None) -> wp.Kernel:
    """``kernel`` without its adjoint, in a module of its own compiled with ``options`` (e.g. the
    ``deterministic`` mode the kernel's own module would use). The copy keeps the kernel's key and is made once
    per kernel and options."""
    options = dict(options or {})
    key = (kernel.func, tuple(sorted((name, str(value)) for name, value in options.items())))
    copy = _COPIES.get(key)
    if copy is None:
        # the unique module's name holds the hash of its code and options: one module per kernel and options
        copy = wp.kernel(kernel.func, name=kernel.key, enable_backward=False, module="unique",
                         module_options=options)
        _COPIES[key] = copy
    return copy
