"""Tracking model predictive control: the alternative to the PID pair.

The MPC follows the same sub-trajectory as the PID tracker (the planner's ``LanePath`` and the
jerk-limited ``SpeedReference``) and keeps the steering angle, steering rate, acceleration and
jerk of its commands inside limits. Pure numerical code (numpy, python-control, DAQP): the env
passes the ego's state in and applies the commands it gets back; the plant models come in as
numbers (the gains file's provenance, written by ``hrl-mujoco tune-pid``).

The model, at the MPC's sample period dt, for commands held over a period (rate form: the
inputs are the commands' changes, so the steer-rate and jerk limits are bounds on inputs and
the steer and acceleration limits bounds on states; every constraint is a simple bound; with
a sample period of several control periods the tracker spreads each change over them, which
the model takes as made at the start):

Longitudinal, linear time-invariant; the identified speed loop (see SpeedModel) with the
pedal chosen to give the planned acceleration:
    state [v (m/s), a (m/s^2): the acceleration command held over the last period]
    input d_a (m/s^2)          v' = a_cmd,  a_cmd = a + d_a

Lateral, linear time-varying: linearised along the reference path at the speeds the
longitudinal plan predicts (one set of matrices per stage of the horizon):
    state [e_y (m): cross-track error of the centre of gravity (CG), left +,
           e_psi (rad): heading error to the path's tangent,
           delta_eff (rad): front-wheel angle after the steering actuator's lag,
           delta (rad): steering command held over the last period]
    input d_delta (rad)        delta_cmd = delta + d_delta
    steering lag (identified; its dead time folded into the lag, tau + theta = 42 ms):
        delta_eff' = (delta_cmd - delta_eff) / (tau + theta)
    kinematic bicycle at the CG (wheelbase L identified, CG to rear axle b the vehicle's),
    linearised about the path's own steering delta_r = atan(L kappa) at stage speed u_k:
        e_psi' = g (delta_eff - delta_r),              g = u_k / (L cos^2 delta_r)
        e_y'   = u_k e_psi + b g (delta_eff - delta_r) + b u_k kappa    (the CG's side-slip)

The reference path is a ``LanePath`` on the straight road (x along the road) or a
``FrenetPath`` (controllers/curved_path.py): the same kind of path in a curved lane's frame,
whose reference curvature kappa at each stage comes from both the lane's centre line and the
path's offset from it; a straight centre line gives the LanePath's numbers to the bit.

Discretisation is exact for held commands (zero-order hold): python-control's ``c2d`` of the
lag with two integrators behind it gives the integral and double integral of delta_eff over a
period, which enter e_psi and e_y with the stage's u_k and g; so every stage's matrices are
exact without a matrix exponential per stage. Terminal costs are discrete Riccati solutions
(``control.dare``) of the straight-road model: the longitudinal one once, the lateral one on a
grid of speeds (solved when first needed, then interpolated).

Each sample period is two QPs, each condensed to its N inputs (the states eliminated through
the dynamics, see HorizonQP in controllers/mpc_qp.py) and solved from scratch with DAQP, a dual
active-set solver for small dense QPs (benchmarks/mpc_solvers.py measures the choice against
OSQP, Clarabel and python-control's own nonlinear MPC on the same problems). The longitudinal
QP's matrices never change, so its condensed Hessian and constraint rows are computed once.
The identified plants (SpeedModel, SteeringModel) and their small simulator (IdentifiedCar)
are in controllers/mpc_models.py; every name stays importable from here.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass

import control as ct
import numpy as np

from .curved_path import FrenetPath
from .mpc_models import (  # noqa: F401  (IdentifiedCar, models_from_provenance: callers')
    IdentifiedCar,
    SpeedModel,
    SteeringModel,
    models_from_provenance,
)
from .mpc_qp import DAQP_OPTIMAL, DAQP_SETTINGS, DAQP_STATUS, HorizonQP  # noqa: F401  (DAQP_*)
from .tracking import HOLD_SPEED, LanePath, SpeedReference

EY, EPSI, DEFF, STEER = range(4)  # lateral states
SPEED, ACCEL = range(2)  # longitudinal states

# Lateral terminal costs are solved at these speeds [m/s] when the MPC is built (about 15 ms
# each) and interpolated: geometric, 20% apart, 0.5 to 30 m/s. Below 0.5 m/s the lateral
# states can hardly be steered (none at 0 m/s: no Riccati solution), and the terminal cost of
# 0.5 m/s stands for slower ones.
TERMINAL_SPEED_MIN, TERMINAL_SPEED_RATIO, TERMINAL_SPEEDS = 0.5, 1.2, 24


@dataclass(frozen=True)
class MPCWeights:
    """Stage-cost weights, each 1 / scale^2 of its term: an error of one scale costs 1."""

    lateral: float  # 1/m^2, cross-track error
    heading: float  # 1/rad^2, heading error (to the tangent less the CG's side-slip)
    steer: float  # 1/rad^2, steering command off the path's own steering
    steer_rate: float  # s^2/rad^2
    speed: float  # s^2/m^2, speed off the reference
    accel: float  # s^4/m^2, acceleration command off the reference's
    jerk: float  # s^6/m^2


@dataclass(frozen=True)
class MPCLimits:
    """Bounds on the commands (hard constraints of the QPs)."""

    steer: float  # rad, |steering command|
    steer_rate: float  # rad/s
    accel: float  # m/s^2, the acceleration command is at most this
    decel: float  # m/s^2, ... and at least -decel
    jerk: float  # m/s^3


@dataclass
class MPCResult:
    """One solve: the commands for the next sample period, or why there are none."""

    ok: bool  # False: no usable solution (``status`` says why; the caller falls back)
    status: str
    steer: float = 0.0  # rad, steering command held over the next period
    accel: float = 0.0  # m/s^2, acceleration command held over the next period
    predicted: np.ndarray | None = None  # (steps + 1, 2): x, y [m] of the CG along the horizon
    seconds: float = 0.0  # wall time of the whole solve (reference, updates, both QPs)
    cpu_seconds: float = 0.0  # the same in this thread's CPU time (without the time other
    #                           processes had the core: what a core of its own would take)


class _Clock:
    """Wall and thread CPU time since it was made."""

    def __init__(self) -> None:
        self.wall, self.cpu = time.perf_counter(), time.thread_time()

    def stamp(self, result: MPCResult) -> MPCResult:
        result.seconds = time.perf_counter() - self.wall
        result.cpu_seconds = time.thread_time() - self.cpu
        return result


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class TrackingMPC:
    """Both QPs of a sample period; ``solve`` runs the longitudinal one, then the lateral one
    linearised at the speeds the first predicts."""

    def __init__(self, speed: SpeedModel, steering: SteeringModel, weights: MPCWeights,
                 limits: MPCLimits, dt: float, steps: int):
        if dt <= 0 or steps < 2:
            raise ValueError(f"MPC needs a sample period > 0 s and >= 2 steps, got {dt}, {steps}")
        self.speed_model, self.steering, self.limits = speed, steering, limits
        self.dt, self.steps = dt, steps
        self._discretise(steering, dt)
        # Rates: d_delta / dt and d_a / dt are the steer rate and the jerk.
        self.lateral_Q = np.diag([weights.lateral, weights.heading, 0.0, weights.steer])
        self.lateral_R = np.array([[weights.steer_rate / dt ** 2]])
        lon_Q = np.diag([weights.speed, weights.accel])
        lon_R = np.array([[weights.jerk / dt ** 2]])
        lon_A, lon_B = self._longitudinal
        lon_P, _, _ = ct.dare(lon_A, lon_B, lon_Q, lon_R)
        self.longitudinal = HorizonQP(
            steps, lon_Q, lon_R,
            {ACCEL: (-limits.decel, limits.accel)}, [(-limits.jerk * dt, limits.jerk * dt)],
            fixed=(lon_A, lon_B, np.asarray(lon_P)))
        self.lateral = HorizonQP(
            steps, self.lateral_Q, self.lateral_R,
            {STEER: (-limits.steer, limits.steer)},
            [(-limits.steer_rate * dt, limits.steer_rate * dt)])
        self._lon_c = np.zeros((steps, 2))  # no affine term in the longitudinal model
        self._lon_ref = np.zeros((steps, 2))
        self._terminal_speeds = TERMINAL_SPEED_MIN * TERMINAL_SPEED_RATIO ** np.arange(
            TERMINAL_SPEEDS)
        self._terminal = np.array([self._riccati(v) for v in self._terminal_speeds])
        self._terminal_steps = np.diff(self._terminal, axis=0)  # for the interpolation

    # --- models -----------------------------------------------------------------------------
    def _discretise(self, steering: SteeringModel, dt: float) -> None:
        lag = steering.tau + steering.theta
        # States: double integral, integral of delta_eff, delta_eff; input delta_cmd (held).
        chain = ct.ss([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0 / lag]],
                      [[0.0], [0.0], [1.0 / lag]], np.eye(3), np.zeros((3, 1)))
        d = ct.c2d(chain, dt, method="zoh")
        ad, bd = np.asarray(d.A), np.asarray(d.B)[:, 0]
        # Over one period from (delta_eff0, delta_cmd), the integrals starting at 0:
        i2e, i2c = ad[0, 2], bd[0]  # double integral of delta_eff [rad s^2]
        i1e, i1c = ad[1, 2], bd[1]  # integral of delta_eff [rad s]
        le, lc = ad[2, 2], bd[2]  # delta_eff at the end of the period
        # A lateral stage's matrices: the entries that never change, and the rest as linear
        # combinations of the stage factors (u, g u, g, g delta_r u, g delta_r, u kappa) for
        # A[EY, EPSI], A[EY, DEFF], A[EY, STEER], A[EPSI, DEFF], A[EPSI, STEER], c[EY], c[EPSI]
        # (see the module's docstring; b is the CG's distance to the rear axle).
        b = steering.cg_to_rear
        template = np.zeros((1, 4, 4))
        template[0, EY, EY] = template[0, EPSI, EPSI] = template[0, STEER, STEER] = 1.0
        template[0, DEFF, DEFF], template[0, DEFF, STEER] = le, lc
        self._stage_template = template
        self._stage_entries = [4 * EY + EPSI, 4 * EY + DEFF, 4 * EY + STEER, 4 * EPSI + DEFF,
                               4 * EPSI + STEER]
        self._stage_coefficients = np.array([
            [dt, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],  # u
            [0.0, i2e, i2c, 0.0, 0.0, 0.0, 0.0],  # g u
            [0.0, b * i1e, b * i1c, i1e, i1c, 0.0, 0.0],  # g
            [0.0, 0.0, 0.0, 0.0, 0.0, -dt * dt / 2.0, 0.0],  # g delta_r u
            [0.0, 0.0, 0.0, 0.0, 0.0, -b * dt, -dt],  # g delta_r
            [0.0, 0.0, 0.0, 0.0, 0.0, b * dt, 0.0]])  # u kappa
        # v' = a_cmd, a_cmd = a + d_a held over the period: states (v, a), input d_a.
        integrator = ct.c2d(ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]]), dt, method="zoh")
        v_gain = float(np.asarray(integrator.B)[0, 0])  # = dt
        self._longitudinal = (np.array([[1.0, v_gain], [0.0, 1.0]]),
                              np.array([[v_gain], [1.0]]))

    def lateral_matrices(self, u: np.ndarray, delta_r: np.ndarray, kappa: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A (n, 4, 4), B (n, 4, 1), c (n, 4) of x+ = A x + B d_delta + c for stages of speed
        ``u`` [m/s], path steering ``delta_r`` [rad] and curvature ``kappa`` [1/m]."""
        n = len(u)
        g = u / (self.steering.L * np.cos(delta_r) ** 2)
        g_delta = g * delta_r
        # The entries that vary, linear in these stage factors (see _stage_coefficients).
        factors = np.stack((u, g * u, g, g_delta * u, g_delta, u * kappa), axis=1)
        values = factors @ self._stage_coefficients
        A = np.repeat(self._stage_template, n, axis=0)
        A.reshape(n, 16)[:, self._stage_entries] = values[:, :5]
        c = np.zeros((n, 4))
        c[:, :2] = values[:, 5:]
        return A, A[:, :, STEER:].copy(), c  # B: the command acts as the held one does

    def lateral_terminal_cost(self, speed: float) -> np.ndarray:
        """The straight-road Riccati cost-to-go at ``speed`` [m/s], interpolated on the grid."""
        grid = self._terminal_speeds
        s = min(max(speed, grid[0]), grid[-1])
        k = min(int(math.log(s / grid[0]) / math.log(TERMINAL_SPEED_RATIO)), len(grid) - 2)
        w = (s - grid[k]) / (grid[k + 1] - grid[k])
        return self._terminal[k] + w * self._terminal_steps[k]

    def _riccati(self, speed: float) -> np.ndarray:
        zero = np.zeros(1)
        A, B, _ = self.lateral_matrices(np.array([speed]), zero, zero)
        P, _, _ = ct.dare(A[0], B[0], self.lateral_Q, self.lateral_R)
        return np.asarray(P)

    def _steer_band(self, accel: float, u: np.ndarray, delta_r: np.ndarray, steer: float
                    ) -> tuple[np.ndarray, np.ndarray]:
        """Steering bounds per stage (N,): the path's steering ``delta_r`` plus or minus the
        kinematic bicycle's steer for a lateral acceleration ``accel`` [m/s^2] at the stage's
        speed, atan(L accel / u^2), within the steering limit; widened where the held command
        ``steer`` cannot reach the band at the rate limit, so that the bounds stay feasible."""
        lim, N = self.limits, self.steps
        margin = np.arctan(self.steering.L * accel / np.maximum(u, 0.1) ** 2)
        reach = lim.steer_rate * self.dt * np.arange(1, N + 1)
        lower = np.minimum(delta_r - margin, steer + reach)
        upper = np.maximum(delta_r + margin, steer - reach)
        return np.clip(lower, -lim.steer, lim.steer), np.clip(upper, -lim.steer, lim.steer)

    # --- one sample period ------------------------------------------------------------------
    def solve(self, x: float, y: float, yaw: float, speed: float, steer: float, accel: float,
              steer_lag_state: float, path: LanePath | FrenetPath, v_ref: np.ndarray,
              a_ref: np.ndarray) -> MPCResult:
        """One solve from the ego's CG (``x``, ``y`` [m], ``yaw`` [rad], ``speed`` [m/s]), the
        commands held now (``steer`` [rad], ``accel`` [m/s^2]), the steering lag's state
        [rad], the path, and the speed reference's next N values [m/s] and accelerations
        [m/s^2]. With a ``FrenetPath`` the pose is in its lane's frame (x = s, y = d, yaw the
        heading error to the centre line) and so is ``predicted``."""
        clock = _Clock()
        N, dt, lim = self.steps, self.dt, self.limits
        if not all(map(math.isfinite, (x, y, yaw, speed, steer, accel, steer_lag_state))):
            return clock.stamp(MPCResult(False, "non-finite state"))
        lon_ref = self._lon_ref  # read by the solve only, so one array serves every period
        lon_ref[:, SPEED], lon_ref[:, ACCEL] = v_ref, a_ref
        status, lon, _ = self.longitudinal.solve(np.array([speed, accel]), self._lon_c, lon_ref)
        if lon is None:
            return clock.stamp(MPCResult(False, f"longitudinal: {status}"))
        # Stage speeds (at the start of each period), and the path points the car reaches.
        u = np.empty(N)
        u[0], u[1:] = speed, lon[:-1, SPEED]
        np.maximum(u, 0.0, out=u)
        if isinstance(path, LanePath):
            x_on, e_y = path.project(x, y)
            steps = np.zeros(N + 1)  # the distances covered, from 0
            np.cumsum(u * dt, out=steps[1:])
            slope = path.slopes(x_on + steps[:-1])  # the uncorrected points: dx = ds cos(heading)
            np.cumsum(u * dt / np.sqrt(1.0 + slope * slope), out=steps[1:])
            px = x_on + steps
            py, heading, kappa = path.sample(px)
        else:  # in a curved lane's frame (controllers/curved_path.py)
            x_on, e_y, px, py, heading, kappa = path.horizon(x, y, u * dt)
        delta_r = np.arctan(self.steering.L * kappa)
        if not isinstance(path, LanePath):
            delta_r = delta_r + path.steer_bias  # the tyres' share beyond the bicycle's
        A, B, c = self.lateral_matrices(u, delta_r[:-1], kappa[:-1])
        x_ref = np.zeros((N, 4))  # on the path, heading off it by the CG's side-slip
        x_ref[:, EPSI] = -self.steering.cg_to_rear * kappa[1:]
        x_ref[:, DEFF] = x_ref[:, STEER] = delta_r[1:]
        x0 = np.array([e_y, wrap_angle(yaw - heading[0]), steer_lag_state, steer])
        bounds = None
        if not isinstance(path, LanePath) and path.lateral_accel_max is not None:
            bounds = self._steer_band(path.lateral_accel_max, u, delta_r[1:], steer)
        status, lat, _ = self.lateral.solve(x0, c, x_ref, A, B,
                                            self.lateral_terminal_cost(float(u[-1])), bounds)
        if lat is None:
            return clock.stamp(MPCResult(False, f"lateral: {status}"))
        steer_cmd, accel_cmd = float(lat[0, STEER]), float(lon[0, ACCEL])
        if not math.isfinite(steer_cmd + accel_cmd):
            return clock.stamp(MPCResult(False, "non-finite solution"))
        # The first moves, inside the limits also where DAQP's tolerance left them a hair out.
        steer_cmd = min(max(steer_cmd, -lim.steer), lim.steer)
        accel_cmd = min(max(accel_cmd, -lim.decel), lim.accel)
        e = np.empty(N + 1)
        e[0], e[1:] = e_y, lat[:, EY]
        predicted = np.empty((N + 1, 2))
        predicted[:, 0], predicted[:, 1] = px - e * np.sin(heading), py + e * np.cos(heading)
        return clock.stamp(MPCResult(True, status, steer_cmd, accel_cmd, predicted))


