"""Coupled train–bridge time integration, batched over speeds.

The equations (Reiterer et al. 2023, §2; Guo et al. 2012, Eqs. 1–4)
------------------------------------------------------------------
Bridge modal coordinates q (n), body DOFs u (N: bounce and pitch of car bodies
and bogie frames), wheelsets w (m) in rigid contact with the rail::

    w_j = Σ_i q_i φ_i(x_j) + r_j(x_j)        (wheel on the bridge)
    w_j = r_j(x_j)                           (wheel on the approach track)

with x_j = s(t) − a_j the wheel's position and r_j the irregularity under it;
the train runs s(t) = v0·t + a·t²/2 at the speed v(t) = v0 + a·t (a constant
acceleration a per run, 0 for a constant speed, when x_j = v·t − a_j).
Writing E (n×m) = φ_i(x_j) on the bridge (0 off it), Ė = v·∂E/∂x,
Ë = v²·∂²E/∂x² + a·∂E/∂x, the wheel kinematics are w = Eᵀq + r,
ẇ = Eᵀq̇ + Ėᵀq + v r', ẅ = Eᵀq̈ + 2Ėᵀq̇ + Ëᵀq + v² r'' + a r'.  The vehicle
(M, C, K over [u; w]) and the contact forces P (downwards on the rail)::

    M_uu ü + C_uu u̇ + K_uu u + C_uw ẇ + K_uw w = F_u
    P = F_w − M_w ẅ − C_wu u̇ − C_ww ẇ − K_wu u − K_ww w
    M_B q̈ + C_B q̇ + K_B q = E P

so that the wheelset masses ride on the bridge and the static axle load,
primary spring and damper forces and wheelset inertia load it (Eq. 4).

Integration
-----------
Newmark's rule with β = 1/12, γ = 1/2 (Fox–Goodwin) and a fixed step dt: no
numerical damping and a fourth-order period error, so the higher bridge modes
keep their frequency at a 1 ms step, which the average-acceleration rule
(β = 1/4) does not.  The rule is conditionally
stable (ω·dt < √6); the step is kept below ``OMEGA_DT_MAX``/ω_max, with ω_max
the highest bridge mode or vehicle frequency (:func:`stable_step`).  The effective
matrix of the coupled step has a constant vehicle block A_uu and a small
time-varying bridge block; eliminating the vehicle by its Schur complement
leaves, at every step, one n×n solve per speed, and every matrix that involves
the vehicle (A_uu⁻¹ and its products with the suspension couplings) is
computed once.  All speeds of a batch advance in lock-step with the same dt,
so each step is a handful of matrix products over the whole batch; a batch
shrinks as its faster (shorter) runs finish.

The run starts in static equilibrium with every axle on the approach track
(irregularity faded in smoothly ahead of the train), so no spurious transient
is excited, and goes on after the last axle has left so that the bridge's
free vibration is recorded.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from sim.bridge import Bridge
from sim.train import Train

__all__ = ["CoupledModel", "TrackInput", "integrate_batch", "stable_step", "BETA", "GAMMA"]

BETA = 1.0 / 12.0
GAMMA = 0.5
#: Largest ω·dt allowed (rad): the Fox–Goodwin rule is stable for ω·dt < √6 ≈ 2.45.
OMEGA_DT_MAX = 1.0


@dataclass(frozen=True, eq=False)
class TrackInput:
    """Irregularity under every wheel as piecewise cubics on a uniform grid.

    ``coef[p, k]`` holds the cubic (c0 t³ + c1 t² + c2 t + c3, t = x − x_k) of
    profile p on interval k; wheel j uses profile ``wheel_profile[j]``, or,
    when the input differs from run to run, run b's wheel j uses
    ``wheel_profile[b, j]`` (runs in the order of the batch's speeds; a batch
    whose last runs have finished evaluates its first ones only).
    """

    x0_m: float
    dx_m: float
    coef: np.ndarray            # (n_profiles, n_intervals, 4)
    wheel_profile: np.ndarray   # (m,) int
    fade_m: float = 0.0         # irregularity grows from 0 over the first fade_m run by the train

    @classmethod
    def flat(cls, n_wheels: int) -> "TrackInput":
        return cls(0.0, 1.0, np.zeros((1, 1, 4)), np.zeros(n_wheels, dtype=int))

    @classmethod
    def from_samples(cls, x_m: np.ndarray, r_m: np.ndarray, wheel_profile, fade_m: float = 0.0) -> "TrackInput":
        """``r_m`` of shape (n_profiles, n_grid) on the uniform grid ``x_m``."""
        x = np.asarray(x_m, dtype=float)
        r = np.atleast_2d(np.asarray(r_m, dtype=float))
        spline = CubicSpline(x, r, axis=1, bc_type="not-a-knot")
        coef = np.ascontiguousarray(np.transpose(spline.c, (2, 1, 0)))  # (4, k, p) -> (p, k, 4)
        return cls(float(x[0]), float(x[1] - x[0]), coef, np.asarray(wheel_profile, dtype=int), float(fade_m))

    def wheel_input(self, x: np.ndarray, run_m: np.ndarray, v: np.ndarray, accel: np.ndarray | None = None):
        """Irregularity under the wheels as the vehicle feels it: r, ṙ, r̈ (m, m/s, m/s²).

        ``x`` (..., m) wheel positions, ``run_m`` (...) distance run since t = 0,
        ``v`` (...) speed in m/s, ``accel`` (...) the train's acceleration in
        m/s² (None for 0).  The profile is multiplied by a C²-smooth ramp
        g(run_m / fade_m) (0 → 1 over the first ``fade_m``), so every wheel
        starts on a flat rail in static equilibrium and the irregularity grows
        in without a jolt; afterwards the wheels see the plain profile.  With
        R = g·r as a function of the distance run, ṙ = v R' and
        r̈ = v² R'' + a R'.
        """
        r, r1, r2 = self.evaluate(x)
        v = np.asarray(v)[..., None]
        if self.fade_m > 0 and not self.is_flat:
            u = np.clip(np.asarray(run_m) / self.fade_m, 0.0, 1.0)[..., None]
            g = u**3 * (10 - 15 * u + 6 * u**2)
            g1 = 30 * u**2 * (1 - u) ** 2 / self.fade_m
            g2 = 60 * u * (1 - u) * (1 - 2 * u) / self.fade_m**2
            slope = g * r1 + g1 * r
            curvature = v * v * (g * r2 + 2 * g1 * r1 + g2 * r)
            if accel is not None:
                curvature = curvature + np.asarray(accel)[..., None] * slope
            return g * r, v * slope, curvature
        if accel is not None:
            return r, v * r1, v * v * r2 + np.asarray(accel)[..., None] * r1
        return r, v * r1, v * v * r2

    def run(self, index: int) -> "TrackInput":
        """The input of the batch's run ``index`` alone (itself if the input is the same in every run)."""
        if self.wheel_profile.ndim == 1:
            return self
        return dataclasses.replace(self, wheel_profile=self.wheel_profile[index:index + 1])

    def __post_init__(self):
        object.__setattr__(self, "_flat", not np.any(self.coef))
        # one contiguous plane per polynomial coefficient, for fast np.take
        object.__setattr__(self, "_planes", [np.ascontiguousarray(self.coef[..., i]).ravel() for i in range(4)])

    @property
    def is_flat(self) -> bool:
        return self._flat

    @property
    def x_end_m(self) -> float:
        return self.x0_m + self.dx_m * self.coef.shape[1]

    def evaluate(self, x: np.ndarray):
        """r, dr/dx, d²r/dx² at wheel positions x (..., m), m and 1/m."""
        if self.is_flat:
            z = np.zeros_like(x)
            return z, z, z
        n_int = self.coef.shape[1]
        s = (x - self.x0_m) / self.dx_m
        k = np.clip(s.astype(np.intp), 0, n_int - 1)
        t = x - (self.x0_m + k * self.dx_m)
        wheel_profile = self.wheel_profile
        if wheel_profile.ndim == 2:                  # (runs, wheels): the runs still being integrated
            wheel_profile = wheel_profile[: x.shape[-2]]
        flat = k + wheel_profile * n_int if self.coef.shape[0] > 1 else k
        c0, c1, c2, c3 = (np.take(self._planes[i], flat) for i in range(4))
        r = ((c0 * t + c1) * t + c2) * t + c3
        r1 = (3 * c0 * t + 2 * c1) * t + c2
        r2 = 6 * c0 * t + 2 * c1
        return r, r1, r2


