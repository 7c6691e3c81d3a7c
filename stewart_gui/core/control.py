"""Controllers, estimators and set-point trajectories: ball measurements in, roll and pitch out.

Signs (docs/architecture.md): positive pitch accelerates the ball toward +x, positive roll
toward -y. So a ball at +x (set point 0) needs negative pitch, a ball at +y positive roll.
Per axis the controllers here compute ``u``, the tilt that pushes the ball toward the
axis' negative side, from the position error ``e = position - set point``; then
``roll = u_y`` and ``pitch = -u_x``.

Every time step is measured: estimators take the measurement's timestamp, controllers the
loop's ``dt_s``; a step that is not positive never updates a derivative or an integral.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from stewart_gui.core.fuzzy import (
    Binding,
    InputBinding,
    RuleSet,
    compile_ruleset,
    load_ruleset,
    preset_names,
)

# ---------------------------------------------------------------------------------------------
# contracts


@dataclass(frozen=True)
class BallState:
    """The ball at time ``t_s``: position (mm) and velocity (mm/s) in the plate frame."""

    t_s: float
    x_mm: float
    y_mm: float
    vx_mm_s: float
    vy_mm_s: float


@dataclass(frozen=True)
class TiltCommand:
    """Plate tilt to command, degrees (signs as in the module docstring)."""

    roll_deg: float
    pitch_deg: float


@runtime_checkable
class Estimator(Protocol):
    """Position and velocity from noisy, irregularly timed position measurements."""

    def update(self, t_s: float, x_mm: float, y_mm: float) -> BallState: ...

    def reset(self) -> None: ...


@runtime_checkable
class Controller(Protocol):
    """Ball state and set point in, tilt out. ``output_limit_deg`` bounds |roll| and |pitch|."""

    output_limit_deg: float

    def update(
        self, state: BallState, setpoint_mm: tuple[float, float], dt_s: float
    ) -> TiltCommand: ...

    def reset(self) -> None: ...


def _clamp(v: float, limit: float) -> float:
    return -limit if v < -limit else min(v, limit)


def _tilt(u_x: float, u_y: float, limit: float) -> TiltCommand:
    """Per-axis push-toward-negative tilts to roll and pitch, within the limit."""
    return TiltCommand(roll_deg=_clamp(u_y, limit), pitch_deg=_clamp(-u_x, limit))


# ---------------------------------------------------------------------------------------------
# estimators


class _TwoAxis:
    """Runs one single-axis filter per axis; subclasses provide ``_axis()``."""

    def __init__(self) -> None:
        self.reset()

    def _axis(self) -> Any:
        raise NotImplementedError

    def reset(self) -> None:
        self._x, self._y = self._axis(), self._axis()
        self._t: float | None = None

    # A clock that jumps back by more than this has restarted (a reopened camera counts from 0):
    # start afresh rather than freeze the speed until time catches up.
    RESTART_S = 0.5

    def update(self, t_s: float, x_mm: float, y_mm: float) -> BallState:
        dt = None if self._t is None else t_s - self._t
        if dt is not None and dt < -self.RESTART_S:
            self.reset()
            dt = None
        if dt is not None and dt <= 0.0:
            dt = 0.0  # repeated or out-of-order timestamp: take the position, keep the speed
        else:
            self._t = t_s
        px, vx = self._x.step(x_mm, dt)
        py, vy = self._y.step(y_mm, dt)
        return BallState(t_s, px, py, vx, vy)


class _RawAxis:
    def __init__(self) -> None:
        self.p: float | None = None
        self.v = 0.0

    def step(self, z: float, dt: float | None) -> tuple[float, float]:
        if self.p is not None and dt:
            self.v = (z - self.p) / dt
        self.p = z
        return z, self.v


class RawDifferenceEstimator(_TwoAxis):
    """The paper's estimator: the measured position, and its difference over the measured dt."""

    def _axis(self) -> _RawAxis:
        return _RawAxis()


class _LowPassAxis(_RawAxis):
    def __init__(self, tau_s: float) -> None:
        super().__init__()
        self.tau_s = tau_s

    def step(self, z: float, dt: float | None) -> tuple[float, float]:
        if self.p is not None and dt:
            raw = (z - self.p) / dt
            self.v += dt / (self.tau_s + dt) * (raw - self.v)
        self.p = z
        return z, self.v


class LowPassDerivativeEstimator(_TwoAxis):
    """Raw difference through a first-order low-pass of ``cutoff_hz`` (discretised per dt)."""

    def __init__(self, cutoff_hz: float = 5.0) -> None:
        if cutoff_hz <= 0:
            raise ValueError(f"cutoff_hz must be > 0, got {cutoff_hz}")
        self.tau_s = 1.0 / (2.0 * math.pi * cutoff_hz)
        super().__init__()

    def _axis(self) -> _LowPassAxis:
        return _LowPassAxis(self.tau_s)


class _KalmanAxis:
    """Constant-velocity Kalman filter on one axis (white-acceleration process noise)."""

    def __init__(self, accel_std: float, meas_std: float) -> None:
        self.q, self.r = accel_std**2, meas_std**2
        self.p_mm: float | None = None
        self.v = 0.0
        self.P = [[0.0, 0.0], [0.0, 0.0]]

    def step(self, z: float, dt: float | None) -> tuple[float, float]:
        if self.p_mm is None:
            self.p_mm, self.v = z, 0.0
            self.P = [[self.r, 0.0], [0.0, 1e6]]  # position known to the noise, speed unknown
            return z, 0.0
        P = self.P
        if dt:
            # predict: x = F x, P = F P F' + Q for F = [[1, dt], [0, 1]]
            self.p_mm += self.v * dt
            p00 = P[0][0] + dt * (P[1][0] + P[0][1]) + dt * dt * P[1][1]
            p01, p10, p11 = P[0][1] + dt * P[1][1], P[1][0] + dt * P[1][1], P[1][1]
            q = self.q
            P = [
                [p00 + q * dt**4 / 4, p01 + q * dt**3 / 2],
                [p10 + q * dt**3 / 2, p11 + q * dt * dt],
            ]
        s = P[0][0] + self.r
        k0, k1 = P[0][0] / s, P[1][0] / s
        innovation = z - self.p_mm
        self.p_mm += k0 * innovation
        self.v += k1 * innovation
        self.P = [
            [(1 - k0) * P[0][0], (1 - k0) * P[0][1]],
            [P[1][0] - k1 * P[0][0], P[1][1] - k1 * P[0][1]],
        ]
        return self.p_mm, self.v


