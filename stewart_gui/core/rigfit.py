"""Fit the twin to a rig: test tilts to run, and a fit of a recorded run to a rig profile.

The excitation (:func:`excitation_tilt_deg`, :class:`ExcitedController`): while a controller
holds the ball near the centre, tests are added on one axis at a time, small and slow, then
larger and faster (+A for a beat, −A for two, +A for one; 1° to 12°), so the record shows the
delay (every test), the servos' rate limit (a slew of Δ lags by about Δ/(2·rate), so a test
leaves the ball a net offset that grows with A²/rate, which a delay does not), their play (half
of it lost at every reversal: a large share of the small tests, little of the large) and the
rolling gain and level bias (the ball's accelerations). About 17 s.

The fit (:func:`fit_recording`) reads what the loop's :class:`~stewart_gui.core.loop.Recorder`
wrote: per row the frame's timestamp, the ball as measured (set point − error) and the tilt the
loop sent. It replays the sent tilts through the twin's servo model (rate limit, speed lost
lifting, first-order lag, dead band, play) and forward kinematics, and models the ball's
acceleration per axis as K·sin(tilt + bias) plus the rotating plate's k·x·θ̇²; the measured
position is that ball ``delay`` earlier, plus a parallax (and the plate's h·θ̈) term in
sin(tilt) and one in its rate (vision's plate outline following a tilting plate a little late).
The record is cut in windows around each test (:func:`excitation_windows_s`); in each, the
ball's own starting position and speed are removed by least squares, so errors do not pile up.
For each servo speed, speed lost lifting and play the delay is searched and the linear terms
solved; then the rows are weighed for the timestamps' jitter (the misfit's growth with the
ball's speed) and the search is refined. The servo lag is taken from its rating: at 30–60
frames/s a lag looks the same as that much more delay.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

#: (axis, amplitude deg, beat s) of each test, with a rest of REST_S after each: +A for a beat,
#: −A for two, +A for one (the tilt's first and second integrals come back to zero, so with
#: instant servos the ball ends where and as it began; the servos' rate limit leaves it offset).
TESTS = (
    ("pitch", 1.0, 0.3),
    ("roll", 1.0, 0.3),
    ("pitch", 3.0, 0.2),
    ("roll", 3.0, 0.2),
    ("pitch", 6.0, 0.15),
    ("roll", 6.0, 0.15),
    ("pitch", -10.0, 0.12),
    ("roll", -10.0, 0.12),
    ("pitch", 12.0, 0.1),
    ("roll", 12.0, 0.1),
    ("pitch", -12.0, 0.1),
    ("roll", -12.0, 0.1),
)
BEATS = 4  # a test lasts four beats
#: The holding controller's share of the tilt is limited to this, so that with the test tilt the
#: plate stays inside its workspace (a saturated servo would hide its speed).
HOLD_LIMIT_DEG = 6.0
REST_S = 0.7
HOLD_OFF_S = 0.2  # the controller held off this long after each test
#: A test that would carry the ball this far out (where it is seen, plus its speed for this
#: long: the camera's latency and the servos' turn) ends there, and the controller takes the
#: ball back: on a real rig the test tilts must never throw the ball off.
GUARD_MM = 70.0
GUARD_LOOKAHEAD_S = 0.25
LEAD_S = 0.5  # the controller alone first


def excitation_duration_s() -> float:
    return LEAD_S + sum(BEATS * t + REST_S for _, _, t in TESTS)


def excitation_windows_s() -> list[tuple[float, float]]:
    """The fit's windows, from the excitation's start: each test with 0.4 s before it and
    0.5 s after, so that the ball's state before and after it (the rate limit leaves a net
    change; a delay does not) is in the same window."""
    out = []
    t = LEAD_S
    for _, _, beat in TESTS:
        out.append((t - 0.4, t + BEATS * beat + 0.5))
        t += BEATS * beat + REST_S
    return out


def excitation_tilt_deg(t_s: float) -> tuple[float, float]:
    """The test tilt (roll, pitch) added at ``t_s`` after the excitation started."""
    axis, tilt = _test_at(t_s)
    return (tilt, 0.0) if axis == "roll" else (0.0, tilt)


def _test_at(t_s: float) -> tuple[str | None, float]:
    """(the axis whose holding controller is held off, or None; the test tilt on it) at
    ``t_s``: the axis is held off from its test's start until HOLD_OFF_S after its end."""
    t = t_s - LEAD_S
    for axis, amp, beat in TESTS:
        if t < 0:  # the lead, or a rest
            return None, 0.0
        if t < BEATS * beat:
            return axis, -amp if beat <= t < 3 * beat else amp
        t -= BEATS * beat
        if t < HOLD_OFF_S:
            return axis, 0.0
        t -= REST_S
    return None, 0.0