class CoupledModel:
    """Constant matrices of the coupled train–bridge step for one (bridge, train, dt).

    Parameters
    ----------
    bridge : Bridge
    train : Train
        Running in the direction of travel (``train.reverse()`` for the other way).
    dt_s : float
        Integration step, s.
    """

    def __init__(self, bridge: Bridge, train: Train, dt_s: float):
        self.bridge = bridge
        self.train = train
        self.dt = float(dt_s)
        vm = train.matrices()
        N, m = vm.n_body_dofs, vm.n_wheelsets
        self.N, self.m, self.n = N, m, bridge.n_modes
        M, C, K, F = vm.mass, vm.damping, vm.stiffness, vm.load_n
        u, w = slice(0, N), slice(N, N + m)
        self.Muu = np.diag(M)[u].copy()
        self.Mw = np.diag(M)[w].copy()
        self.Cuu, self.Cuw, self.Cwu, self.Cww = C[u, u], C[u, w], C[w, u], C[w, w]
        self.Kuu, self.Kuw, self.Kwu, self.Kww = K[u, u], K[u, w], K[w, u], K[w, w]
        self.Fu, self.Fw = F[u].copy(), F[w].copy()
        dt, b, g = self.dt, BETA, GAMMA
        # bridge (modal, diagonal)
        om = 2 * np.pi * bridge.frequencies_hz
        mb = bridge.modal_mass_kg
        self.mB = np.full(self.n, mb)
        self.cB = 2 * bridge.damping_ratio * om * mb
        self.kB = om**2 * mb
        self.AB = self.mB + g * dt * self.cB + b * dt**2 * self.kB
        self.k_mode = bridge.mode_numbers * np.pi / bridge.span_m   # iπ/L, 1/m
        # vehicle block and its Schur-complement products
        Auu = np.diag(self.Muu) + g * dt * self.Cuu + b * dt**2 * self.Kuu
        Ainv = np.linalg.inv(Auu) if N else np.zeros((0, 0))
        W = g * dt * self.Cwu + b * dt**2 * self.Kwu                 # (m, N)
        Q = W @ Ainv                                                # (m, N)
        self.Dv = self.Cww - Q @ self.Cuw                           # (m, m)
        self.Dw = self.Kww - Q @ self.Kuw
        self.Hv = Ainv @ self.Cuw                                   # (N, m)
        self.Hw = Ainv @ self.Kuw
        # Right-hand sides as one product over the stacked predictors
        # Z = [u̇*, u*, ẇ*, w*, ẅ*] (B, 2N+3m):
        #   R_u = F_u − Z·GU,  [Y, z] = R_u·YZ = F_u·YZ − Z·(GU·YZ),  P* = F_w − Z·GP
        # so [Y, z, P*] = F0 − Z·GALL in a single matrix product.
        GU = np.vstack([self.Cuu.T, self.Kuu.T, self.Cuw.T, self.Kuw.T, np.zeros((m, N))])
        GP = np.vstack([self.Cwu.T, self.Kwu.T, self.Cww.T, self.Kww.T, np.diag(self.Mw)])
        YZ = np.hstack([Ainv.T, Q.T])                                                  # (N, N+m)
        self.GALL = np.hstack([GU @ YZ, GP])                                          # (2N+3m, N+2m)
        self.F0 = np.concatenate([self.Fu @ YZ, self.Fw])                            # (N+2m,)
        self.GP = GP

    def static_state(self, w0: np.ndarray) -> np.ndarray:
        """Body displacements u (B, N) in static equilibrium with wheel displacements w0 (B, m)."""
        if self.N == 0:
            return np.zeros((w0.shape[0], 0))
        rhs = self.Fu[None, :] - w0 @ self.Kuw.T
        return np.linalg.solve(self.Kuu, rhs.T).T

    def modes_at(self, x: np.ndarray, v: np.ndarray, accel: np.ndarray | None = None):
        """E, Ė, Ë (..., n, m) for wheel positions x (..., m), m, and speeds v broadcastable to x[..., 0].

        E = φ_i(x_j) on the bridge and 0 off it; Ė = v ∂E/∂x; Ë = v² ∂²E/∂x²
        + a ∂E/∂x, with ``accel`` a (m/s², broadcastable as v; None for 0).
        """
        L = self.bridge.span_m
        on = (x >= 0.0) & (x <= L)
        theta = np.pi * x / L
        s1, c1 = np.sin(theta) * on, np.cos(theta) * on
        shape = x.shape[:-1] + (self.n, x.shape[-1])
        S = np.empty(shape)
        Co = np.empty(shape)
        S[..., 0, :], Co[..., 0, :] = s1, c1
        if self.n > 1:
            c2 = 2 * np.cos(theta)
            S[..., 1, :], Co[..., 1, :] = c2 * s1, c2 * c1 - on
            for i in range(2, self.n):
                S[..., i, :] = c2 * S[..., i - 1, :] - S[..., i - 2, :]
                Co[..., i, :] = c2 * Co[..., i - 1, :] - Co[..., i - 2, :]
        vk = np.asarray(v)[..., None, None] * self.k_mode[:, None]
        if accel is not None:
            ak = np.asarray(accel)[..., None, None] * self.k_mode[:, None]
            return S, vk * Co, ak * Co - (vk**2) * S
        return S, vk * Co, -(vk**2) * S


