"""Aeroelastic response to a sharp-edged gust by modal superposition (docs/conventions.md §4).

Conventions (docs/conventions.md §1): x from the nose tip aft (m); deflection y positive up (m);
slope ψ = ∂y/∂x (rad, a nose-up rotation gives ψ < 0); local incidence α_j = α0 − ψ_j (rad), or
α_j = α0 − ψ_j − ẏ_j/U∞ with the aerodynamic damping of the plunge term (U∞ the flight speed,
m/s); λ = q∞·A_ref (N).
The gust hits at t = 0 with the vehicle undeformed and at rest in its own frame: q(0) = 0,
q̇(0) = 0, α_j(0) = α0.

Each retained mode k obeys q̈_k + ω_k² q_k = Q_k with Q_k = Σ_j (F_j y_jk − M_j ψ_jk), and the
loads are linear in the state: Q = λ(b α0 − A q − C q̇) (C = 0 without aerodynamic damping).
Three ways of advancing one step Δt share one stepper; each is an affine map of x = [q, q̇]:

- ``"averaged"`` (the default): every mode is advanced exactly under the average of the start-
  and end-of-step modal loads, held constant over the step (the paper's "external forces
  averaged over an integration time interval" read as a trapezoidal average). The end-of-step
  loads depend on the end state, so the step is implicit; it is affine, solved once per (λ, Δt)
  as a small linear system. Its global error is second order in Δt.
- ``"held"`` (the paper's Eq. 6a–6c taken literally): the loads are evaluated at the local
  incidence at the start of the step, held constant over it, and every mode is advanced exactly
  under that constant load. Its global error is first order in Δt, and it feeds energy into the
  modes (docs/method.md §1).
- ``"exact"``: the coupled system q̈ + λC q̇ + (Ω² + λA) q = λ b α0 is linear time-invariant;
  its exact one-step propagator is a matrix exponential, so the samples are exact to round-off
  for any Δt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.loads import ModalAeroMatrices, StationLoads, frozen_array, strip_matrices

if TYPE_CHECKING:
    from launchdiv_ros.core.modal import ModalBasisLike

FloatArray = NDArray[np.float64]
Method = Literal["averaged", "held", "exact"]
#: The stepping methods; the first is the default of every command, node and function.
METHODS: tuple[str, ...] = ("averaged", "held", "exact")
DEFAULT_METHOD: Method = "averaged"

# A station list shared by the modal basis and the load slopes must agree to this (m, relative
# to the vehicle length): both come from the same structure, so only round-off may differ.
_STATION_RTOL = 1e-9


def _finite(
    name: str, value: float, *, positive: bool = False, non_negative: bool = False
) -> float:
    number = float(value)
    if not math.isfinite(number):
        raise InputError(f"{name} = {value!r}: must be a finite number")
    if positive and number <= 0.0:
        raise InputError(f"{name} = {number:g}: must be > 0")
    if non_negative and number < 0.0:
        raise InputError(f"{name} = {number:g}: must be >= 0")
    return number


@dataclass(frozen=True)
class ModalOperators:
    """The coupled linear system of the retained modes, per unit λ (docs/conventions.md §4).

    Attributes:
        frequencies: ω_k, rad/s (K,).
        load_shape: G_kj = C_Nα,j y_jk − d_ref C_mα,j ψ_jk (K, N), so Q = λ G α: the modal load
            per newton of λ and per rad of local incidence (mode shapes per unit q).
        stiffness: A = G ψᵀ, the aerodynamic stiffness per unit λ (K, K): Q = λ(b α0 − A q).
        gust: b = G·1, the gust forcing per unit λ and per rad of α0 (K,).
        damping: C = G yᵀ / U∞, the aerodynamic damping per unit λ (K, K), s/m² per unit q, so
            that Q = λ(b α0 − A q − C q̇); None without aerodynamic damping (the paper's model).
        flight_speed: U∞, m/s, the speed C was formed with; None without aerodynamic damping.
        coupling: "strip" (A, C from G: each station's slopes times its own incidence) or
            "panel" (A = the panel solution of each mode's slope distribution and C of its
            deflection distribution, core.aero.coupling; b is G·1 either way).
    """

    frequencies: FloatArray
    load_shape: FloatArray
    stiffness: FloatArray
    gust: FloatArray
    damping: FloatArray | None = None
    flight_speed: float | None = None
    coupling: str = "strip"

    @property
    def damped(self) -> bool:
        """True when the loads carry the plunge term −ẏ/U∞ (aerodynamic damping)."""
        return self.damping is not None

    def damping_matrix(self) -> FloatArray:
        """C per unit λ (K, K): zeros without aerodynamic damping."""
        if self.damping is None:
            return np.zeros_like(self.stiffness)
        return np.asarray(self.damping)


def check_inputs(basis: ModalBasisLike, loads: StationLoads) -> None:
    """Check that a modal basis and station load slopes describe the same stations.

    Raises InputError naming the field and the rule when shapes or stations disagree.
    """
    x = np.asarray(basis.stations_x, dtype=float)
    omega = np.asarray(basis.frequencies, dtype=float)
    shape = (omega.size, x.size)
    for name in ("deflection", "slope"):
        got = np.shape(getattr(basis, name))
        if got != shape:
            raise InputError(f"basis.{name} shape = {got}: must be (modes, stations) = {shape}")
    if omega.size == 0:
        raise InputError("basis.frequencies = []: needs at least one mode")
    if not np.all(np.isfinite(omega)) or np.any(omega < 0.0):
        raise InputError(f"basis.frequencies = {omega.tolist()}: must be finite and >= 0 rad/s")
    if loads.stations_x.shape != x.shape:
        raise InputError(
            f"loads.stations_x has {loads.stations_x.size} stations: must match the modal basis "
            f"({x.size})"
        )
    scale = max(float(np.max(np.abs(x))), 1.0)
    if np.max(np.abs(loads.stations_x - x)) > _STATION_RTOL * scale:
        raise InputError("loads.stations_x: must equal basis.stations_x (same structure stations)")


def check_flight_speed(flight_speed: float | None) -> float | None:
    """U∞ (m/s) for the aerodynamic damping: None (no damping) or a finite number > 0."""
    if flight_speed is None:
        return None
    return _finite("flight_speed", flight_speed, positive=True)


def modal_operators(
    basis: ModalBasisLike, loads: StationLoads, flight_speed: float | None = None,
    matrices: ModalAeroMatrices | None = None,
) -> ModalOperators:
    """Per-unit-λ aerodynamic stiffness A (K,K), damping C (K,K) and gust forcing b (K,).

    With F_j = λ C_Nα,j α_j (N, up +) and M_j = λ d_ref C_mα,j α_j (N·m, nose-up +), the modal load
    is Q_k = Σ_j (F_j y_jk − M_j ψ_jk) (the minus: a nose-up moment works on θ = −ψ). With
    α = α0 − ψ: Q = λ (b α0 − A q). With ``flight_speed`` U∞ (m/s) the local incidence also
    carries the plunge term, α = α0 − ψ − ẏ/U∞ (a station moving up sees the air come from above),
    and since ẏ_j = Σ_l y_jl q̇_l: Q = λ (b α0 − A q − C q̇) with C = G yᵀ / U∞.

    ``matrices``: the generalised aerodynamic matrices to use for A and C (C = H/U∞), e.g. the
    panel coupling's (core.aero.coupling); None: the strip coupling above. The gust forcing b is
    G·1: a uniform incidence has no deformation to couple.
    """
    check_inputs(basis, loads)
    speed = check_flight_speed(flight_speed)
    deflection = np.asarray(basis.deflection, dtype=float)
    slope = np.asarray(basis.slope, dtype=float)
    strip = strip_matrices(deflection, slope, loads)
    load_shape = (
        deflection * loads.cn_alpha[None, :]
        - loads.reference_length * slope * loads.cm_alpha[None, :]
    )
    chosen = strip if matrices is None else _checked_matrices(matrices, basis)
    return ModalOperators(
        frequencies=frozen_array(basis.frequencies),
        load_shape=frozen_array(load_shape),
        stiffness=chosen.stiffness,
        gust=frozen_array(load_shape.sum(axis=1)),
        damping=None if speed is None else frozen_array(chosen.plunge / speed),
        flight_speed=speed,
        coupling=chosen.coupling,
    )


def _checked_matrices(matrices: ModalAeroMatrices, basis: ModalBasisLike) -> ModalAeroMatrices:
    modes = int(np.asarray(basis.frequencies).size)
    if matrices.mode_count != modes:
        raise InputError(f"matrices have {matrices.mode_count} modes: must match the modal "
                         f"basis ({modes})")
    x = np.asarray(basis.stations_x, dtype=float)
    scale = max(float(np.max(np.abs(x))), 1.0)
    if matrices.stations_x.shape != x.shape or np.max(np.abs(matrices.stations_x - x)) > \
            _STATION_RTOL * scale:
        raise InputError("matrices.stations_x: must equal basis.stations_x (same structure)")
    return matrices


class ResponseSample(NamedTuple):
    """One sample of the response: time (s) and per-station y (m), ẏ (m/s), ψ (rad), α (rad)."""

    t: float
    y: FloatArray
    ydot: FloatArray
    psi: FloatArray
    alpha: FloatArray


class GustStepper:
    """Advance the modal response to a sharp-edged gust one step at a time.

    ``current()`` is the sample at the present time (t = 0 before any step: y = 0, ẏ = 0, α = α0);
    ``step()`` advances by ``time_step`` and returns the new sample. :func:`simulate_gust` drives
    this same object, so the ROS response node and the batch runs share one implementation.

    Args:
        basis: modal basis (stations_x (N,) m, frequencies (K,) rad/s, deflection (K,N) m per unit
            q, slope (K,N) rad per unit q, mass-normalised).
        loads: station load slopes on the same stations.
        lambda_N: λ = q∞·A_ref, N (>= 0; 0 is free vibration).
        alpha0_rad: gust angle of attack α0, rad.
        time_step: Δt, s (> 0).
        method: "averaged" (default: each mode advanced exactly under the mean of the start- and
            end-of-step loads), "held" (the paper: loads held from the step start) or "exact"
            (matrix exponential).
        initial_q, initial_qdot: modal state at t = 0 (default 0, the vehicle at rest); anything
            else is a free-vibration or verification start, not the paper's gust.
        operators: the modal operators, when already formed (they carry the damping, if any).
        flight_speed: U∞, m/s, for the aerodynamic damping (the plunge term −ẏ/U∞ in the local
            incidence); None: none (the paper's model). Must agree with ``operators``.
        matrices: the generalised aerodynamic matrices of the coupling (None: strip), used when
            ``operators`` is not given.
    """

    def __init__(
        self,
        basis: ModalBasisLike,
        loads: StationLoads,
        lambda_N: float,
        alpha0_rad: float,
        time_step: float,
        method: Method = DEFAULT_METHOD,
        *,
        initial_q: FloatArray | None = None,
        initial_qdot: FloatArray | None = None,
        operators: ModalOperators | None = None,
        flight_speed: float | None = None,
        matrices: ModalAeroMatrices | None = None,
    ) -> None:
        if method not in METHODS:
            raise InputError(f"method = {method!r}: must be one of {', '.join(METHODS)}")
        self.lambda_N = _finite("lambda_N", lambda_N, non_negative=True)
        self.alpha0_rad = _finite("alpha0_rad", alpha0_rad)
        self.time_step = _finite("time_step", time_step, positive=True)
        self.method: Method = method
        self.loads = loads
        speed = check_flight_speed(flight_speed)
        if operators is None:
            operators = modal_operators(basis, loads, speed, matrices)
        elif speed is not None and operators.flight_speed != speed:
            raise InputError(f"flight_speed = {speed:g} m/s: the operators were formed with "
                             f"{operators.flight_speed!r} (pass one or the other)")
        self.operators = operators
        self.flight_speed = operators.flight_speed
        self._deflection = np.asarray(basis.deflection, dtype=float)
        self._slope = np.asarray(basis.slope, dtype=float)
        modes = self.operators.frequencies.size
        stations = self._deflection.shape[1]
        # [y; ẏ; ψ] = output @ [q; q̇]: one product per sample instead of three.
        self._output = np.zeros((3 * stations, 2 * modes))
        self._output[:stations, :modes] = self._deflection.T
        self._output[stations : 2 * stations, modes:] = self._deflection.T
        self._output[2 * stations :, :modes] = self._slope.T
        self.q = self._initial("initial_q", initial_q, modes)
        self.qdot = self._initial("initial_qdot", initial_qdot, modes)
        self.step_index = 0
        if method == "exact":
            self._prepare_exact()
        else:
            self._prepare_modal(averaged=method == "averaged")

    @staticmethod
    def _initial(name: str, values: FloatArray | None, modes: int) -> FloatArray:
        if values is None:
            return np.zeros(modes)
        array = np.array(values, dtype=float)
        if array.shape != (modes,):
            raise InputError(f"{name} shape = {array.shape}: must be ({modes},), one per mode")
        return array

    def _prepare_modal(self, *, averaged: bool) -> None:
        # Exact propagation of q̈ + ω² q = Q (Q constant) over Δt, written with sinc so that the
        # rigid modes (ω = 0) fall out as their limits Δt and Δt²/2 without a branch:
        #   x₊ = E x + F Q,  E = [[cos, sin/ω], [−ω sin, cos]],  F = [(1 − cos)/ω², sin/ω].
        omega = self.operators.frequencies
        dt = self.time_step
        cos = np.cos(omega * dt)
        sin_w = dt * np.sinc(omega * dt / np.pi)  # sin(ωΔt)/ω
        w_sin = omega * np.sin(omega * dt)  # ω sin(ωΔt)
        half = np.sinc(omega * dt / (2.0 * np.pi))
        one_minus = 0.5 * dt * dt * half * half  # (1 − cos ωΔt)/ω²
        # The loads Q = L x + g are linear in the state x = [q, q̇]: L = −λ[A, C], g = λ b α0.
        # Held from the step start, x₊ = (E + F L) x + F g: the same arithmetic as advancing each
        # mode under Q, in one small matrix product (the ROS response node steps at 10 kHz).
        ops = self.operators
        modes = omega.size
        free = np.block([
            [np.diag(cos), np.diag(sin_w)],
            [-np.diag(w_sin), np.diag(cos)],
        ])
        weights = np.concatenate((one_minus, sin_w))[:, None]  # F, one row per state
        fl = np.zeros_like(free)
        fl[:, :modes] = -weights * (self.lambda_N * ops.stiffness)[np.r_[0:modes, 0:modes]]
        if ops.damped:
            lam_c = self.lambda_N * ops.damping_matrix()
            fl[:, modes:] = -weights * lam_c[np.r_[0:modes, 0:modes]]
        forcing = self.lambda_N * ops.gust * self.alpha0_rad
        gamma = weights[:, 0] * np.concatenate((forcing, forcing))
        if not averaged:
            phi = free + fl
        else:
            # Q̄ = ½(Q(x) + Q(x₊)) held over the step: x₊ = E x + F(½L x + ½L x₊ + g), i.e.
            # (I − ½FL) x₊ = (E + ½FL) x + F g, solved once for Φ and Γ.
            implicit = np.eye(2 * modes) - 0.5 * fl
            try:
                solved = np.linalg.solve(implicit, np.column_stack((free + 0.5 * fl, gamma)))
            except np.linalg.LinAlgError:
                raise InputError(
                    f"lambda_N = {self.lambda_N:g}: the averaged-load step is singular at "
                    f"time_step = {dt:g} s (use a smaller Δt or method exact)") from None
            phi, gamma = solved[:, :-1], solved[:, -1]
        self._phi = phi
        self._gamma = gamma

    def _prepare_exact(self) -> None:
        # x = [q, q̇], ẋ = S x + f with S = [[0, I], [−(Ω² + λA), −λC]], f = [0, λ b α0]: one
        # exponential of the augmented matrix gives x₊ = Φ x + Γ exactly.
        ops = self.operators
        modes = ops.frequencies.size
        augmented = np.zeros((2 * modes + 1, 2 * modes + 1))
        augmented[:modes, modes : 2 * modes] = np.eye(modes)
        augmented[modes : 2 * modes, :modes] = -(
            np.diag(ops.frequencies**2) + self.lambda_N * ops.stiffness
        )
        if ops.damped:
            augmented[modes : 2 * modes, modes : 2 * modes] = -self.lambda_N * ops.damping_matrix()
        augmented[modes : 2 * modes, -1] = self.lambda_N * ops.gust * self.alpha0_rad
        # Imported here: the monitor and the viz node import this module for its small helpers
        # and never integrate; scipy.linalg is a tenth of a ROS node's start-up.
        import scipy.linalg

        propagator = scipy.linalg.expm(augmented * self.time_step)
        self._phi = propagator[: 2 * modes, : 2 * modes]
        self._gamma = propagator[: 2 * modes, -1]

    @property
    def step_map(self) -> tuple[FloatArray, FloatArray]:
        """(Φ, Γ) of the one-step affine map [q, q̇]₊ = Φ [q, q̇] + Γ (read-only copies)."""
        return frozen_array(self._phi), frozen_array(self._gamma)

    @property
    def time(self) -> float:
        """Present time t = i·Δt, s (a product, not a running sum: no drift)."""
        return self.step_index * self.time_step

    def local_incidence(self) -> FloatArray:
        """α_j = α0 − ψ_j (− ẏ_j/U∞ with aerodynamic damping) at the present state, rad (N,)."""
        alpha = self.alpha0_rad - self._slope.T @ self.q
        if self.flight_speed is not None:
            alpha = alpha - (self._deflection.T @ self.qdot) / self.flight_speed
        return alpha

    def modal_loads(self, local_incidence: FloatArray) -> FloatArray:
        """Q_k = Σ_j (F_j y_jk − M_j ψ_jk) of the strip station loads at the given local
        incidence (rad), N·m per unit q."""
        force, moment = self.loads.forces(self.lambda_N, local_incidence)
        return self._deflection @ force - self._slope @ moment

    def advance(self) -> None:
        """Advance the modal state (q, q̇) by one step Δt: x₊ = Φ x + Γ for every method.

        Averaged: each mode advanced exactly under the mean of the loads at both ends of the step;
        held: under the loads frozen at the step start; exact: the matrix exponential.
        """
        state = self._phi @ np.concatenate((self.q, self.qdot)) + self._gamma
        modes = self.q.size
        self.q, self.qdot = state[:modes], state[modes:]
        self.step_index += 1

    def current(self) -> ResponseSample:
        """The present sample: (t s, y m, ẏ m/s, ψ rad, α rad), one value per station."""
        fields = self._output @ np.concatenate((self.q, self.qdot))
        stations = fields.size // 3
        ydot = fields[stations : 2 * stations]
        psi = fields[2 * stations :]
        alpha = self.alpha0_rad - psi
        if self.flight_speed is not None:
            alpha = alpha - ydot / self.flight_speed
        return ResponseSample(t=self.time, y=fields[:stations], ydot=ydot, psi=psi, alpha=alpha)

    def step(self) -> ResponseSample:
        """Advance by Δt and return the new sample (t, y, ẏ, ψ, α)."""
        self.advance()
        return self.current()


@dataclass(frozen=True, eq=False)
class GustResponse:
    """Time history of the response to a sharp-edged gust.

    Attributes:
        time: t_i = i·Δt, s (T,).
        stations_x: x_j from the nose tip, m (N,).
        deflection: y (T, N), m, up +.
        velocity: ẏ (T, N), m/s.
        slope: ψ = ∂y/∂x (T, N), rad.
        local_incidence: α = α0 − ψ (T, N), rad; α0 − ψ − ẏ/U∞ with aerodynamic damping.
        modal_q, modal_qdot: q and q̇ (T, K), modal coordinates (mass-normalised basis).
        lambda_N: λ, N. alpha0_rad: α0, rad. method: "averaged", "held" or "exact".
        flight_speed: U∞ of the aerodynamic damping, m/s; None without it.
    """

    time: FloatArray
    stations_x: FloatArray
    deflection: FloatArray
    velocity: FloatArray
    slope: FloatArray
    local_incidence: FloatArray
    modal_q: FloatArray
    modal_qdot: FloatArray
    lambda_N: float  # noqa: N815 (the paper's symbol λ, in N)
    alpha0_rad: float
    method: str = DEFAULT_METHOD
    flight_speed: float | None = None

    @property
    def nose_incidence(self) -> FloatArray:
        """φ_nose(t): local incidence at the first station, rad (T,)."""
        return self.local_incidence[:, 0]

    @property
    def tail_incidence(self) -> FloatArray:
        """φ_tail(t): local incidence at the last station, rad (T,)."""
        return self.local_incidence[:, -1]


def step_count(time_step: float, end_time: float) -> int:
    """Number of steps n so that n·Δt covers end_time (s), tolerant of round-off in end_time/Δt."""
    dt = _finite("time_step", time_step, positive=True)
    end = _finite("end_time", end_time, positive=True)
    return max(1, math.ceil(end / dt - 1e-9))


def simulate_gust(
    basis: ModalBasisLike,
    loads: StationLoads,
    lambda_N: float,
    alpha0_rad: float,
    time_step: float,
    end_time: float,
    method: Method = DEFAULT_METHOD,
    *,
    initial_q: FloatArray | None = None,
    initial_qdot: FloatArray | None = None,
    operators: ModalOperators | None = None,
    flight_speed: float | None = None,
    matrices: ModalAeroMatrices | None = None,
) -> GustResponse:
    """Response to a sharp-edged gust α0 (rad) at t = 0, from t = 0 to end_time (s) by Δt (s).

    λ in N; method "averaged" (default), "held" (the paper's held loads) or "exact" (matrix
    exponential); ``flight_speed`` U∞ (m/s) adds the aerodynamic damping (or pass operators
    formed with it); ``matrices`` the coupling's generalised aerodynamic matrices (None: strip;
    see :func:`modal_operators`). The vehicle starts at rest, q(0) = q̇(0) = 0, unless initial_q /
    initial_qdot are given. Drives a :class:`GustStepper`; the physical histories are rebuilt
    from q with one product per field.
    """
    stepper = GustStepper(
        basis,
        loads,
        lambda_N,
        alpha0_rad,
        time_step,
        method,
        initial_q=initial_q,
        initial_qdot=initial_qdot,
        operators=operators,
        flight_speed=flight_speed,
        matrices=matrices,
    )
    steps = step_count(time_step, end_time)
    modes = stepper.q.size
    q_history = np.empty((steps + 1, modes))
    qdot_history = np.empty((steps + 1, modes))
    q_history[0], qdot_history[0] = stepper.q, stepper.qdot
    # An overflow is reported once, below, as the user's λ; numpy's own warnings would repeat it.
    with np.errstate(over="ignore", invalid="ignore"):
        for i in range(1, steps + 1):
            stepper.advance()
            q_history[i], qdot_history[i] = stepper.q, stepper.qdot
    if not (np.all(np.isfinite(q_history)) and np.all(np.isfinite(qdot_history))):
        raise InputError(f"lambda_N = {lambda_N:g}: the response overflows floating point "
                         f"within end_time = {end_time:g} s (λ far beyond any boundary)")
    deflection = np.asarray(basis.deflection, dtype=float)
    slope = q_history @ np.asarray(basis.slope, dtype=float)
    velocity = qdot_history @ deflection
    incidence = stepper.alpha0_rad - slope
    if stepper.flight_speed is not None:
        incidence = incidence - velocity / stepper.flight_speed
    return GustResponse(
        time=frozen_array(np.arange(steps + 1) * stepper.time_step),
        stations_x=frozen_array(basis.stations_x),
        deflection=frozen_array(q_history @ deflection),
        velocity=frozen_array(velocity),
        slope=frozen_array(slope),
        local_incidence=frozen_array(incidence),
        modal_q=frozen_array(q_history),
        modal_qdot=frozen_array(qdot_history),
        lambda_N=stepper.lambda_N,
        alpha0_rad=stepper.alpha0_rad,
        method=method,
        flight_speed=stepper.flight_speed,
    )


def modal_energy(
    modal_q: FloatArray, modal_qdot: FloatArray, frequencies: FloatArray
) -> FloatArray:
    """Structural energy Σ_k ½(q̇_k² + ω_k² q_k²) per sample, J (mass-normalised modes)."""
    q = np.atleast_2d(modal_q)
    qdot = np.atleast_2d(modal_qdot)
    omega = np.asarray(frequencies, dtype=float)
    return 0.5 * np.sum(qdot**2 + (omega**2)[None, :] * q**2, axis=1)