class ExcitedController:
    """A controller with the test tilts added (from its first update), for recording a run
    that :func:`fit_recording` can fit.

    During a test the controller's output on the test's axis is replaced by its recent mean
    (what holds the ball against the plate's level error; it goes on seeing the ball, so its
    state stays current): it would answer the ball's swing late, by the camera's latency, and
    swing it further (to the rim, with a webcam's 80 ms). A test brings the ball back by
    itself; the controller takes that axis again HOLD_OFF_S after the test, once the camera
    has shown its end, or at once if the ball heads past GUARD_MM. The other axis it holds
    throughout."""

    MEAN_S = 1.0  # the time constant of the output's recent mean

    def __init__(self, inner) -> None:
        self.inner = inner
        self.output_limit_deg = HOLD_LIMIT_DEG + max(abs(a) for _, a, _ in TESTS)
        self.name = f"{getattr(inner, 'name', 'controller')} + test tilts"
        self.reset()

    def set_rig(self, facts) -> None:
        """Pass the rig's facts on to a compensating controller (:func:`~control.tell_rig`)."""
        from stewart_gui.core.control import tell_rig

        tell_rig(self.inner, facts)

    def reset(self) -> None:
        self.inner.reset()
        self._t0: float | None = None
        self._mean = {"roll": 0.0, "pitch": 0.0}
        self._stopped: str | None = None  # the axis whose test the guard ended

    def update(self, state, setpoint_mm, dt_s):
        from stewart_gui.core.control import TiltCommand

        if self._t0 is None:
            self._t0 = state.t_s
        cmd = self.inner.update(state, setpoint_mm, dt_s)
        held_off, tilt = _test_at(state.t_s - self._t0)
        # Between tests the controller has all the tilt there is; during one, what leaves room
        # for the test's tilt inside the workspace.
        limit = self.output_limit_deg if held_off is None else HOLD_LIMIT_DEG
        reach_mm = max(
            abs(state.x_mm) + abs(state.vx_mm_s) * GUARD_LOOKAHEAD_S,
            abs(state.y_mm) + abs(state.vy_mm_s) * GUARD_LOOKAHEAD_S,
        )
        if held_off is not None and reach_mm > GUARD_MM:
            self._stopped = held_off
        if held_off is None:
            self._stopped = None  # a rest: the next test may run
        elif held_off == self._stopped:
            held_off, tilt, limit = None, 0.0, self.output_limit_deg
        out = {}
        for axis, value in (("roll", cmd.roll_deg), ("pitch", cmd.pitch_deg)):
            if axis == held_off:
                out[axis] = self._mean[axis] + tilt
                continue
            out[axis] = max(-limit, min(limit, value))
            self._mean[axis] += (out[axis] - self._mean[axis]) * min(1.0, dt_s / self.MEAN_S)
        return TiltCommand(out["roll"], out["pitch"])


#: Columns a recording may have (older ones have none): the frame's number, the camera driver's
#: stamp of it, and on the loop's clock the tick's start and when its pulses went out.
STAMP_COLUMNS = ("frame_index", "frame_capture_s", "tick_s", "sent_s")


