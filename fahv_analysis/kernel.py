"""The one decorator for compiled model and controller equations.

``@kernel`` is ``numba.njit(cache=True, error_model="numpy")``: machine code, cached on
disk, IEEE semantics for division (``x/0`` gives inf or nan instead of raising, as numpy
does; python-control evaluates block outputs on intermediate inputs while it resolves the
interconnect, and those values are discarded). Kernels take scalars (float or complex, for
complex-step derivatives) and float64 arrays of parameters.
"""

from __future__ import annotations

from numba import njit

kernel = njit(cache=True, error_model="numpy")