def stable_step(bridge: Bridge, train: Train) -> float:
    """Largest step, s, that keeps ω_max·dt ≤ OMEGA_DT_MAX for this bridge and train."""
    f_max = float(bridge.frequencies_hz[-1])
    fv = train.rigid_track_frequencies_hz()
    if fv.size:
        f_max = max(f_max, float(fv.max()))
    return OMEGA_DT_MAX / (2 * np.pi * f_max)


def _inv_small(S: np.ndarray) -> np.ndarray:
    """Inverses of a stack of small, diagonally dominant matrices (..., n, n).

    Gauss–Jordan elimination without pivoting, vectorised over the stack: the
    Schur complements here are the bridge's modal mass plus the much smaller
    wheelset and step terms, so the pivots stay large.  Many times faster than
    ``numpy.linalg.inv``, which pays a LAPACK call per matrix.
    """
    n = S.shape[-1]
    A = np.concatenate([S, np.broadcast_to(np.eye(n), S.shape)], axis=-1)
    A = np.moveaxis(A, (-2, -1), (0, 1)).copy()          # (n, 2n, ...)
    for k in range(n):
        A[k] /= A[k, k]
        f = A[:, k].copy()
        f[k] = 0.0
        A -= f[:, None] * A[k][None]
    return np.moveaxis(A[:, n:], (0, 1), (-2, -1))