@dataclass
class Recording:
    """A recorded run, as the fit needs it (seconds, mm, degrees); the stamps None where the
    recording has none (see :data:`STAMP_COLUMNS`)."""

    t_s: np.ndarray
    x_mm: np.ndarray
    y_mm: np.ndarray
    roll_deg: np.ndarray
    pitch_deg: np.ndarray
    frame_index: np.ndarray | None = None
    capture_s: np.ndarray | None = None
    tick_s: np.ndarray | None = None
    sent_s: np.ndarray | None = None


def read_recording(path: str | Path) -> Recording:
    """The columns of a Recorder CSV; ValueError naming what is missing or wrong."""
    path = Path(path)
    need = ("t_s", "setpoint_x_mm", "setpoint_y_mm", "error_x_mm", "error_y_mm")
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                raise ValueError(f"{path.name}: empty file")
            missing = [c for c in (*need, "roll_deg", "pitch_deg") if c not in header]
            if missing:
                raise ValueError(
                    f"{path.name}: not a recording of the loop (no column {', '.join(missing)})"
                )
            stamps = [c for c in STAMP_COLUMNS if c in header]
            names = (*need, "roll_deg", "pitch_deg", *stamps)
            cols = {c: header.index(c) for c in names}
            rows = []
            for n, row in enumerate(reader, start=2):
                try:
                    rows.append([float(row[i]) for i in cols.values()])
                except (ValueError, IndexError):
                    raise ValueError(f"{path.name}: line {n} is not a row of numbers") from None
    except OSError as exc:
        raise ValueError(f"cannot read {path}: {exc.strerror or exc}") from None
    data = np.array(rows, float).reshape(-1, len(cols))
    c = list(cols)
    core = data[:, : len(need) + 2]
    if len(data) < 60 or not np.all(np.isfinite(core)):
        raise ValueError(f"{path.name}: needs at least 60 finite rows to fit, has {len(data)}")
    t = data[:, c.index("t_s")]
    if np.any(np.diff(t) <= 0):
        order = np.argsort(t, kind="stable")
        data, t = data[order], t[order]
        keep = np.concatenate([[True], np.diff(t) > 0])
        data, t = data[keep], t[keep]
    found: dict[str, np.ndarray | None] = {}
    for name in STAMP_COLUMNS:
        column = data[:, c.index(name)] if name in cols else None
        found[name] = column if column is not None and np.all(np.isfinite(column)) else None
    return Recording(
        t,
        data[:, c.index("setpoint_x_mm")] - data[:, c.index("error_x_mm")],
        data[:, c.index("setpoint_y_mm")] - data[:, c.index("error_y_mm")],
        data[:, c.index("roll_deg")],
        data[:, c.index("pitch_deg")],
        found["frame_index"],
        found["frame_capture_s"],
        found["tick_s"],
        found["sent_s"],
    )


def frame_times(rec: Recording) -> tuple[np.ndarray, np.ndarray | None]:
    """(each row's frame time, each row's command time or None), on the rows' clock.

    The frame time is the capture's, moved by a constant onto the rows' stamps (the fit's
    delay then measures glass to software): from the camera driver's stamps where the
    recording has them, else from the frames' numbers on a steady grid (the grid's period and
    phase by least squares), else the rows' own stamps (stamped on arrival, they jitter).
    The command times are when the pulses went out (``sent_s``, on the loop's clock), moved
    onto the rows' clock by the earliest a frame was read after its stamp (a frame stamped on
    arrival is read at the next tick: the earliest of some hundreds comes within a fraction
    of a millisecond); None for a recording without them.
    """
    t = rec.t_s
    base = None
    if rec.capture_s is not None:
        base = rec.capture_s
    elif rec.frame_index is not None:
        k = rec.frame_index - rec.frame_index[0]
        period, _ = np.polyfit(k, t, 1)
        base = k * period
    t_frame = t if base is None else base + float(np.median(t - base))
    t_cmd = None
    if rec.tick_s is not None and rec.sent_s is not None:
        t_cmd = rec.sent_s - float(np.min(rec.tick_s - t))
    return t_frame, t_cmd