class KalmanEstimator(_TwoAxis):
    """Constant-velocity Kalman filter per axis.

    ``accel_std_mm_s2``: how hard the ball may accelerate unforeseen (a tilt of a few degrees
    gives several hundred mm/s²); ``meas_std_mm``: the vision's position noise.
    """

    def __init__(self, accel_std_mm_s2: float = 800.0, meas_std_mm: float = 1.5) -> None:
        if accel_std_mm_s2 <= 0 or meas_std_mm <= 0:
            raise ValueError("accel_std_mm_s2 and meas_std_mm must be > 0")
        self.accel_std, self.meas_std = accel_std_mm_s2, meas_std_mm
        super().__init__()

    def _axis(self) -> _KalmanAxis:
        return _KalmanAxis(self.accel_std, self.meas_std)


ESTIMATORS = {
    "raw": RawDifferenceEstimator,
    "lowpass": LowPassDerivativeEstimator,
    "kalman": KalmanEstimator,
}
DEFAULT_ESTIMATOR = "kalman"  # the smoothest speed on noisy vision (see the tests)


def make_estimator(name: str = "default", **options: float) -> Estimator:
    """``raw`` (the paper's), ``lowpass`` (cutoff_hz), ``kalman`` (accel/meas std), or
    ``default`` (:data:`DEFAULT_ESTIMATOR`)."""
    key = DEFAULT_ESTIMATOR if name == "default" else name
    if key not in ESTIMATORS:
        raise ValueError(f"unknown estimator {name!r} (known: default, {', '.join(ESTIMATORS)})")
    return ESTIMATORS[key](**options)


# ---------------------------------------------------------------------------------------------
# controllers


def _signal_value(signal: str, gain: float, pos: float, rate: float, target: float) -> float:
    """A bound input's value: the error, the rate (the derivative on the measurement: no kick
    when the set point jumps) or the position, times its gain."""
    if signal == "error":
        return gain * (pos - target)
    if signal == "rate":
        return gain * rate
    return gain * pos


def default_binding(ruleset: RuleSet) -> Binding:
    """A binding for a rule set that has none (a .fis file): the usual reading of its shape.

    One output: per axis, first input the position error, second (if any) the velocity.
    Two inputs and two outputs: each input the error of one axis (x then y); the output
    whose name says roll (else the first) is roll, the other pitch.
    """
    ins, outs = [v.name for v in ruleset.inputs], [v.name for v in ruleset.outputs]
    if len(outs) == 1 and len(ins) in (1, 2):
        signals = ["error", "rate"][: len(ins)]
        return Binding("per-axis", {n: InputBinding(s) for n, s in zip(ins, signals)})
    if len(outs) == 2 and len(ins) == 2:
        roll = next((n for n in outs if "roll" in n.lower()), outs[0])
        pitch = next(n for n in outs if n != roll)
        return Binding(
            "two-axis",
            {ins[0]: InputBinding("error", "x"), ins[1]: InputBinding("error", "y")},
            {roll: "roll", pitch: "pitch"},
        )
    raise ValueError(
        f"cannot tell how {ruleset.name!r} ({len(ins)} inputs, {len(outs)} "
        "outputs) connects to the ball; give the rule set a 'binding'"
    )


class FuzzyController:
    """A rule set driving the plate, through its :class:`~stewart_gui.core.fuzzy.Binding`.

    ``table=True`` evaluates a precomputed lookup table instead of the exact engine
    (``table_error_fraction`` then tells how far it may be off). After each update,
    ``last_inputs`` holds what the rule set was fed (per axis "x"/"y", or "xy"), and
    ``defaulted`` whether some output fell back to its default because no rule fired.
    The controller works on a snapshot of the rule set: after editing it, build a new
    controller and swap it in.
    """

    def __init__(
        self, ruleset: RuleSet, *, table: bool = False, output_limit_deg: float = math.inf
    ) -> None:
        ruleset = ruleset.copy()
        self.ruleset = ruleset
        self.binding = ruleset.binding or default_binding(ruleset)
        problems = [i.message for i in ruleset.errors()]
        if problems:
            raise ValueError(f"rule set {ruleset.name!r} is not valid: {problems[0]}")
        self.evaluator = compile_ruleset(ruleset)
        self._lut = self.evaluator.lookup_table() if table else None
        self.table_error_fraction = self._lut.max_error_fraction if self._lut else None
        own_limit = self.binding.output_limit_deg
        self.output_limit_deg = min(output_limit_deg, math.inf if own_limit is None else own_limit)
        self._scales = [self.binding.output_gains.get(n, 1.0) for n in self.evaluator.output_names]
        self._scaled = any(g != 1.0 for g in self._scales)
        self.name = ruleset.name
        # The binding as plain tuples for update(): (input name, signal, gain, axis).
        self._inputs = [
            (n, ib.signal, ib.gain, ib.axis or "x")
            for n, ib in ((v.name, self.binding.inputs[v.name]) for v in ruleset.inputs)
        ]
        self._per_axis = self.binding.mode == "per-axis"
        self.reset()

    def reset(self) -> None:
        self.last_inputs: dict[str, dict[str, float]] = {}
        self.defaulted = False

    def _run(self, values: list[float]) -> list[float]:
        """Outputs (in the rule set's order) for input values (in its order)."""
        if self._lut is not None:
            named = self._lut.evaluate(dict(zip(self.evaluator.input_names, values)))
            return [named[n] * g for n, g in zip(self.evaluator.output_names, self._scales)]
        out, fell_back = self.evaluator._evaluate_values(values)
        if fell_back:
            self.defaulted = True
        if self._scaled:
            return [v * g for v, g in zip(out, self._scales)]
        return out

    def _values(self, axes: str, pos: float, rate: float, target: float) -> list[float]:
        """The rule set's inputs for one axis (``axes``: its name, or "xy" for a two-axis
        rule set, whose inputs then name their own axes); kept in ``last_inputs``."""
        values = [
            _signal_value(signal, gain, pos, rate, target) for _, signal, gain, _ in self._inputs
        ]
        self.last_inputs[axes] = {n: v for (n, _, _, _), v in zip(self._inputs, values)}
        return values

    def update(
        self, state: BallState, setpoint_mm: tuple[float, float], dt_s: float
    ) -> TiltCommand:
        self.defaulted = False
        if self._per_axis:
            u_x = self._run(self._values("x", state.x_mm, state.vx_mm_s, setpoint_mm[0]))[0]
            u_y = self._run(self._values("y", state.y_mm, state.vy_mm_s, setpoint_mm[1]))[0]
            return _tilt(u_x, u_y, self.output_limit_deg)
        x = (state.x_mm, state.vx_mm_s, setpoint_mm[0])
        y = (state.y_mm, state.vy_mm_s, setpoint_mm[1])
        values = [
            _signal_value(signal, gain, *(x if axis == "x" else y))
            for _, signal, gain, axis in self._inputs
        ]  # each input names its axis
        self.last_inputs["xy"] = {n: v for (n, _, _, _), v in zip(self._inputs, values)}
        out = self._run(values)
        cmd = {
            self.binding.outputs[name]: value
            for name, value in zip(self.evaluator.output_names, out)
            if name in self.binding.outputs
        }
        limit = self.output_limit_deg
        return TiltCommand(_clamp(cmd["roll"], limit), _clamp(cmd["pitch"], limit))


