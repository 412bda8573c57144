"""One MPC problem over a horizon, condensed to its inputs and solved with DAQP, a dual
active-set solver for small dense QPs (benchmarks/mpc_solvers.py measures the choice against
OSQP, Clarabel and python-control's own nonlinear MPC on the same problems); the tracking MPC
(controllers/mpc.py) builds two of them."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import daqp
import numpy as np

# DAQP (ours): its default tolerances (primal 1e-6, far below what the commands need: 1e-4 rad
# of steer), and a cap on iterations so that a hard problem ends in a fallback rather than a
# late command (the QPs here take 1 to 10).
DAQP_SETTINGS: dict[str, Any] = {"iter_limit": 1000}
DAQP_OPTIMAL = 1
DAQP_STATUS = {1: "solved", 2: "solved with soft constraints", -1: "infeasible", -2: "cycling",
               -3: "unbounded", -4: "iteration limit", -5: "non-convex",
               -6: "overdetermined initial working set", -7: "time limit", -8: "unsupported"}


class HorizonQP:
    """One MPC problem over N stages, condensed to its inputs and solved with DAQP:

        min  sum_{k=1..N} 1/2 (x_k - r_k)' W_k (x_k - r_k) + sum_{k=0..N-1} 1/2 u_k' R u_k
        s.t. x_{k+1} = A_k x_k + B_k u_k + c_k  (x_0 given),
             lower <= x_k[i] <= upper for the bounded states i, and the same for every input,

    W_k = Q before the last stage and the terminal cost at it. Condensing: the stacked states
    X = [x_1 .. x_N] = S U + X_free, found by running the dynamics forward once for every
    input's unit move and once from x_0 with the affine terms (see _propagate); then the QP is
    in the N nu inputs alone: Hessian H = S' W_bar S + R_bar, linear cost
    f = S' W_bar (X_free - r), and the state bounds are rows of S. ``fixed``: (A, B, terminal)
    of a time-invariant problem, whose S, H and constraint rows are then computed once.
    """

    def __init__(self, steps: int, Q: np.ndarray, R: np.ndarray,
                 state_bounds: Mapping[int, tuple[float, float]],
                 input_bounds: Sequence[tuple[float, float]],
                 fixed: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None):
        N, nx, nu = steps, Q.shape[0], R.shape[0]
        self.steps, self.nx, self.nu = N, nx, nu
        n_u = N * nu
        self._n_u = n_u
        # What enters each stage, for every input's unit move and (last column) for the free
        # response: B_k in input k's columns at stage k + 1; x_0, then the c_k, in the last.
        self._inputs = np.zeros((N + 1, nx, n_u + 1))
        k, i, j = np.meshgrid(np.arange(N), np.arange(nx), np.arange(nu), indexing="ij")
        self._b_at = (((k + 1) * nx + i) * (n_u + 1) + k * nu + j).ravel()
        self._weights = np.zeros((N * nx, N * nx))  # W_bar, its terminal block set per solve
        for k in range(N - 1):
            self._weights[k * nx:(k + 1) * nx, k * nx:(k + 1) * nx] = Q
        self._terminal_block = slice((N - 1) * nx, N * nx)
        self._input_weights = np.kron(np.eye(N), R)  # R_bar
        # Bounds: the inputs' first (DAQP's simple bounds), then the bounded states' rows.
        self._bounded = np.array([k * nx + i for i in state_bounds for k in range(N)], dtype=int)
        self._state_lower = np.repeat([lo for lo, _ in state_bounds.values()], N).astype(float)
        self._state_upper = np.repeat([hi for _, hi in state_bounds.values()], N).astype(float)
        self._lower = np.concatenate([np.tile([lo for lo, _ in input_bounds], N),
                                      self._state_lower])
        self._upper = np.concatenate([np.tile([hi for _, hi in input_bounds], N),
                                      self._state_upper])
        self._free_map: np.ndarray | None = None
        if fixed is not None:
            A, B, terminal = fixed
            A = np.broadcast_to(A, (N, nx, nx))
            self._inputs.ravel()[self._b_at] = np.broadcast_to(B, (N, nx, nu)).ravel()
            S = _propagate(A, self._inputs)[1:, :, :n_u].reshape(N * nx, n_u)
            self._fixed_states, self._fixed_hessian = S, self._hessian(S, terminal)
            self._fixed_rows = np.ascontiguousarray(S[self._bounded])
            # The free response is linear in (x_0, c_0 .. c_{N-1}): its matrix, once.
            unit = np.eye((N + 1) * nx).reshape(N + 1, nx, (N + 1) * nx)
            self._free_map = _propagate(A, unit)[1:].reshape(N * nx, (N + 1) * nx)
        self.objective = math.nan  # DAQP's objective of the last solve (without the constant)
        self._problem: tuple[np.ndarray, ...] | None = None  # see problem()

    def _hessian(self, S: np.ndarray, terminal: np.ndarray) -> np.ndarray:
        """H = S' W_bar S + R_bar, with ``terminal`` as W_N; keeps S' W_bar for f."""
        self._weights[self._terminal_block, self._terminal_block] = terminal
        self._s_weighted = S.T @ self._weights
        return self._s_weighted @ S + self._input_weights

    def solve(self, x0: np.ndarray, c: np.ndarray, x_ref: np.ndarray,
              A: np.ndarray | None = None, B: np.ndarray | None = None,
              terminal: np.ndarray | None = None,
              state_bounds: tuple[np.ndarray, np.ndarray] | None = None
              ) -> tuple[str, np.ndarray | None, np.ndarray | None]:
        """(status, states x_1..x_N (N, nx), inputs (N, nu)) from ``x0``, the affine terms
        ``c`` (N, nx) and the references ``x_ref`` (N, nx) of x_1..x_N; a time-varying problem
        also takes A (N, nx, nx), B (N, nx, nu) and the terminal cost (nx, nx). The solution
        is None unless DAQP found the optimum. ``state_bounds``: (lower, upper) of the bounded
        states for this solve (each stage of each, in the constructor's order), in place of
        the constructor's."""
        N, nx, n_u = self.steps, self.nx, self._n_u
        if self._free_map is not None:
            free = self._free_map @ np.concatenate((x0, c.ravel()))
            S, H, rows = self._fixed_states, self._fixed_hessian, self._fixed_rows
        else:
            assert A is not None and B is not None and terminal is not None
            inputs = self._inputs
            inputs.ravel()[self._b_at] = B.ravel()
            inputs[0, :, n_u], inputs[1:, :, n_u] = x0, c
            condensed = _propagate(A, inputs)[1:].reshape(N * nx, n_u + 1)
            S, free = condensed[:, :n_u], condensed[:, n_u]
            H = self._hessian(S, terminal)
            rows = S[self._bounded]
        f = self._s_weighted @ (free - x_ref.ravel())
        free_bounded = free[self._bounded]
        state_lower, state_upper = (state_bounds if state_bounds is not None
                                    else (self._state_lower, self._state_upper))
        np.subtract(state_lower, free_bounded, out=self._lower[n_u:])
        np.subtract(state_upper, free_bounded, out=self._upper[n_u:])
        self._problem = (H, f, rows, self._lower, self._upper)
        u, self.objective, flag, _ = daqp.solve(H, f, rows, self._upper, self._lower,
                                                **DAQP_SETTINGS)
        status = DAQP_STATUS.get(flag, f"DAQP exit flag {flag}")
        if flag != DAQP_OPTIMAL:
            return status, None, None
        X = S @ u + free
        return status, X.reshape(self.steps, nx), u.reshape(self.steps, self.nu)

    def problem(self) -> tuple[np.ndarray, ...]:
        """(H, f, G, lower, upper) of the QP as last solved, min 1/2 z'Hz + f'z s.t.
        lower[:n] <= z <= upper[:n] (n = N nu) and lower[n:] <= G z <= upper[n:], copies: the
        same problem for another solver (benchmarks/mpc_solvers.py)."""
        assert self._problem is not None, "no solve yet"
        return tuple(np.array(a) for a in self._problem)


def _propagate(A: np.ndarray, inputs: np.ndarray) -> np.ndarray:
    """X (N + 1, nx, m): X_0 = inputs_0, X_{k+1} = A_k X_k + inputs_{k+1}, for m columns at
    once. A loop of small products: BLAS's triangular solve of the same system is faster alone
    but runs a second thread at these sizes (measured: twice the CPU time of its wall time)."""
    X = np.empty_like(inputs)
    X[0] = inputs[0]
    for k in range(len(A)):
        np.add(A[k] @ X[k], inputs[k + 1], out=X[k + 1])
    return X