@dataclass
class FitResult:
    """What the fit found (the servos' play and the speed they lose lifting found, or as told;
    their lag assumed)."""

    fps: float
    latency_ms: float
    servo_speed_s_per_60deg: float
    servo_lag_ms: float
    rolling_gain_mm_s2: float
    level_roll_deg: float
    level_pitch_deg: float
    noise_mm: float
    residual_mm: float
    servo_backlash_deg: float = 0.0
    load_slowdown: float = 0.0

    def to_dict(self) -> dict:
        from dataclasses import asdict

        return asdict(self)


_STEP_S = 0.002
_FK_ITERATIONS = 6
RIM_MARGIN_MM = 100.0  # windows with the ball further out than this are left out


class _ServoReplay:
    """The plate's tilt on a fine grid as six servos of a given speed make it from the sent
    tilts: the twin's own :class:`~stewart_gui.core.sim.servos.ServoBank` fed the inverse
    kinematics of each row, the tilt from the servo angles through the inverse Jacobian at
    home (what :class:`~stewart_gui.core.sim.rig.SimRig` converges to)."""

    def __init__(self, rec: Recording, t_cmd, geometry, servo: dict) -> None:
        from stewart_gui.core.geometry import PlatformGeometry, Pose
        from stewart_gui.core.kinematics import servo_jacobian
        from stewart_gui.core.loop import PoseSolver

        self.geometry = geometry or PlatformGeometry.default()
        solver = PoseSolver(self.geometry)
        self.home = np.asarray(solver.angles_deg(0.0, 0.0), float)
        self.targets = np.array(
            [solver.angles_deg(r, p) for r, p in zip(rec.roll_deg, rec.pitch_deg)], float
        )
        ok = np.all(np.isfinite(self.targets), axis=1)
        self.targets[~ok] = self.home
        self.jinv = np.linalg.inv(servo_jacobian(self.geometry, Pose()))
        self.lag_s = servo["servo_lag_ms"] / 1000.0
        self.dead_band_deg = servo["dead_band_deg"]
        self.backlash_deg = servo["backlash_deg"]
        self.load_slowdown = servo["load_slowdown"]
        self.t = rec.t_s - rec.t_s[0]
        self.t_cmd = (rec.t_s if t_cmd is None else t_cmd) - rec.t_s[0]
        self.grid = np.arange(-0.3, self.t[-1] + _STEP_S, _STEP_S)
        self.row_of_step = np.searchsorted(self.t_cmd, self.grid, side="right") - 1

    def tilts_deg(self, speed: float) -> np.ndarray:
        """(roll, pitch) per grid step for servos of ``speed`` s/60°."""
        from stewart_gui.core.sim.servos import ServoBank, ServoSpec

        g = self.geometry
        spec = ServoSpec(
            speed, self.lag_s, self.dead_band_deg, 0.0, self.backlash_deg, self.load_slowdown
        )
        bank = ServoBank(spec, g.servo_min_deg, g.servo_max_deg, self.home)
        out = np.empty((len(self.grid), 6))
        last = -2
        for i, row in enumerate(self.row_of_step.tolist()):
            if row != last and row >= 0:
                bank.command(self.targets[row])
                last = row
            out[i] = bank.step(_STEP_S)
        return self._tilts(out)

    def _tilts(self, angles: np.ndarray) -> np.ndarray:
        """(roll, pitch) of the plate the servo angles (N×6) hold: forward kinematics by
        chord iterations from the linear guess (the home Jacobian alone is 10 % off at 13°)."""
        from stewart_gui.core.kinematics import inverse_kinematics_many

        pose = (angles - self.home) @ self.jinv.T
        for _ in range(_FK_ITERATIONS):
            residual = angles - inverse_kinematics_many(self.geometry, pose)
            ok = np.all(np.isfinite(residual), axis=1)
            pose[ok] += residual[ok] @ self.jinv.T
        return pose[:, 3:5]