class _PIDAxis:
    def __init__(self) -> None:
        self.integral = 0.0


class PIDController:
    """PID per axis on the position error, the baseline beside the fuzzy controllers.

    ``kp`` deg/mm, ``ki`` deg/(mm·s), ``kd`` deg/(mm/s). The derivative is the rate of the
    error as the loop gives it (the estimator's velocity relative to a moving set point, see
    ``LoopConfig.relative_rate``): no kick on a set-point step, and no drag on a trajectory.
    Anti-windup by clamping: the integral stops growing while the output is saturated in the
    direction the error pushes it, and only runs within ``integral_band_mm`` of the set point
    (far away, the proportional part has all the work). The defaults place the poles of a
    ping-pong ball (a = 3/5·g·sin(tilt), 103 mm/s² per degree) at a natural frequency of
    5 rad/s with damping 0.8; ``stewart-gui tune --controller pid`` tunes them.
    """

    def __init__(
        self,
        kp: float = 0.24,
        ki: float = 0.05,
        kd: float = 0.078,
        *,
        output_limit_deg: float = 8.0,
        integral_band_mm: float = 20.0,
    ) -> None:
        self.kp, self.ki, self.kd = kp, ki, kd
        self.output_limit_deg = output_limit_deg
        self.integral_band_mm = integral_band_mm
        self.name = "PID"
        self.reset()

    def reset(self) -> None:
        self._axes = {"x": _PIDAxis(), "y": _PIDAxis()}

    def _axis(self, a: _PIDAxis, error: float, rate: float, dt: float) -> float:
        integrate = dt > 0.0 and abs(error) <= self.integral_band_mm
        trial = a.integral + error * dt if integrate else a.integral
        u = self.kp * error + self.ki * trial + self.kd * rate
        limit = self.output_limit_deg
        if abs(u) <= limit or (u > 0) != (error > 0):
            a.integral = trial  # integrate only while it does not wind the output further
        else:
            u = self.kp * error + self.ki * a.integral + self.kd * rate
        return u

    def update(
        self, state: BallState, setpoint_mm: tuple[float, float], dt_s: float
    ) -> TiltCommand:
        u_x = self._axis(self._axes["x"], state.x_mm - setpoint_mm[0], state.vx_mm_s, dt_s)
        u_y = self._axis(self._axes["y"], state.y_mm - setpoint_mm[1], state.vy_mm_s, dt_s)
        return _tilt(u_x, u_y, self.output_limit_deg)


G_MM_S2 = 9810.0


@dataclass
class Compensation:
    """What :class:`CompensatedController` adds to a controller (all per axis).

    predict: feed the controller the ball as it will be when the servos act on this command
    (``delay_s`` ahead, by the rolling law from the tilts already commanded). feedforward: add
    the tilt that gives the set point's own acceleration. integral_gain (deg/(mm·s)): integral
    action on the predicted error within ``integral_band_mm``, at most ``integral_limit_deg``
    (a plate that is not level at home, a camera off scale). rolling_factor: k of the ball
    (3/5 for a ping-pong ball). delay_s: the rig's, from the moment a measured position was
    true to the servos acting (set from the rig's facts when the loop is built; see
    :class:`RigFacts`); stamp_lag_s: how much
    of it is before the measurement's timestamp (a webcam stamped on arrival: its latency).

    The servos (degrees of servo angle; a rig profile or a fit gives them, see
    :meth:`CompensatedController.set_rig`): servo_backlash_deg and
    servo_dead_band_deg, whose play the output stage undoes (:class:`_PlayInverse`; a servo
    counts as reversed once its desired angle came back ``reversal_deg``), ``play_fraction`` of
    it (a servo stops anywhere within its dead band, and the play told is a fit's, ±50 %: the
    whole of it over-corrects and rings); servo_rate_deg_s,
    the speed at which the prediction lets the tilt reach a command (0: at once).

    observer: estimate position, speed and a bias acceleration with a Kalman filter whose known
    input is the commanded tilt (``measurement_noise_mm`` σ of a position, ``accel_noise_mm_s2``
    σ of the unmodelled acceleration, ``bias_noise_mm_s2`` the bias' drift per √s); the
    controller acts on it, cancels its bias and undoes the servos' play once the ball has stayed
    within ``observer_band_mm`` of the set point for ``observer_dwell_s`` (until it leaves twice
    that band), and on the loop's estimate before (the approach the inner controller was tuned
    on). Without the observer the play inverse always acts.

    approach: far from the set point, a time-optimal-like law takes over from the inner
    controller (:meth:`CompensatedController._approach`): it drives the ball onto a braking
    curve, the speed v_b(d) = A·(√(T² + 2d/A) − T) from which full tilt stops it in the distance
    d left (A = ``approach_accel_fraction`` · k·g·sin(limit), T the half time the servos' tilt
    rate needs to swing the plate from one limit to the other, both axes at once), as a
    velocity loop on the predicted state (the observer's once it runs) whose gain times the
    delay it predicts across is ``approach_loop_gain``; within ``approach_near_mm`` of the set
    point the inner controller alone acts, beyond ``approach_far_mm`` the approach alone,
    blended linearly between.
    """

    predict: bool = True
    feedforward: bool = True
    integral_gain: float = 0.0
    integral_limit_deg: float = 1.5
    integral_band_mm: float = 20.0
    rolling_factor: float = 3.0 / 5.0
    delay_s: float = 0.045
    stamp_lag_s: float = 0.0
    output_limit_deg: float = 10.0
    observer: bool = False
    measurement_noise_mm: float = 0.5
    accel_noise_mm_s2: float = 300.0
    bias_noise_mm_s2: float = 20.0
    observer_band_mm: float = 10.0
    observer_dwell_s: float = 0.3
    servo_rate_deg_s: float = 0.0
    servo_backlash_deg: float = 0.0
    servo_dead_band_deg: float = 0.0
    play_fraction: float = 1.0
    reversal_deg: float = 0.05
    level_trim: bool = False
    approach: bool = False
    approach_accel_fraction: float = 0.7
    approach_loop_gain: float = 1.15
    approach_near_mm: float = 10.0
    approach_far_mm: float = 30.0

    def __post_init__(self) -> None:
        for name in (
            "integral_gain",
            "integral_limit_deg",
            "integral_band_mm",
            "delay_s",
            "stamp_lag_s",
            "servo_backlash_deg",
            "servo_dead_band_deg",
            "reversal_deg",
            "play_fraction",
            "observer_band_mm",
            "observer_dwell_s",
            "servo_rate_deg_s",
            "approach_near_mm",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"compensation {name} must be >= 0, not {v}")
        for name in (
            "rolling_factor",
            "output_limit_deg",
            "measurement_noise_mm",
            "accel_noise_mm_s2",
            "bias_noise_mm_s2",
            "approach_accel_fraction",
            "approach_loop_gain",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"compensation {name} must be > 0, not {v}")
        if not self.approach_accel_fraction <= 1.0:
            raise ValueError("compensation approach_accel_fraction must be at most 1")
        if not (
            math.isfinite(self.approach_far_mm) and self.approach_far_mm > self.approach_near_mm
        ):
            raise ValueError("compensation approach_far_mm must exceed approach_near_mm")
        if self.stamp_lag_s > self.delay_s:
            raise ValueError("compensation stamp_lag_s cannot exceed delay_s")

    @classmethod
    def from_toml(cls, path: str | Path) -> Compensation:
        """Read ``[compensation]`` from a ``.control.toml`` file (parsed, never executed)."""
        from stewart_gui.core import toml_compat as tomllib

        path = Path(path)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise ValueError(f"{path.name}: cannot read ({exc})") from None
        table = data.get("compensation")
        if not isinstance(table, dict) or set(data) - {"compensation"}:
            raise ValueError(f"{path.name}: expected one [compensation] table")
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(table) - known
        if unknown:
            raise ValueError(
                f"{path.name}: unknown key(s) {', '.join(sorted(unknown))} in [compensation] "
                f"(known: {', '.join(sorted(known))})"
            )
        for key, value in table.items():
            want_bool = isinstance(getattr(cls, key, None), bool)
            if want_bool != isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{path.name}: [compensation] {key} has the wrong type: {value!r}")
        values: dict[str, Any] = {
            k: (v if isinstance(v, bool) else float(v)) for k, v in table.items()
        }
        try:
            return cls(**values)
        except ValueError as exc:
            raise ValueError(f"{path.name}: {exc}") from None

    def to_toml(self) -> str:
        import tomli_w

        return tomli_w.dumps({"compensation": dataclasses.asdict(self)})