def max_axles_on_span(lead_m: np.ndarray, span_m: float) -> int:
    """Largest number of axles that can be on a span at once (both ends inclusive)."""
    a = np.asarray(lead_m, dtype=float)
    return int(np.max(np.searchsorted(a, a + span_m * (1 + 1e-12), side="right") - np.arange(a.size)))


def integrate_batch(model: CoupledModel, speeds_m_s, lead_m: np.ndarray, n_steps: np.ndarray,
                    track: TrackInput, outputs, *, accelerations_m_s2=None, store_every: int = 1,
                    block: int = 128):
    """Integrate all speeds of a batch in lock-step.

    Everything that depends only on where the axles are — mode shapes at the
    wheels on the bridge, the irregularity under every wheel, the Schur
    complement and its inverse — is computed for ``block`` steps at a time in
    vectorised form.  Only the K axles that can be on the bridge together are
    carried in the bridge terms ("slots": at any instant the axles on the span
    are consecutive), so that work does not grow with the train's length.  The
    step loop itself is a few matrix products over the batch.

    Parameters
    ----------
    model : CoupledModel
    speeds_m_s : array (B,)
        Train speeds at t = 0, m/s.
    lead_m : array (m,)
        a_j, m (non-decreasing): wheel j is at x_j = s(t) − a_j at time t.
    accelerations_m_s2 : array (B,) or None
        Each run's constant acceleration a, m/s² (negative when braking):
        s(t) = v0·t + a·t²/2, v(t) = v0 + a·t.  None, or all 0, for constant
        speeds (then exactly the constant-speed integration).  A run whose
        speed would reach 0 by its last step raises ValueError.
    n_steps : array of int (B,)
        Number of steps of each run; must not increase along the batch.
    track : TrackInput
    outputs : OutputMap
        Linear maps from the state to the recorded channels.
    store_every : int
        Record every k-th step.
    block : int
        Steps precomputed together.

    Returns
    -------
    list of ndarray
        Per speed, the recorded channels, shape (n_steps // store_every + 1, n_channels).
    """
    v_all = np.asarray(speeds_m_s, dtype=float)
    n_steps = np.asarray(n_steps, dtype=int)
    lead = np.asarray(lead_m, dtype=float)
    if np.any(np.diff(n_steps) > 0):
        raise ValueError("speeds must be sorted so that the number of steps does not increase")
    if np.any(np.diff(lead) < 0):
        raise ValueError("axles must be sorted in arrival order")
    acc_all = None
    if accelerations_m_s2 is not None:
        acc_all = np.broadcast_to(np.asarray(accelerations_m_s2, dtype=float), v_all.shape).copy()
        if not np.all(np.isfinite(acc_all)):
            raise ValueError("accelerations_m_s2 must be finite accelerations in m/s²")
        v_last = v_all + acc_all * (n_steps * model.dt)
        if np.any(v_last <= 0.0):
            i = int(np.flatnonzero(v_last <= 0.0)[0])
            raise ValueError(f"run {i} (starting at {v_all[i]:g} m/s, accelerating at {acc_all[i]:g} m/s²) would "
                             f"stop before its last step; the train must not stop or reverse within the record")
        if not np.any(acc_all):
            acc_all = None                              # constant speeds: the constant-speed integration exactly
    K = max_axles_on_span(lead, model.bridge.span_m)
    d, vel, acc, state0 = _initial_state(model, track, lead, v_all, outputs)
    chunks = [(0, outputs.evaluate(state0)[None])]   # (first record index, records (T, Bb, n_ch))
    Hvw, pads = _coupling_rows(model)
    B = v_all.size
    total = int(n_steps[0])
    for start in range(1, total + 1, block):
        stop = min(start + block, total + 1)
        blk = _block_geometry(model, track, lead, v_all, n_steps, start, stop, K, pads, acc_all)
        state, d, vel, acc, B = _integrate_block(model, outputs, blk, n_steps, start, d, vel, acc, B, K, Hvw)
        chunks.append((start, outputs.evaluate(state)))
    return _records_per_speed(chunks, n_steps, store_every)