class _Fitter:
    """The misfit of (delay, servo speed); gain, bias, parallax and each window's start and
    speed enter linearly and are solved by least squares for each pair."""

    def __init__(self, rec: Recording, servos: _ServoReplay) -> None:
        self.rec = rec
        self.servos = servos
        self.t = servos.t
        self.grid = servos.grid
        spans = [(a, b) for a, b in excitation_windows_s() if b <= self.t[-1]]
        if len(spans) < 4:  # not (all) the test tilts: plain 1 s windows
            spans = [(a, a + 1.0) for a in np.arange(0.2, self.t[-1] - 0.5, 1.0)]
        windows = [np.flatnonzero((self.t >= a) & (self.t < b)) for a, b in spans]
        # A window where the ball came near the rim may hold a bounce: not the rolling law.
        near = np.maximum(np.abs(rec.x_mm), np.abs(rec.y_mm)) > RIM_MARGIN_MM
        self.windows = [w for w in windows if len(w) >= 10 and not near[w].any()]
        self.rows = np.concatenate(self.windows) if self.windows else np.zeros(0, int)
        # Per window a start and a speed: the same columns for every model.
        n = len(self.rows)
        trend = np.zeros((n, 2 * len(self.windows)))
        start = 0
        for k, w in enumerate(self.windows):
            trend[start : start + len(w), 2 * k] = 1.0
            trend[start : start + len(w), 2 * k + 1] = self.t[w] - self.t[w[0]]
            start += len(w)
        self.trend = trend
        self._curves: dict[tuple[float, float, float], list] = {}
        one = np.ones(len(self.rows))
        self._weigh([one, one])

    def _weigh(self, weights: list[np.ndarray]) -> None:
        """Per axis the rows' weights and an orthonormal basis of the weighted windows' starts
        and speeds: :meth:`solve` takes them out of every column first (the same least
        squares as with them as columns, far smaller)."""
        self.weights = weights
        self._trend_q = [np.linalg.qr(self.trend * w[:, None])[0] for w in weights]

    def ball_speeds(self) -> list[np.ndarray]:
        """The ball's speed at each fitted row per axis (mm/s, from the smoothed record)."""
        out = []
        for meas in (self.rec.x_mm, self.rec.y_mm):
            smooth = np.convolve(meas, np.ones(5) / 5.0, mode="same")
            out.append(np.gradient(smooth, self.rec.t_s)[self.rows])
        return out

    def weigh_timing(self, jitter_s: float, noise_mm: float) -> None:
        """Weights for timestamps ``jitter_s`` off (standard deviation): a row's position is
        then off by its speed times that, on top of ``noise_mm``."""
        self._weigh([1.0 / np.sqrt(noise_mm**2 + (v * jitter_s) ** 2) for v in self.ball_speeds()])

    def _axis_curves(self, speed: float):
        """Per axis (x from pitch, y from roll): double integrals of sin(tilt) and cos(tilt)
        and sin(tilt) itself, on the grid, for servos of ``speed`` s/60°."""
        key = (speed, self.servos.load_slowdown, self.servos.backlash_deg)
        if key not in self._curves:
            out = []
            tilts = self.servos.tilts_deg(speed)
            for theta, sign in ((tilts[:, 1], 1.0), (tilts[:, 0], -1.0)):
                rad = np.radians(theta)
                sin, cos = np.sin(rad), np.cos(rad)
                twice = lambda f: np.cumsum(np.cumsum(f)) * _STEP_S * _STEP_S
                # gain and bias; parallax (and the plate's h·θ̈ term, which integrates to it);
                # vision's plate outline following the tilt a little late
                cols = [sign * twice(sin), sign * twice(cos), sign * sin]
                cols.append(sign * np.gradient(sin, _STEP_S))
                out.append((tuple(cols), np.gradient(rad, _STEP_S) ** 2))
            self._curves = {key: out}  # keep one: the search moves on
        return self._curves[key]

    def solve(self, delay: float, speed: float):
        """(mean square misfit, [(gain, bias_rad, parallax) for x, y], residuals)."""
        at = self.t[self.rows] - delay
        total = 0.0
        found = []
        resid = []
        for k, (meas, (curves, rate2)) in enumerate(
            zip((self.rec.x_mm, self.rec.y_mm), self._axis_curves(speed))
        ):
            cols = [np.interp(at, self.grid, c) for c in curves]
            # k·x·θ̇², the rotating plate's centrifugal term, on the ball where it was
            pos = np.interp(self.grid, self.t - delay, meas)
            twice = np.cumsum(np.cumsum(pos * rate2)) * _STEP_S**2
            cols.append(np.interp(at, self.grid, twice))
            w, q = self.weights[k], self._trend_q[k]
            both = np.column_stack([*cols, meas[self.rows]]) * w[:, None]
            both -= q @ (q.T @ both)  # each window's start and speed taken out
            coef, *_ = np.linalg.lstsq(both[:, :-1], both[:, -1], rcond=None)
            r_w = both[:, -1] - both[:, :-1] @ coef
            total += float(np.mean(r_w**2))
            r = r_w / w

            gain = float(coef[0])
            found.append((gain, float(coef[1] / gain) if gain else 0.0, float(coef[2])))
            resid.append(r)
        return total / 2.0, found, np.concatenate(resid)