@dataclass(frozen=True)
class RigFacts:
    """What a controller may know of its rig, as plain data: all a user could measure (a rig
    profile says it for the twin; on hardware, what ``stewart-gui fit`` found).

    delay_s: from the moment a measured position was true to the servos acting on the command
    computed from it (camera latency, half a frame of waiting for the tick, the servos' lag);
    stamp_lag_s: the part of it before the measurement's timestamp (a webcam stamped on
    arrival: its latency). servo_backlash_deg, servo_dead_band_deg: the servos' play (degrees
    of servo angle); servo_rate_deg_s: their speed under load (0: not known). level_roll_deg,
    level_pitch_deg: how far the plate is off level at home. plate_motion: the plate's own
    turning acts on the ball (a real plate's always does; the default twin leaves it out),
    plate_lever_mm the height of the ball's centre above the plate's rotation centre (the
    ball's radius plus how far the pivot is below the surface).

    Build it with :meth:`from_profile`, :meth:`from_sim_config` or
    :func:`stewart_gui.core.rig.controller_facts` (any rig); give it with :func:`tell_rig`.
    """

    delay_s: float = 0.0
    stamp_lag_s: float = 0.0
    servo_backlash_deg: float = 0.0
    servo_dead_band_deg: float = 0.0
    servo_rate_deg_s: float = 0.0
    level_roll_deg: float = 0.0
    level_pitch_deg: float = 0.0
    plate_motion: bool = False
    plate_lever_mm: float = 0.0

    #: The servos' lag assumed when nothing measured it (s), as the default twin's.
    DEFAULT_SERVO_LAG_S = 0.02

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not math.isfinite(v) or (v < 0.0 and not f.name.startswith("level_")):
                raise ValueError(f"rig fact {f.name} must be finite and >= 0, not {v}")
        if self.stamp_lag_s > self.delay_s:
            raise ValueError("rig fact stamp_lag_s cannot exceed delay_s")

    @classmethod
    def timing(
        cls,
        latency_s: float,
        frame_rate_hz: float,
        *,
        on_arrival: bool,
        servo_lag_s: float = DEFAULT_SERVO_LAG_S,
        **servos: Any,
    ) -> RigFacts:
        """From a camera's latency and frame rate (``on_arrival``: frames stamped when they
        arrive) and the servos' lag; ``servos``: the other fields."""
        return cls(
            delay_s=latency_s + 0.5 / frame_rate_hz + servo_lag_s,
            stamp_lag_s=latency_s if on_arrival else 0.0,
            **servos,
        )

    @classmethod
    def from_sim_config(cls, config, *, camera: bool = True) -> RigFacts:
        """The facts of a simulator's :class:`~stewart_gui.core.sim.rig.SimConfig` (``camera``:
        the loop reads its camera; False: its true ball, no latency and no waiting)."""
        ideal, servo = config.ideal, config.servo
        latency = config.timing.latency_s
        if latency is None:
            latency = config.camera.latency_frames / config.camera.fps
        # the rated speed, the lifting half of the moves slower by the load's share
        rate = 60.0 / servo.speed_s_per_60deg * (1.0 - 0.5 * servo.load_slowdown)
        servos = {
            "servo_lag_s": 0.0 if ideal else servo.lag_s,
            "servo_backlash_deg": 0.0 if ideal else servo.backlash_deg,
            "servo_dead_band_deg": 0.0 if ideal else servo.dead_band_deg,
            "servo_rate_deg_s": 0.0 if ideal else rate,
            "level_roll_deg": config.plant.level_roll_deg,
            "level_pitch_deg": config.plant.level_pitch_deg,
            "plate_motion": config.plant.plate_motion,
            "plate_lever_mm": config.plant.ball.radius_mm + config.plant.pivot_below_mm,
        }
        if not camera:
            return cls.timing(0.0, math.inf, on_arrival=False, **servos)
        return cls.timing(
            latency, config.camera.fps, on_arrival=config.timing.timestamp == "arrival", **servos
        )

    @classmethod
    def from_profile(cls, profile) -> RigFacts:
        """The facts of a :class:`~stewart_gui.core.sim.profiles.RigProfile`."""
        return cls.from_sim_config(profile.sim_config(), camera=profile.sensor == "camera")

    def measured(
        self,
        *,
        latency_s: float = 0.0,
        level_deg: float = 0.0,
        servo_rate: float = 1.0,
        backlash: float = 1.0,
    ) -> RigFacts:
        """These facts as a fit could give them: the latency ``latency_s`` off (delay and stamp
        lag), the level ``level_deg`` off on both axes, the servo rate and backlash times the
        factors."""
        stamp = self.stamp_lag_s + latency_s if self.stamp_lag_s > 0.0 else 0.0
        return dataclasses.replace(
            self,
            delay_s=max(0.0, self.delay_s + latency_s),
            stamp_lag_s=max(0.0, stamp),
            servo_rate_deg_s=self.servo_rate_deg_s * servo_rate,
            servo_backlash_deg=self.servo_backlash_deg * backlash,
            level_roll_deg=self.level_roll_deg + level_deg,
            level_pitch_deg=self.level_pitch_deg + level_deg,
        )