def _initial_state(model: CoupledModel, track: TrackInput, lead: np.ndarray, v_all: np.ndarray, outputs):
    """Static equilibrium with every wheel on the approach track -> ``(d, vel, acc, recorded state)``.

    State layout per speed: ``[q (n), u (N)]``.
    """
    B0, N, n, m = v_all.size, model.N, model.n, model.m
    x0 = np.broadcast_to(-lead, (B0, m))
    if np.any(x0 > 0):
        raise ValueError("every axle must start on the approach track (x <= 0)")
    r0, _, _ = track.wheel_input(x0, np.zeros(B0), v_all)
    d = np.zeros((B0, n + N))
    d[:, n:] = model.static_state(r0)
    vel = np.zeros((B0, n + N))
    acc = np.zeros((B0, n + N))
    zero_m = np.zeros((B0, m))
    P0 = model.Fw - d[:, n:] @ model.Kwu.T - r0 @ model.Kww.T      # static contact forces
    state0 = np.concatenate([acc, d[:, :n], zero_m, P0], axis=1)[:, :outputs.n_state]
    return d, vel, acc, state0


def _coupling_rows(model: CoupledModel):
    """Vehicle coupling rows ``Hvw`` and the wheel mass and damping/stiffness blocks padded with a trash slot."""
    N, m = model.N, model.m
    # vehicle coupling rows for [Jvᵀq̈ (m, + trash), Jwᵀq̈ (m, + trash)]
    Hvw = np.zeros((2 * (m + 1), N))
    Hvw[:m], Hvw[m + 1:2 * m + 1] = model.Hv.T, model.Hw.T
    Mw_pad = np.append(model.Mw, 0.0)
    Dv_pad = np.zeros((m + 1, m + 1)); Dv_pad[:m, :m] = model.Dv
    Dw_pad = np.zeros((m + 1, m + 1)); Dw_pad[:m, :m] = model.Dw
    return Hvw, (Mw_pad, Dv_pad, Dw_pad)