class _Best(NamedTuple):
    cost: float
    delay_s: float
    speed: float  # s/60°
    loss: float  # of the speed lost lifting
    play_deg: float  # the servos' backlash


class _Search:
    """The best (cost, delay, servo speed, speed lost lifting, play) so far; the delay is
    searched for each of the others."""

    def __init__(self, fitter: _Fitter) -> None:
        self.fitter = fitter
        servos = fitter.servos
        self.best = _Best(math.inf, 0.0, 0.17, servos.load_slowdown, servos.backlash_deg)

    def reset(self) -> None:
        """Forget the costs (the weights changed), keep the best speed as a start."""
        self.best = self.best._replace(cost=math.inf)
        self.speeds([self.best.speed])

    def speeds(self, speeds, loss: float | None = None, play: float | None = None) -> None:
        """Try these speeds (s/60°), with ``loss`` of it lost lifting and ``play`` degrees of
        backlash (None: the best's)."""
        fitter, servos = self.fitter, self.fitter.servos
        servos.load_slowdown = self.best.loss if loss is None else loss
        servos.backlash_deg = self.best.play_deg if play is None else play
        # once a delay is found, the next speeds' are near it (a tenth of the speed moves it
        # by a few ms)
        delays = _DELAYS_S
        if math.isfinite(self.best.cost):
            delays = delays[np.abs(delays - self.best.delay_s) <= 0.03]
        for speed in (float(s) for s in speeds):
            coarse = min((fitter.solve(float(d), speed)[0], float(d)) for d in delays)
            fine = np.arange(max(0.0, coarse[1] - 0.005), coarse[1] + 0.0051, 0.001)
            cost, delay = min((fitter.solve(float(d), speed)[0], float(d)) for d in fine)
            if cost < self.best.cost:
                self.best = _Best(cost, delay, speed, servos.load_slowdown, servos.backlash_deg)
        servos.load_slowdown, servos.backlash_deg = self.best.loss, self.best.play_deg

    def losses(self, losses, spread: float) -> None:
        """Try these losses, each with speeds within ``spread`` of the one that lifts as fast
        as the best does (the lifting servos set the tilt's rate: the record shows their
        speed far better than the rated one)."""
        for loss in losses:
            if 0.0 <= loss <= _LOSSES[-1]:
                lifting = self.best.speed * (1.0 - loss) / (1.0 - self.best.loss)
                self.speeds(lifting * np.geomspace(1 / spread, spread, 3), loss)

    def plays(self, plays, spread: float) -> None:
        """Try these plays (degrees), each with speeds within ``spread`` of the best's (the
        play takes a little from every reversal, as a slower servo does)."""
        for play in plays:
            if 0.0 <= play <= _PLAYS[-1]:
                self.speeds(self.best.speed * np.geomspace(1 / spread, spread, 3), play=play)

    def timing_noise(self) -> tuple[float, float]:
        """(timestamp jitter s, position noise mm) from how the misfit grows with speed."""
        fitter = self.fitter
        _, _, resid = fitter.solve(self.best.delay_s, self.best.speed)
        n = len(fitter.rows)
        a = np.column_stack([np.ones(2 * n), np.concatenate(fitter.ball_speeds()) ** 2])
        (var0, var_t), *_ = np.linalg.lstsq(a, resid**2, rcond=None)
        return math.sqrt(max(var_t, 0.0)), math.sqrt(max(var0, 0.01))


