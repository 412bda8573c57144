"""The plants of the two PID loops, from the fits of controllers/identification.py, with the
dead time as a Pade approximation and half the control period added to it (the zero-order hold
of a sampled controller delays the signal by about dt/2 on average):

    speed loop    G(s) = K e^{-(theta + dt/2) s} / (tau s + 1)             [m/s per pedal unit]
    heading loop  G(s) = (v/L) e^{-(theta + dt/2) s} / (s (tau s + 1))     [rad per rad steer]
"""

from __future__ import annotations

import control as ct

from .identification import FOPDTFit, SteeringFit

DEFAULT_DT = 0.05  # s, control period of the environment
PADE_ORDER = 4  # order of the dead-time approximation: accurate well past the crossover


# A dead time this short [s] is none: far below the 5 ms physics step, and its Pade poles
# (about -2 order / delay) overflow the zero-order-hold discretisation to NaN. A fit whose dead
# time sits at its bound of 0 can end a rounding error above it (8.7e-17 s, measured), which
# depends on the CPU's floating point.
NEGLIGIBLE_DELAY_S = 1e-6


def delay_tf(delay: float, order: int = PADE_ORDER) -> ct.TransferFunction:
    """Pade approximation of e^{-delay s} (delay [s]); 1 for no delay (or a negligible one)."""
    if delay < 0:
        raise ValueError(f"delay must be >= 0 s, got {delay}")
    if delay < NEGLIGIBLE_DELAY_S:
        return ct.tf([1.0], [1.0])
    num, den = ct.pade(delay, order)
    return ct.tf(num, den)


def speed_plant(
    fit: FOPDTFit, dt: float = DEFAULT_DT, pade_order: int = PADE_ORDER
) -> ct.TransferFunction:
    """G(s) = K e^{-(theta + dt/2) s} / (tau s + 1): speed [m/s] per pedal unit.

    ``dt`` [s] is the control period whose hold adds dt/2 of delay; dt=0 gives the bare plant
    (for a simulation that samples it itself, as ``simulate_discrete_pid`` does).
    """
    return ct.tf([fit.K], [fit.tau, 1.0]) * delay_tf(fit.theta + dt / 2.0, pade_order)


def heading_plant(
    fit: SteeringFit, speed: float, dt: float = DEFAULT_DT, pade_order: int = PADE_ORDER
) -> ct.TransferFunction:
    """G(s) = (v/L) e^{-(theta + dt/2) s} / (s (tau s + 1)): heading [rad] per steering [rad]
    at speed ``v`` [m/s]. ``dt`` as in ``speed_plant``."""
    if speed <= 0:
        raise ValueError(f"speed must be > 0 m/s, got {speed}")
    rational = ct.tf([speed / fit.L], [fit.tau, 1.0, 0.0])
    return rational * delay_tf(fit.theta + dt / 2.0, pade_order)