@dataclass(frozen=True)
class _Block:
    """What depends only on where the axles are, for the steps ``start .. stop - 1`` of a block."""

    wr: np.ndarray        # (3, T, Bb, m + 1): r, ṙ, r̈ under every wheel, with a trash column
    on: np.ndarray        # (T, Bb, K): slot holds an axle on the span
    Ja: np.ndarray        # (T, Bb, n, K): (∂ẅ/∂q̈)ᵀ
    Et: np.ndarray        # (T, Bb, K, n): mode shapes at the slots, transposed
    Sinv: np.ndarray      # (T, Bb, n, n): inverse Schur complement
    G: np.ndarray         # (T, Bb, n, 3K): [E, Ė, Ë]
    JvJw: np.ndarray      # (T, Bb, n, 2K): [Jv, Jw]
    f_w: np.ndarray       # flat index into (Bb, m + 1)
    f_P: np.ndarray       # flat index into (Bb, m)
    f_j: np.ndarray       # flat index into (Bb, 2 (m + 1))


def _block_geometry(model: CoupledModel, track: TrackInput, lead: np.ndarray, v_all: np.ndarray,
                    n_steps: np.ndarray, start: int, stop: int, K: int, pads,
                    acc_all: np.ndarray | None = None) -> _Block:
    """Mode shapes at the wheels, irregularity and Schur complement for ``stop - start`` steps, vectorised.

    ``v_all`` are the runs' speeds at t = 0 (m/s), ``acc_all`` their accelerations (m/s²; None for 0).
    """
    n, m = model.n, model.m
    L = model.bridge.span_m
    dt, b, g = model.dt, BETA, GAMMA
    bdt2, gdt = b * dt * dt, g * dt
    Mw_pad, Dv_pad, Dw_pad = pads
    diag = np.arange(n)
    slot = np.arange(K)
    T = stop - start
    Bb = int(np.count_nonzero(n_steps >= start))
    vb = v_all[:Bb]
    t = np.arange(start, stop) * dt                     # (T,)
    if acc_all is None:
        vt = vb[None, :] * t[:, None]                   # (T, Bb): distance run, m
        v_now, a_now = vb[None, :], None
    else:
        ab = acc_all[None, :Bb]
        vt = vb[None, :] * t[:, None] + 0.5 * ab * (t * t)[:, None]
        v_now, a_now = vb[None, :] + ab * t[:, None], ab  # (T, Bb) speed, m/s; (1, Bb) acceleration, m/s²
    x = vt[..., None] - lead                            # (T, Bb, m)
    wr = np.zeros((3, T, Bb, m + 1))                    # r, ṙ, r̈ with a trash column
    wr[0, ..., :m], wr[1, ..., :m], wr[2, ..., :m] = track.wheel_input(x, vt, v_now, a_now)
    # slots: the K consecutive axles from the first one not yet past the far support
    j = np.searchsorted(lead, (vt - L).ravel(), side="left").reshape(T, Bb)[..., None] + slot
    jc = np.minimum(j, m - 1)
    xs = vt[..., None] - lead[jc]                       # (T, Bb, K)
    on = (j < m) & (xs >= 0.0) & (xs <= L)
    jt = np.where(on, j, m)                             # slot -> wheel, or trash column m
    E, Ed, Edd = model.modes_at(np.where(on, xs, -1.0), v_now, a_now)  # (T, Bb, n, K)
    Ja = E + 2 * gdt * Ed + bdt2 * Edd                  # (∂ẅ/∂q̈)ᵀ
    Jv = gdt * E + bdt2 * Ed                            # (∂ẇ/∂q̈)ᵀ
    Jw = bdt2 * E                                       # (∂w/∂q̈)ᵀ
    X = (Mw_pad[jt][:, :, None, :] * Ja
         + Jv @ np.swapaxes(Dv_pad[jt[..., :, None], jt[..., None, :]], -1, -2)
         + Jw @ np.swapaxes(Dw_pad[jt[..., :, None], jt[..., None, :]], -1, -2))
    Et = np.swapaxes(E, -1, -2)                         # (T, Bb, K, n)
    S = X @ Et
    S[..., diag, diag] += model.AB
    # with no axle on the span S is the diagonal bridge block: invert only the others
    Sinv = np.zeros_like(S)
    Sinv[..., diag, diag] = 1.0 / model.AB
    loaded = on.any(axis=-1)
    if loaded.any():
        Sinv[loaded] = _inv_small(S[loaded])
    G = np.concatenate([E, Ed, Edd], axis=-1)           # (T, Bb, n, 3K)
    JvJw = np.concatenate([Jv, Jw], axis=-1)            # (T, Bb, n, 2K)
    rows = np.arange(Bb)[:, None]
    f_w = rows * (m + 1) + jt                           # flat index into (Bb, m+1)
    f_P = rows * m + np.minimum(jt, m - 1)              # flat index into (Bb, m)
    f_j = np.concatenate([rows * 2 * (m + 1) + jt, rows * 2 * (m + 1) + (m + 1) + jt], axis=-1)
    return _Block(wr=wr, on=on, Ja=Ja, Et=Et, Sinv=Sinv, G=G, JvJw=JvJw, f_w=f_w, f_P=f_P, f_j=f_j)