def tell_rig(controller, facts: RigFacts) -> None:
    """Give ``controller`` its rig's facts, if it takes them (a compensated controller, or a
    wrapper that passes them on through its own ``set_rig``); else nothing."""
    set_rig = getattr(controller, "set_rig", None)
    if set_rig is not None:
        set_rig(facts)


class _Observer:
    """Per axis a Kalman filter on position, velocity and a constant bias acceleration (a plate
    not level, the servos' steady error), the commanded tilts' acceleration a known input."""

    def __init__(self, t_s: float, z: tuple[float, float], v0: list[float], comp) -> None:
        self.t_s = t_s
        self.p = [float(z[0]), float(z[1])]
        self.v = [float(v0[0]), float(v0[1])]
        self.b = [0.0, 0.0]
        r = comp.measurement_noise_mm**2
        # the position known to the noise, the speed roughly, the bias zero until it drifts
        self.P = [[[r, 0.0, 0.0], [0.0, 200.0**2, 0.0], [0.0, 0.0, 0.0]] for _ in (0, 1)]

    def correct(self, z: tuple[float, float], h: float, comp) -> None:
        qa, qb = comp.accel_noise_mm_s2**2, comp.bias_noise_mm_s2**2
        r = comp.measurement_noise_mm**2
        h2 = h * h
        for i in (0, 1):
            P = self.P[i]
            # P = F P F' + Q, F = [[1, h, h²/2], [0, 1, h], [0, 0, 1]]
            F = ((1.0, h, 0.5 * h2), (0.0, 1.0, h), (0.0, 0.0, 1.0))
            FP = [[sum(F[r_][k] * P[k][c] for k in range(3)) for c in range(3)] for r_ in range(3)]
            P = [[sum(FP[r_][k] * F[c][k] for k in range(3)) for c in range(3)] for r_ in range(3)]
            P[0][0] += qa * h2 * h2 / 4.0
            P[0][1] += qa * h2 * h / 2.0
            P[1][0] += qa * h2 * h / 2.0
            P[1][1] += qa * h2
            P[2][2] += qb * h
            s = P[0][0] + r
            k = [P[j][0] / s for j in range(3)]
            innovation = z[i] - self.p[i]
            self.p[i] += k[0] * innovation
            self.v[i] += k[1] * innovation
            self.b[i] += k[2] * innovation
            self.P[i] = [[P[a][c] - k[a] * P[0][c] for c in range(3)] for a in range(3)]


class _PlayInverse:
    """The inverse of the servos' play (dead band and backlash) in the command's tilt.

    A servo whose command moves up leaves its horn ``w`` = dead band + backlash/2 below the
    command (the motor stops once inside its dead band, and the horn trails the motor by half
    the gear's play); moving down, ``w`` above. Per servo the direction of its last motion
    ``s`` (±1, 0 before the first; it flips once the desired angle has come back by more than
    ``reversal_deg`` from its turning point), the horns' errors −w·s tilt the plate by
    −w·M·s, M the roll and pitch rows of the inverse Jacobian at home: adding w·M·s to the
    command cancels them (to first order; the small shifts in x, y, z and yaw remain).
    """

    def __init__(self, geometry, comp) -> None:
        play = comp.servo_dead_band_deg + 0.5 * comp.servo_backlash_deg
        self.width_deg = comp.play_fraction * play
        self.reversal_deg = comp.reversal_deg
        self.tilt_rate_deg_s = (0.0, 0.0)
        self._rate_deg_s = comp.servo_rate_deg_s
        if self.width_deg <= 0.0 and comp.servo_rate_deg_s <= 0.0:
            return
        import numpy as np

        from stewart_gui.core.geometry import PlatformGeometry, Pose
        from stewart_gui.core.kinematics import servo_jacobian

        jac = servo_jacobian(geometry or PlatformGeometry.default(), Pose())
        inv = np.linalg.inv(jac)
        # servo angle per degree of roll and of pitch; roll and pitch per degree of servo angle
        self._servo = [(float(r), float(p)) for r, p in jac[:, 3:5]]
        if comp.servo_rate_deg_s > 0.0:  # the servo that moves most per degree sets the pace
            roll, pitch = np.abs(jac[:, 3:5]).max(axis=0)
            self.tilt_rate_deg_s = (comp.servo_rate_deg_s / pitch, comp.servo_rate_deg_s / roll)
        self._tilt = (inv[3].tolist(), inv[4].tolist())
        n = len(self._servo)
        self._dir = [0] * n
        self._turn = [0.0] * n

    def swing_s(self, u_x: float, u_y: float) -> float:
        """How long the servos take (at the servo rate; 0 if not known) to move the plate's
        tilt by (u_x, u_y): the busiest servo's share of that move, at its rate."""
        if self._rate_deg_s <= 0.0:
            return 0.0
        roll, pitch = u_y, -u_x
        return max(abs(jr * roll + jp * pitch) for jr, jp in self._servo) / self._rate_deg_s

    def apply(self, u_x: float, u_y: float) -> tuple[float, float]:
        """The command (per-axis u) with the play's inverse added."""
        w = self.width_deg
        if w <= 0.0:
            return u_x, u_y
        roll, pitch = u_y, -u_x
        d_roll = d_pitch = 0.0
        rev = self.reversal_deg
        for i, (jr, jp) in enumerate(self._servo):
            a = jr * roll + jp * pitch  # the servo's desired angle, from home
            s, turn = self._dir[i], self._turn[i]
            if s == 0:
                if abs(a - turn) > rev:
                    s, turn = (1 if a > turn else -1), a
            elif (a - turn) * s > 0.0:
                turn = a  # still moving the same way: the turning point follows
            elif abs(a - turn) > rev:
                s, turn = -s, a
            self._dir[i], self._turn[i] = s, turn
            if s:
                d_roll += self._tilt[0][i] * w * s
                d_pitch += self._tilt[1][i] * w * s
        return u_x - d_pitch, u_y + d_roll