_DELAYS_S = np.arange(0.0, 0.3, 0.005)
_LOSSES = (0.1, 0.2, 0.3, 0.4, 0.5)  # of the speed lost lifting, tried
#: the servos' play, tried (degrees of servo horn): a worn hobby servo has about 0.5°
_PLAYS = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0)


def fit_recording(
    rec: Recording,
    *,
    servo_lag_ms: float = 20.0,
    dead_band_deg: float = 0.2,
    backlash_deg: float | None = None,
    load_slowdown: float | None = None,
    rolling_factor: float = 3.0 / 5.0,
    geometry=None,
) -> FitResult:
    """Fit delay, servo speed, the speed lost lifting and the servos' play (each unless
    given), rolling gain, level bias and noise to a recorded run; the servos' lag and dead
    band are assumed.

    The speed lost lifting shows apart from the speed: the servos lifting one side of the
    plate then lag those lowering the other, the plate heaves and turns about another line,
    and the misfit of the realistic twin halves at its true loss. The play shows apart from
    the delay: after each reversal the horn stops half the play short of where the motor
    goes, the same tilt on every test, so it takes a large share of the small tests' swing
    (1°, 3°) and little of the large ones', where a delay takes the same time from each."""
    t_frame, t_cmd = frame_times(rec)
    rec = dataclasses.replace(rec, t_s=t_frame)
    servo = {
        "servo_lag_ms": servo_lag_ms,
        "dead_band_deg": dead_band_deg,
        "backlash_deg": backlash_deg or 0.0,
        "load_slowdown": load_slowdown or 0.0,
    }
    replay = _ServoReplay(rec, t_cmd, geometry, servo)
    fitter = _Fitter(rec, replay)
    if not fitter.windows:
        raise ValueError("the recording is too short to fit (needs a few seconds)")
    dt = np.diff(rec.t_s)
    period = float(np.median(dt))
    for _ in range(5):  # frames the loop skipped count as whole periods
        period = float(dt.sum() / np.maximum(1.0, np.round(dt / period)).sum())
    search = _Search(fitter)
    search.speeds(np.geomspace(0.06, 0.6, 13))
    search.speeds(search.best.speed * np.geomspace(0.85, 1.18, 9))
    if load_slowdown is None:
        # A loss L slows the lifting half of the servos to (1 - L): the speed a fit without it
        # found is about the mean of the two, so each loss starts from its share of that.
        found = search.best.speed
        for loss in _LOSSES:
            rated = found / (0.5 * (1.0 + 1.0 / (1.0 - loss)))
            search.speeds(rated * np.geomspace(0.93, 1.07, 3), loss)
    if backlash_deg is None:
        search.plays(_PLAYS, 1.07)
    # How far the timestamps are off (a webcam stamped on arrival jitters): the misfit grows
    # with the ball's speed times that. Weigh the rows for it and search again.
    fitter.weigh_timing(*search.timing_noise())
    search.reset()
    search.speeds(search.best.speed * np.geomspace(0.7, 1.4, 9))
    # The loss and the play each change what the other's best is: in turns, each near the
    # best of the other, in halving steps.
    for n in range(3):
        if load_slowdown is None:
            loss = search.best.loss
            search.losses((loss - 0.05 / 2**n, loss + 0.05 / 2**n), 1.02)
        if backlash_deg is None:
            play = search.best.play_deg
            search.plays((play - 0.25 / 2**n, play + 0.25 / 2**n), 1.02)
    search.speeds(search.best.speed * np.geomspace(0.97, 1.03, 7))
    _, delay, speed, loss, play = search.best
    _, ((gain_x, bias_pitch, _), (gain_y, bias_roll, _)), resid = fitter.solve(delay, speed)
    gain = 0.5 * (gain_x + gain_y)
    rms = float(np.sqrt(np.mean(resid * resid)))
    # Successive differences of the misfit see the frame-to-frame noise, not slow model error.
    noise = float(np.std(np.diff(resid)) / math.sqrt(2.0))
    # Without the send times a row's command was taken to go out at its frame's stamp: it goes
    # out on the loop's next tick after its frame arrives, on average half a period later.
    # The rest of the delay is the camera's.
    latency = max(0.0, delay - (0.5 * period if t_cmd is None else 0.0))
    return FitResult(
        fps=1.0 / period,
        latency_ms=latency * 1000.0,
        servo_speed_s_per_60deg=speed,
        servo_lag_ms=servo_lag_ms,
        rolling_gain_mm_s2=gain,
        level_roll_deg=math.degrees(bias_roll),
        level_pitch_deg=math.degrees(bias_pitch),
        noise_mm=noise,
        residual_mm=rms,
        servo_backlash_deg=play,
        load_slowdown=loss,
    )