def _integrate_block(model: CoupledModel, outputs, blk: _Block, n_steps: np.ndarray, start: int,
                     d: np.ndarray, vel: np.ndarray, acc: np.ndarray, B: int, K: int, Hvw: np.ndarray):
    """Newmark steps of one block -> ``(recorded states (T, Bb, n_state), d, vel, acc, B)``.

    Runs whose last step has passed are dropped from the end of the batch (``B`` falls).
    """
    N, n, m = model.N, model.n, model.m
    dt, b, g = model.dt, BETA, GAMMA
    bdt2, gdt, c_d = b * dt * dt, g * dt, (0.5 - b) * dt * dt
    c_v = (1 - g) * dt
    GALL, F0, GP = model.GALL, model.F0, model.GP
    Fw, cB, kB = model.Fw, model.cB, model.kB
    needs_wheels = outputs.needs_wheels
    wr, on, Ja, Et, Sinv, G, JvJw = blk.wr, blk.on, blk.Ja, blk.Et, blk.Sinv, blk.G, blk.JvJw
    f_w, f_P, f_j = blk.f_w, blk.f_P, blk.f_j
    T, Bb = on.shape[0], on.shape[1]
    # states recorded in the block, [q̈, ü, q (, ẅ, P)]; channels follow from them afterwards
    state = np.zeros((T, Bb, outputs.n_state))
    for s in range(T):
        step = start + s
        while n_steps[B - 1] < step:
            B -= 1
            d, vel, acc = d[:B], vel[:B], acc[:B]
        # predictors
        ds = d + dt * vel + c_d * acc
        vs = vel + c_v * acc
        dqs, vqs, dus, vus = ds[:, :n], vs[:, :n], ds[:, n:], vs[:, n:]
        gd = (dqs[:, None, :] @ G[s, :B])[:, 0]          # per slot [Eᵀq, Ėᵀq, Ëᵀq]
        gv = (vqs[:, None, :] @ G[s, :B, :, :2 * K])[:, 0]
        fw = f_w[s, :B]
        ws = wr[0, s, :B].copy()
        wds = wr[1, s, :B].copy()
        wdd_k = wr[2, s, :B].copy()
        ws.reshape(-1)[fw] += gd[:, :K]
        wds.reshape(-1)[fw] += gv[:, :K] + gd[:, K:2 * K]
        wdd_k.reshape(-1)[fw] += 2 * gv[:, K:] + gd[:, 2 * K:]
        ws, wds, wdd_k = ws[:, :m], wds[:, :m], wdd_k[:, :m]
        # vehicle residual through its Schur products, and the contact-force predictor
        yzp = F0 - np.concatenate([vus, dus, wds, ws, wdd_k], axis=1) @ GALL
        Pz = yzp[:, N + m:] - yzp[:, N:N + m]
        fp = f_P[s, :B]
        rhs = (Pz.reshape(-1)[fp][:, None, :] @ Et[s, :B])[:, 0] - cB * vqs - kB * dqs
        aq = (Sinv[s, :B] @ rhs[:, :, None])[:, :, 0]
        jvw = (aq[:, None, :] @ JvJw[s, :B])[:, 0]       # per slot [Jvᵀq̈, Jwᵀq̈]
        jfull = np.zeros((B, 2 * (m + 1)))
        jfull.reshape(-1)[f_j[s, :B]] = jvw
        acc = np.concatenate([aq, yzp[:, :N] - jfull @ Hvw], axis=1)
        d = ds + bdt2 * acc
        vel = vs + gdt * acc
        st = state[s, :B]
        st[:, :n + N] = acc
        st[:, n + N:2 * n + N] = d[:, :n]
        if needs_wheels:
            # through the padded index: a slot off the span adds to the trash column, not to a wheel
            wdd = np.zeros((B, m + 1))
            wdd[:, :m] = wdd_k
            wdd.reshape(-1)[fw] += np.where(on[s, :B], (aq[:, None, :] @ Ja[s, :B])[:, 0], 0.0)
            wdd = wdd[:, :m]
            wd = wds + jfull[:, :m]
            w = ws + jfull[:, m + 1:2 * m + 1]
            st[:, 2 * n + N:2 * n + N + m] = wdd
            st[:, 2 * n + N + m:] = Fw - np.concatenate([vel[:, n:], d[:, n:], wd, w, wdd], axis=1) @ GP
    return state, d, vel, acc, B


def _records_per_speed(chunks, n_steps: np.ndarray, store_every: int) -> list:
    """Concatenate the blocks' records of each speed and keep every ``store_every``-th step."""
    B0 = n_steps.size
    n_rec = n_steps // store_every + 1
    out = []
    for i in range(B0):
        need = int(n_steps[i])
        parts = [c[: max(0, min(c.shape[0], need + 1 - s0)), i] for s0, c in chunks if i < c.shape[1] and s0 <= need]
        full = np.concatenate(parts, axis=0)
        out.append(full[::store_every][: n_rec[i]])
    return out