class CompensatedController:
    """A controller made ready for a real rig's delays: latency-compensating prediction,
    trajectory feedforward and integral action around any per-axis controller.

    Each update: the ball's state (measured at ``state.t_s``) is carried ``delay_s`` ahead
    by the rolling law a = −k·g·sin(u) under the tilts this controller has already commanded
    that will act in that window (each acts ``delay_s`` after the measurement it answered);
    the set point is carried ahead by its own velocity and acceleration (differences of the
    set points it was given); the inner controller answers that future; then the feedforward
    tilt asin(a_set/(k·g)) and the integral are added. Signs: per axis ``u`` pushes the ball
    toward the axis' negative side (module docstring).
    """

    def __init__(self, inner: Controller, compensation: Compensation | None = None) -> None:
        self.inner = inner
        self.compensation = compensation or Compensation()
        self.output_limit_deg = self.compensation.output_limit_deg
        self.name = getattr(inner, "name", "controller")
        self._geometry: Any = None
        self._facts = RigFacts()
        self.reset()

    def set_geometry(self, geometry) -> None:
        """The platform whose servos' play :attr:`Compensation.servo_backlash_deg` and
        ``servo_dead_band_deg`` describe (default: the shipped geometry)."""
        self._geometry = geometry
        self._play = _PlayInverse(geometry, self.compensation)

    @property
    def delay_s(self) -> float:
        return self.compensation.delay_s

    @property
    def rig_facts(self) -> RigFacts:
        """What this controller was told of its rig (:meth:`set_rig`)."""
        return self._facts

    @property
    def last_inputs(self) -> dict:
        """What the inner (fuzzy) controller was fed last, for the GUI's live point."""
        return getattr(self.inner, "last_inputs", {})

    @property
    def defaulted(self) -> bool:
        return bool(getattr(self.inner, "defaulted", False))

    def set_rig(self, facts: RigFacts) -> None:
        """What this controller may know of its rig (:class:`RigFacts`): the delay it predicts
        across, the servos' play it undoes and their rate, the plate's level error it trims."""
        self.compensation = dataclasses.replace(
            self.compensation,
            delay_s=facts.delay_s,
            stamp_lag_s=facts.stamp_lag_s,
            servo_backlash_deg=facts.servo_backlash_deg,
            servo_dead_band_deg=facts.servo_dead_band_deg,
            servo_rate_deg_s=facts.servo_rate_deg_s,
        )
        self._facts = facts
        self.reset()

    def reset(self) -> None:
        self.inner.reset()
        self._history: list[tuple[float, float, float]] = []  # (t_s, u_x, u_y) commanded
        self._sp: list[tuple[float, float, float]] = []  # the last set points (t_s, x, y)
        # a known level error trimmed from the start (a plate at roll r, pitch p at home: the
        # ball sees u_y + r and u_x - p), else the integral finds it
        trim = (self._facts.level_pitch_deg, -self._facts.level_roll_deg)
        lim = self.compensation.integral_limit_deg
        self._integral = [_clamp(v, lim) if self.compensation.level_trim else 0.0 for v in trim]
        self._obs: _Observer | None = None
        self._near_since: float | None = None
        self._play = _PlayInverse(self._geometry, self.compensation)

    def _setpoint_motion(self, t: float, sp: tuple[float, float]):
        """Set point velocity and acceleration (mm/s, mm/s²) per axis, by differences."""
        h = self._sp
        if h and t <= h[-1][0]:
            h[-1] = (h[-1][0], sp[0], sp[1])
        else:
            h.append((t, sp[0], sp[1]))
            if len(h) > 3:
                del h[0]
        v = [0.0, 0.0]
        a = [0.0, 0.0]
        if len(h) >= 2:
            (t1, *p1), (t2, *p2) = h[-2], h[-1]
            v = [(p2[i] - p1[i]) / (t2 - t1) for i in (0, 1)]
            if len(h) == 3:
                t0, *p0 = h[0]
                v0 = [(p1[i] - p0[i]) / (t1 - t0) for i in (0, 1)]
                a = [(v[i] - v0[i]) / (0.5 * (t2 - t0)) for i in (0, 1)]
        return v, a

    def _carry(
        self,
        p: list[float],
        v: list[float],
        t_from: float,
        t_to: float,
        bias: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        """Carry (p, v) from the true time ``t_from`` to ``t_to`` (in place) under the tilts
        commanded, each in effect from its measurement's stamp + the action delay (delay −
        stamp lag) and approached at most at the servos' tilt rate (level before the first),
        plus a constant ``bias`` acceleration (mm/s²) per axis; on a rig whose facts say the
        plate's own motion acts on the ball, with it (:meth:`_turning`)."""
        comp = self.compensation
        act = comp.delay_s - comp.stamp_lag_s
        kg = comp.rolling_factor * G_MM_S2
        turning = self._facts.plate_motion
        for i in (0, 1):
            rate = self._play.tilt_rate_deg_s[i]
            events = [(tm + act, cmd[i]) for tm, *cmd in self._history]
            u = target = 0.0
            tau = -math.inf
            for edge, command in (*events, (math.inf, 0.0)):
                # From tau to edge the tilt moves from u toward target, then holds.
                while tau < edge and tau < t_to:
                    if u != target and rate > 0.0:
                        end = min(edge, tau + abs(target - u) / rate)
                        u_end = u + math.copysign(rate, target - u) * (end - tau)
                        if end < edge:
                            u_end = target
                    else:
                        end, u_end = edge, target
                    lo, hi = max(tau, t_from), min(end, t_to)
                    if hi > lo:
                        slope = 0.0 if end == tau or math.isinf(tau) else (u_end - u) / (end - tau)
                        base = u if math.isinf(tau) else u + slope * (lo - tau)
                        a0 = bias[i] - kg * math.sin(math.radians(base))
                        a1 = bias[i] - kg * math.sin(math.radians(base + slope * (hi - lo)))
                        span = hi - lo
                        if turning and slope:
                            a0, a1 = self._turning(p, v, i, slope, span, a0, a1)
                        p[i] += v[i] * span + span * span * (2.0 * a0 + a1) / 6.0
                        v[i] += 0.5 * (a0 + a1) * span
                    tau, u = end, u_end
                if edge >= t_to:
                    break
                target = command
                if rate <= 0.0:
                    u = command

    def _turning(
        self,
        p: list[float],
        v: list[float],
        i: int,
        slope: float,
        span: float,
        a0: float,
        a1: float,
    ) -> tuple[float, float]:
        """The plate turning at ``slope`` (deg/s) on axis ``i`` for ``span`` (s): it throws the
        ball out, k·x·θ̇² (added to the accelerations a0, a1 returned), and the turn's start
        and stop (k·h·θ̈, h the ball's centre above the plate's rotation centre) shift it by
        k·h·Δθ (added to ``p[i]``; the speed kept is the ball's without the turn's share)."""
        k = self.compensation.rolling_factor
        turn = math.radians(slope)
        spin = k * turn * turn * (p[i] + 0.5 * v[i] * span)
        p[i] += k * self._facts.plate_lever_mm * turn * span
        return a0 + spin, a1 + spin

    def _observe(self, t_true: float, z: tuple[float, float], v0: list[float]) -> None:
        """The observer's step: carry its state to ``t_true`` under the commanded tilts and
        its bias, then correct it with the measured position ``z`` (Kalman, per axis)."""
        comp = self.compensation
        obs = self._obs
        if obs is None or not (0.0 < t_true - obs.t_s <= self.OBSERVER_GAP_S):
            if obs is not None and t_true == obs.t_s:
                return
            self._obs = _Observer(t_true, z, v0, comp)
            return
        h = t_true - obs.t_s
        self._carry(obs.p, obs.v, obs.t_s, t_true, (obs.b[0], obs.b[1]))
        obs.t_s = t_true
        obs.correct(z, h, comp)

    #: A gap between measurements longer than this (s) restarts the observer.
    OBSERVER_GAP_S = 0.4

    def _approach(self, error: float, rate: float, inner: float, half: float) -> float:
        """One axis's command with the approach law blended in (:class:`Compensation`):
        ``error`` and ``rate`` the (predicted) ball relative to the set point, ``inner`` the
        inner controller's command, ``half`` half the time the servos need to swing the plate
        from full tilt one way to full tilt the other (both axes at once while both approach).

        A proximate time-optimal law: u = K·(rate + sign(error)·g(|error|)), saturated. Far
        out g is the braking curve less the speed s = limit/K the loop needs to ask for full
        tilt, so that on the curve itself the plate is full back; near the set point g is the
        line λ·d tangent to that curve through the origin (a linear PD of K·λ and K).
        """
        comp = self.compensation
        d = abs(error)
        if d <= comp.approach_near_mm:
            return inner
        limit = self.output_limit_deg
        # the velocity loop's gain K (deg per mm/s): its rate K·k·g·π/180 (1/s) times the
        # delay it predicts across is the loop gain asked for (the delay bounds how stiff the
        # loop can be; one control period at least)
        kg_deg = comp.rolling_factor * G_MM_S2 * math.pi / 180.0
        gain = comp.approach_loop_gain / (kg_deg * max(comp.delay_s, 0.01))
        accel = comp.approach_accel_fraction * comp.rolling_factor * G_MM_S2
        accel *= math.sin(math.radians(limit))
        slack = limit / gain
        # the tangent point: q = sqrt(half² + 2·d_t/accel), the line's slope 1/q
        lead = accel * half + slack
        q = (lead + math.sqrt(lead * lead - (accel * half) ** 2)) / accel
        if d <= 0.5 * accel * (q * q - half * half):
            target = d / q
        else:
            target = accel * (math.sqrt(half * half + 2.0 * d / accel) - half) - slack
        sign = 1.0 if error > 0.0 else -1.0
        far = _clamp(gain * (rate + sign * target), limit)
        w = min(1.0, (d - comp.approach_near_mm) / (comp.approach_far_mm - comp.approach_near_mm))
        return w * far + (1.0 - w) * inner

    def update(
        self, state: BallState, setpoint_mm: tuple[float, float], dt_s: float
    ) -> TiltCommand:
        comp = self.compensation
        t = state.t_s
        v_sp, a_sp = self._setpoint_motion(t, setpoint_mm)
        # The loop gives the velocity relative to a moving set point: the ball's own, back.
        p = [state.x_mm, state.y_mm]
        v = [state.vx_mm_s + v_sp[0], state.vy_mm_s + v_sp[1]]
        sp = list(setpoint_mm)
        bias = (0.0, 0.0)
        t_true, t_act = t - comp.stamp_lag_s, t + comp.delay_s - comp.stamp_lag_s
        regulating = not comp.observer
        predicting = comp.predict and comp.delay_s > 0.0
        if comp.observer:
            self._observe(t_true, (state.x_mm, state.y_mm), v)
        if predicting:
            self._carry(p, v, t_true, t_act)
        obs = self._obs
        near = (p, v)  # the approach law's state: the observer's, quieter, once it runs
        holding = False  # the ball held near the set point: the approach law stands down
        if obs is not None:
            # Once the ball has stayed near the set point for a while, the observer's quieter
            # state (small moves: the servos follow the commands as its model says); on the
            # way there, the measured state the inner controller was tuned on.
            q, w = list(obs.p), list(obs.v)
            if predicting:
                self._carry(q, w, t_true, t_act, (obs.b[0], obs.b[1]))
            near = (q, w)
            far = math.hypot(p[0] - setpoint_mm[0], p[1] - setpoint_mm[1])
            band = comp.observer_band_mm
            if far > 2.0 * band:
                self._near_since = None
            elif far <= band and self._near_since is None:
                self._near_since = t
            if self._near_since is not None and t - self._near_since >= comp.observer_dwell_s:
                bias = (obs.b[0], obs.b[1])
                p, v = q, w
                regulating = holding = True
        if predicting:
            d = comp.delay_s - comp.stamp_lag_s  # the set point is known at the stamp
            sp = [sp[i] + v_sp[i] * d + 0.5 * a_sp[i] * d * d for i in (0, 1)]
            v_sp = [v_sp[i] + a_sp[i] * d for i in (0, 1)]
        ahead = BallState(t, p[0], p[1], v[0] - v_sp[0], v[1] - v_sp[1])
        cmd = self.inner.update(ahead, (sp[0], sp[1]), dt_s)
        u = [-cmd.pitch_deg, cmd.roll_deg]
        kg = comp.rolling_factor * G_MM_S2
        if comp.approach and not holding:
            pa, va = near
            errors = [pa[i] - sp[i] for i in (0, 1)]
            swing = [
                math.copysign(self.output_limit_deg, e) if abs(e) > comp.approach_near_mm else 0.0
                for e in errors
            ]
            half = self._play.swing_s(swing[0], swing[1])  # from +limit to -limit: twice this
            u = [self._approach(errors[i], va[i] - v_sp[i], u[i], half) for i in (0, 1)]
        for i in (0, 1):
            if comp.feedforward:
                u[i] -= math.degrees(math.asin(_clamp(a_sp[i] / kg, 0.5)))
            error = p[i] - sp[i]
            if comp.integral_gain > 0.0 and dt_s > 0.0 and abs(error) <= comp.integral_band_mm:
                self._integral[i] = _clamp(
                    self._integral[i] + comp.integral_gain * error * dt_s, comp.integral_limit_deg
                )
            static = self._integral[i]
            if bias[i]:  # the tilt that cancels the observed bias acceleration
                static += math.degrees(math.asin(_clamp(bias[i] / kg, 0.5)))
            u[i] += _clamp(static, comp.integral_limit_deg)
        limit = self.output_limit_deg
        u = [_clamp(u[0], limit), _clamp(u[1], limit)]
        out = self._play.apply(u[0], u[1])
        if not regulating:
            out = (u[0], u[1])
        hist = self._history
        if hist and t <= hist[-1][0]:
            hist[-1] = (hist[-1][0], u[0], u[1])
        else:
            hist.append((t, u[0], u[1]))
        horizon = t - comp.delay_s - 0.5
        while len(hist) > 2 and hist[1][0] < horizon:
            del hist[0]
        return _tilt(out[0], out[1], limit)


def compensation_path(rules_path: Path) -> Path:
    """Where a rule set's compensation lives: ``NAME.control.toml`` beside ``NAME.json``."""
    return rules_path.with_name(rules_path.stem + ".control.toml")


def make_controller(name_or_path: str | Path, **options) -> Controller:
    """A controller from "pid", a shipped preset name (``preset_names()``: fuzzy1, fuzzy2,
    fuzzy3, fuzzy-pd, tuned-pd), a rule-set JSON file or a MATLAB .fis file. ``options`` go to
    the controller's constructor. A rule set with a ``NAME.control.toml`` beside it (the
    shipped tuned-pd has one) comes wrapped in a :class:`CompensatedController`."""
    text = str(name_or_path)
    if text == "pid":
        return PIDController(**options)
    suffix = Path(text).suffix.lower()
    if text not in preset_names() and suffix not in (".json", ".fis"):
        raise ValueError(
            f"unknown controller {text!r}: use 'pid', a preset "
            f"({', '.join(preset_names())}), a rule-set .json or a .fis file"
        )
    return with_compensation(FuzzyController(load_ruleset(text), **options), text)


def compensation_file(name_or_path: str | Path) -> Path | None:
    """The ``NAME.control.toml`` that comes with a rule set (a preset name, a .json or a .fis
    path), or None when it has none."""
    text = str(name_or_path)
    if Path(text).suffix.lower() in (".json", ".fis"):
        extra = compensation_path(Path(text))
    else:
        from stewart_gui.data_files import resources_dir

        extra = compensation_path(resources_dir() / "presets" / f"{text}.json")
    return extra if extra.is_file() else None


def copy_compensation(name_or_path: str | Path, rules_path: Path) -> Path | None:
    """Write the compensation of the rule set ``name_or_path`` (if it has one) beside
    ``rules_path`` (a .json or .fis just written), so that loading that file gives the same
    controller; returns the file written, or None. Parsed and written again, never copied
    blind (ValueError for a bad one)."""
    extra = compensation_file(name_or_path)
    if extra is None:
        return None
    target = compensation_path(rules_path)
    if target.resolve() != extra.resolve():
        target.write_text(Compensation.from_toml(extra).to_toml(), encoding="utf-8")
    return target


def with_compensation(controller: Controller, name_or_path: str | Path) -> Controller:
    """``controller`` wrapped in a :class:`CompensatedController` if the rule set it was made
    from (a preset name, a .json or a .fis path) has a ``NAME.control.toml`` beside it; else
    itself."""
    extra = compensation_file(name_or_path)
    if extra is not None:  # the rule set comes with latency compensation, feedforward, integral
        return CompensatedController(controller, Compensation.from_toml(extra))
    return controller


# ---------------------------------------------------------------------------------------------
# set-point trajectories


class Trajectory(Protocol):
    """A set point that may move: ``position(t_s) -> (x_mm, y_mm)``."""

    def position(self, t_s: float) -> tuple[float, float]: ...


@dataclass(frozen=True)
class FixedPoint:
    x_mm: float = 0.0
    y_mm: float = 0.0

    def position(self, t_s: float) -> tuple[float, float]:
        return self.x_mm, self.y_mm


@dataclass(frozen=True)
class Circle:
    """Counter-clockwise circle starting at (cx + r, cy)."""

    radius_mm: float = 60.0
    period_s: float = 10.0
    center_mm: tuple[float, float] = (0.0, 0.0)

    def position(self, t_s: float) -> tuple[float, float]:
        a = 2.0 * math.pi * t_s / self.period_s
        return (
            self.center_mm[0] + self.radius_mm * math.cos(a),
            self.center_mm[1] + self.radius_mm * math.sin(a),
        )


@dataclass(frozen=True)
class FigureEight:
    """Lissajous 1:2 figure eight, ``width_mm`` across and ``height_mm`` high, through the centre."""

    width_mm: float = 120.0
    height_mm: float = 60.0
    period_s: float = 12.0
    center_mm: tuple[float, float] = (0.0, 0.0)

    def position(self, t_s: float) -> tuple[float, float]:
        a = 2.0 * math.pi * t_s / self.period_s
        return (
            self.center_mm[0] + self.width_mm / 2.0 * math.sin(a),
            self.center_mm[1] + self.height_mm / 2.0 * math.sin(2.0 * a),
        )


@dataclass(frozen=True)
class Square:
    """Around a square of side ``side_mm`` at constant speed, counter-clockwise from the
    bottom-left corner, once per ``period_s``."""

    side_mm: float = 100.0
    period_s: float = 16.0
    center_mm: tuple[float, float] = (0.0, 0.0)

    def position(self, t_s: float) -> tuple[float, float]:
        s = 4.0 * ((t_s / self.period_s) % 1.0)  # 0..4: which edge, and how far along it
        edge, f = int(s), s - int(s)
        h = self.side_mm / 2.0
        corners = [(-h, -h), (h, -h), (h, h), (-h, h), (-h, -h)]
        (x0, y0), (x1, y1) = corners[edge], corners[edge + 1]
        return (self.center_mm[0] + x0 + (x1 - x0) * f, self.center_mm[1] + y0 + (y1 - y0) * f)


TRAJECTORIES = {"fixed": FixedPoint, "circle": Circle, "figure8": FigureEight, "square": Square}


def make_trajectory(name: str, **options) -> Trajectory:
    """``fixed`` (x_mm, y_mm), ``circle``, ``figure8`` or ``square`` (sizes and period_s)."""
    if name not in TRAJECTORIES:
        raise ValueError(f"unknown trajectory {name!r} (known: {', '.join(TRAJECTORIES)})")
    return TRAJECTORIES[name](**options)
