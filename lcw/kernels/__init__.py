"""Compiled (Numba) arithmetic: the bottom layer, imported by the model, the prediction and the simulator.

- :mod:`lcw.kernels.point_mass`: the point-mass dynamics of the walker (eqs. 1-3 with the stance foot at
  rest, their partial derivatives, the impact of eq. 7): the one implementation shared by the compiled
  prediction (:mod:`lcw.planning.prediction`) and the compiled integrator (:mod:`lcw.sim.dopri`).
- :mod:`lcw.kernels.polynomial`: the leg reference polynomial and its derivatives.
- :mod:`lcw.kernels.laws`: the closed-loop right-hand sides of the two control laws that can be integrated
  compiled (the RHC's leg tracking, the HZD baseline's output zeroing), chosen by the type of their
  arguments. The Python law objects that own these arguments live with their controllers
  (:class:`lcw.planning.TrackingLaw`, :class:`lcw.baselines.hzd.HZDLaw`).

Every kernel here has an independent reference implementation on Pinocchio, and the tests compare them.
The kernels are compiled once per machine and cached next to the sources (``cache=True``).
"""

from __future__ import annotations

try:  # Numba is a dependency of lcw; without it the Pinocchio paths are used
    from numba import njit

    AVAILABLE = True
except ImportError:  # pragma: no cover - exercised only on installs without numba
    AVAILABLE = False

    def njit(*args, **kwargs):  # noqa: ANN201, ANN002, ANN003 - stand-in decorator
        def wrap(f):  # noqa: ANN001, ANN202
            return f

        return wrap if not args or not callable(args[0]) else args[0]


__all__ = ["AVAILABLE", "njit"]