class MPCTracker:
    """The MPC in the PID tracker's place (``reset`` / ``set_target`` / ``__call__`` as
    WaypointTracker's): its own speed reference at the MPC's sample period, one solve per
    sample period (the commands held in between), the steering lag's state estimated from
    the commands, and the safe command when a solve fails.

    Fallback (an infeasible or failed solve, or a non-finite state): brake while holding the
    lane: steer with pure pursuit to the path's look-ahead point and ramp the acceleration
    command down to -decel at the jerk limit, so the fallback keeps every limit too. Failed
    solves are counted (``fallbacks``); the next sample period tries the MPC again.
    """

    def __init__(self, mpc: TrackingMPC, control_period: float, max_accel: float,
                 max_decel: float, max_jerk: float, lookahead_time: float, lookahead_min: float):
        periods = mpc.dt / control_period
        if abs(periods - round(periods)) > 1e-9 * periods or round(periods) < 1:
            raise ValueError(f"MPC sample period {mpc.dt} s must be a whole number of control "
                             f"periods ({control_period} s)")
        self.mpc, self.speed_model = mpc, mpc.speed_model
        self.every = round(periods)
        # The lag's decay per control period, for the steering estimate between solves.
        lag = mpc.steering.tau + mpc.steering.theta
        self._lag_step = 1.0 - math.exp(-control_period / lag)
        # The speed reference at the sample period, run N periods ahead (see _reference).
        self.speed_ref = SpeedReference(max_accel, max_decel, mpc.dt, max_jerk)
        self.lookahead_time, self.lookahead_min = lookahead_time, lookahead_min
        self.path: LanePath | FrenetPath = LanePath(0.0, 0.0, 0.0, 0.0)
        self.target_speed = 0.0
        # Counted until the caller takes them (hrl_mujoco/envs/actions.py, per env step):
        self.solve_seconds: list[float] = []  # each solve's wall time
        self.solve_cpu_seconds: list[float] = []  # ... and CPU time
        self.fallbacks = 0  # solves that failed (the safe command was used)
        self.reset(0.0)

    def reset(self, speed: float, steer: float = 0.0) -> None:
        self.speed_ref.reset(speed)
        self._reference_now = (speed, 0.0)  # the reference's value and acceleration now
        self._window: deque[tuple[float, float]] = deque()
        self._window_target = math.nan
        self.steer, self.accel, self.pedal = steer, 0.0, 0.0  # commands applied now
        self._change = (0.0, 0.0)  # per control period, towards the last sample's commands
        self.steer_lag_state = steer
        self.predicted: np.ndarray | None = None  # (N + 1, 2) x, y of the last plan
        self.status = "not run"
        self._period = 0

    def set_target(self, path: LanePath | FrenetPath, target_speed: float) -> None:
        self.path = path
        self.target_speed = target_speed

    def __call__(self, x: float, y: float, yaw: float, speed: float) -> tuple[float, float, float]:
        """(steer [rad], throttle [0..1], brake [0..1]) for one control period."""
        if self._period % self.every == 0:
            self._sample(x, y, yaw, speed)
        self._period += 1
        # A sample's change spread evenly over its control periods (at once when the sample
        # period is the control period), so the rate limits hold per control period too.
        self.steer += self._change[0]
        self.accel += self._change[1]
        self.steer_lag_state += (self.steer - self.steer_lag_state) * self._lag_step
        if self.status == "hold":
            self.pedal = -1.0
        else:
            self.pedal = min(max(self.speed_model.pedal(self.accel, speed), -1.0), 1.0)
        if self.pedal >= 0.0:
            return self.steer, self.pedal, 0.0
        return self.steer, 0.0, -self.pedal

    def _sample(self, x: float, y: float, yaw: float, speed: float) -> None:
        v_ref, a_ref = self._reference()
        if v_ref[0] <= 0.0 and speed < HOLD_SPEED:
            # Stopped with nothing to do: held on the full brake as the PID tracker does (the
            # car at rest, its model acceleration zero); no solve needed.
            steer, accel, self.status = self.steer, 0.0, "hold"
        else:
            result = self.mpc.solve(x, y, yaw, speed, self.steer, self.accel,
                                    self.steer_lag_state, self.path, v_ref, a_ref)
            self.solve_seconds.append(result.seconds)
            self.solve_cpu_seconds.append(result.cpu_seconds)
            self.status = result.status
            if result.ok:
                steer, accel, self.predicted = result.steer, result.accel, result.predicted
            else:
                self.fallbacks += 1
                steer, accel = self._fallback(x, y, yaw, speed)
                self.predicted = None
        self._change = ((steer - self.steer) / self.every, (accel - self.accel) / self.every)

    def _reference(self) -> tuple[np.ndarray, np.ndarray]:
        """The speed reference's next N values [m/s] and accelerations [m/s^2], one period on
        from the last sample's: the last window moved on by one step of the reference, which
        runs at the window's end (the same numbers as N steps from now, at the cost of one);
        rebuilt from the reference's present state when the target changes."""
        ref, target = self.speed_ref, self.target_speed
        if self._window and self._window_target == target:
            self._window.popleft()
            self._window.append((ref(target), ref.accel))
        else:
            ref.value, ref.accel = self._reference_now
            self._window = deque((ref(target), ref.accel) for _ in range(self.mpc.steps))
            self._window_target = target
        self._reference_now = self._window[0]
        window = np.array(self._window)
        return window[:, 0], window[:, 1]

    def _fallback(self, x: float, y: float, yaw: float, speed: float) -> tuple[float, float]:
        lim, dt = self.mpc.limits, self.mpc.dt
        accel = max(self.accel - lim.jerk * dt, -lim.decel)
        if not all(map(math.isfinite, (x, y, yaw, speed))):
            return self.steer, accel  # nothing to steer by: keep the wheel where it is
        lookahead = max(self.lookahead_min, self.lookahead_time * speed)
        x_on, _ = self.path.project(x, y)
        px = x_on + lookahead
        alpha = wrap_angle(math.atan2(self.path.y_at(px) - y, px - x) - yaw)
        wanted = math.atan(2.0 * self.mpc.steering.L * math.sin(alpha) / lookahead)
        step = lim.steer_rate * dt
        steer = min(max(wanted, self.steer - step, -lim.steer), self.steer + step, lim.steer)
        return steer, accel