def profile_from_fit(fit: FitResult, *, name: str = "fitted", base=None):
    """A rig profile with what the fit found (the rest from ``base``, default the default
    twin's): frame rate, latency stamped on arrival, servo speed, lag, play and the speed lost
    lifting, level bias, noise."""
    from stewart_gui.core.sim.profiles import RigProfile

    base = base or RigProfile()
    mm_per_px = 800.0 / (0.8 * 480 * 800.0 / 300.0)  # the virtual camera's: see CameraConfig
    return base.replace(
        name=name,
        label=f"Fitted ({name})",
        description=(
            "Written by `stewart-gui fit`: "
            f"{fit.fps:.1f} fps, latency {fit.latency_ms:.0f} ms, servos "
            f"{fit.servo_speed_s_per_60deg:.3f} s/60° ({fit.load_slowdown:.0%} lost lifting, "
            f"play {fit.servo_backlash_deg:.2f}°; lag {fit.servo_lag_ms:g} ms assumed), "
            f"rolling gain {fit.rolling_gain_mm_s2:.0f} mm/s², level bias roll "
            f"{fit.level_roll_deg:+.2f}° pitch {fit.level_pitch_deg:+.2f}°, noise "
            f"{fit.noise_mm:.2f} mm."
        ),
        fps=min(1000.0, max(1.0, round(fit.fps, 2))),
        latency_ms=round(min(1000.0, fit.latency_ms), 1),
        timestamp="arrival",
        servo_speed_s_per_60deg=round(min(5.0, max(0.01, fit.servo_speed_s_per_60deg)), 4),
        servo_lag_ms=fit.servo_lag_ms,
        backlash_deg=round(min(5.0, fit.servo_backlash_deg), 3),
        load_slowdown=fit.load_slowdown,
        level_roll_deg=round(max(-5.0, min(5.0, fit.level_roll_deg)), 3),
        level_pitch_deg=round(max(-5.0, min(5.0, fit.level_pitch_deg)), 3),
        centroid_noise_px=round(min(20.0, fit.noise_mm / mm_per_px), 3),
    )


def record_excitation(profile, csv_path, *, seed: int = 0, controller: str = "tuned-pd"):
    """Run the test tilts on the twin of ``profile`` and record them to ``csv_path`` (what the
    app records on hardware). Returns the run's :class:`~stewart_gui.core.experiment.RunResult`."""
    from stewart_gui.core import experiment as ex
    from stewart_gui.core.control import make_controller
    from stewart_gui.core.loop import Recorder

    config = ex.ExperimentConfig(duration_s=excitation_duration_s(), seed=seed, rig=profile)
    recorder = Recorder(csv_path)
    try:
        return ex.run_experiment(
            lambda: ExcitedController(make_controller(controller)),
            (0.0, 0.0),
            config,
            recorder=recorder,
        )
    finally:
        recorder.close()
