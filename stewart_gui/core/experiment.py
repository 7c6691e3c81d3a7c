"""Scripted runs on the simulator and their metrics (the seed's protocol, reproduced).

The metrics are plain functions of a trace (time, ball position, set point), so they work as well
on a recorded hardware run (a CSV from :class:`~stewart_gui.core.loop.Recorder`) as on a
simulated one.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from numbers import Integral
from typing import Any

import numpy as np


@dataclass
class RunMetrics:
    """How a run went.

    settling_time_s: time after which the ball entered and stayed within ``band_mm`` of the set
    point (for at least ``dwell_s`` up to the end of the run); None if it never settled.
    band_peak_mm, band_rms_mm: the steady oscillation, over the second half of the time after
    settling (or the last quarter of the run if it never settled): largest distance from the set
    point, and RMS distance.
    overshoot_pct: how far the ball went past the set point along its approach, as a percentage
    of the starting distance. time_to_centre_s: first time it reached the set point along the
    approach line. tracking_rms_mm: RMS distance from a moving set point after ``skip_s``.
    ball_lost_at_s: when the ball was lost (fell off, no longer seen), or None.
    """

    band_mm: float
    settling_time_s: float | None
    band_peak_mm: float
    band_rms_mm: float
    overshoot_pct: float
    time_to_centre_s: float | None
    tracking_rms_mm: float | None
    ball_lost_at_s: float | None

    @property
    def settled(self) -> bool:
        return self.settling_time_s is not None

    @property
    def ball_lost(self) -> bool:
        return self.ball_lost_at_s is not None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["settled"] = self.settled
        d["ball_lost"] = self.ball_lost
        return d


def compute_metrics(
    t_s,
    x_mm,
    y_mm,
    setpoint_x_mm,
    setpoint_y_mm,
    *,
    band_mm: float = 10.0,
    dwell_s: float = 1.0,
    tracking: bool = False,
    skip_s: float = 2.0,
    ball_lost_at_s: float | None = None,
) -> RunMetrics:
    """Metrics of one run from its trace.

    Parameters
    ----------
    t_s, x_mm, y_mm : array_like
        Time and ball position per tick (up to the ball's loss, if it was lost).
    setpoint_x_mm, setpoint_y_mm : array_like or float
        The set point per tick (or fixed).
    band_mm : float
        Settling band around the set point.
    dwell_s : float
        The ball must stay in the band at least this long before the run ends to count as settled.
    tracking : bool
        Compute the tracking RMS error (a moving set point).
    skip_s : float
        Tracking error ignores the first ``skip_s`` (the ball catching the trajectory).
    ball_lost_at_s : float or None
        Passed through to the result.
    """
    t = np.asarray(t_s, float)
    if t.size < 2:
        raise ValueError("a run needs at least two samples to measure")
    x = np.asarray(x_mm, float)
    y = np.asarray(y_mm, float)
    sx = np.broadcast_to(np.asarray(setpoint_x_mm, float), t.shape)
    sy = np.broadcast_to(np.asarray(setpoint_y_mm, float), t.shape)
    ex, ey = x - sx, y - sy
    dist = np.hypot(ex, ey)
    t0 = t[0]

    settling = None
    outside = np.flatnonzero(dist > band_mm)
    if ball_lost_at_s is None and (outside.size == 0 or outside[-1] < t.size - 1):
        entered = t[outside[-1] + 1] if outside.size else t0
        if t[-1] - entered >= dwell_s or entered == t0:
            settling = float(entered - t0)
    if settling is not None:
        # The steady band: the second half of the time after settling (the tail of the
        # approach, just inside the band, is not the steady oscillation).
        steady = dist[t - t0 >= settling + 0.5 * (t[-1] - t0 - settling)]
    else:
        steady = dist[t - t0 >= 0.75 * (t[-1] - t0)]
    band_peak = float(steady.max())
    band_rms = float(math.sqrt(np.mean(steady * steady)))

    # Approach direction: from the start toward the (initial) set point.
    d0 = math.hypot(ex[0], ey[0])
    overshoot = 0.0
    to_centre = None
    if d0 > 1e-9:
        ux, uy = -ex[0] / d0, -ey[0] / d0
        along = ex * ux + ey * uy  # > 0: past the set point
        overshoot = float(max(0.0, along.max()) / d0 * 100.0)
        reached = np.flatnonzero(along >= 0.0)
        if reached.size:
            to_centre = float(t[reached[0]] - t0)

    tracking_rms = None
    if tracking:
        sel = dist[t - t0 >= skip_s]
        if sel.size:
            tracking_rms = float(math.sqrt(np.mean(sel * sel)))
    return RunMetrics(
        band_mm, settling, band_peak, band_rms, overshoot, to_centre, tracking_rms, ball_lost_at_s
    )


# -- scripted runs --------------------------------------------------------------------------------

CORNER_MARGIN_MM = 10.0


def corner_starts(plate_size_mm: float = 300.0, ball_radius_mm: float = 20.0):
    """The seed's four starting corners, a ball's radius and a margin in from the rim."""
    c = plate_size_mm / 2.0 - ball_radius_mm - CORNER_MARGIN_MM
    return [(c, c), (-c, c), (-c, -c), (c, -c)]


@dataclass
class Push:
    """A disturbance: at ``t_s`` the ball's velocity changes by (dvx, dvy) mm/s."""

    t_s: float
    dvx_mm_s: float
    dvy_mm_s: float


@dataclass
class ExperimentConfig:
    """One simulated experiment's conditions (the issue's defaults: virtual camera at 60 fps,
    one frame of latency, 0.17 s/60° servos, a ping-pong ball on a 300 mm plate with a rim)."""

    duration_s: float = 30.0
    seed: int = 0
    camera: str = "virtual"
    fps: float = 60.0
    latency_frames: int = 1
    servo_speed_s_per_60deg: float = 0.17
    ball: str = "ping-pong"
    rim: bool = True
    noise_sigma: float = 3.0
    band_mm: float = 10.0
    control_period_s: float = 0.01
    estimator: str = "lowpass"
    # a RigProfile, a profile's name or file, or its fields as a dict (plain data for another
    # process): when given, its camera, servos and plate replace the fields above
    rig: Any = None

    def profile(self):
        """The :class:`~stewart_gui.core.sim.profiles.RigProfile` of this run: ``rig``, or the
        default twin with this config's camera, frame rate, latency, servo speed and noise."""
        from stewart_gui.core.sim.profiles import RigProfile, load_rig_profile

        if isinstance(self.rig, str):
            return load_rig_profile(self.rig)
        if isinstance(self.rig, dict):
            profile = RigProfile(**self.rig)
            profile.check()
            return profile
        if self.rig is not None:
            return self.rig
        return RigProfile(
            name="custom",
            label="From the experiment's options",
            fps=self.fps,
            latency_frames=self.latency_frames,
            servo_speed_s_per_60deg=self.servo_speed_s_per_60deg,
            noise_sigma=self.noise_sigma,
            sensor="true" if self.camera == "ideal" else "camera",
        )

    def __post_init__(self) -> None:
        if self.camera not in ("ideal", "virtual"):
            raise ValueError(f"camera must be 'ideal' or 'virtual', not {self.camera!r}")
        # Refused here, before the simulator divides by them or counts frames with them.
        for what, value in (
            ("duration", self.duration_s),
            ("fps", self.fps),
            ("servo speed", self.servo_speed_s_per_60deg),
            ("settling band", self.band_mm),
            ("control period", self.control_period_s),
        ):
            _require_positive(value, what)
        if (
            isinstance(self.latency_frames, bool)
            or not isinstance(self.latency_frames, Integral)
            or self.latency_frames < 0
        ):
            raise ValueError(
                f"latency must be a whole number of frames >= 0, not {self.latency_frames!r}"
            )
        if not (math.isfinite(self.noise_sigma) and self.noise_sigma >= 0):
            raise ValueError(f"camera noise must be >= 0, not {self.noise_sigma}")


def _require_positive(value: float, what: str) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{what} must be a positive number, not {value}")


def check_push(push: Push, config: ExperimentConfig) -> Push:
    """``push`` if it comes during a run of ``config`` and is finite; ValueError otherwise."""
    if not all(math.isfinite(v) for v in (push.t_s, push.dvx_mm_s, push.dvy_mm_s)):
        raise ValueError(f"the push must be finite numbers, not {push}")
    if not 0.0 <= push.t_s < config.duration_s:
        raise ValueError(
            f"the push at {push.t_s:g} s must come during the run (0 to {config.duration_s:g} s)"
        )
    return push


def start_limit_mm(config: ExperimentConfig | None = None) -> float:
    """How far from the centre, along x or y, the ball's centre can be on the plate (mm): with
    the rim, the ball must fit inside it; without, its centre must be over the plate."""
    from stewart_gui.core.sim.plant import PlantConfig, ball_spec

    config = config or ExperimentConfig()
    half = PlantConfig().plate_size_mm / 2.0
    return half - ball_spec(config.ball).radius_mm if config.rim else half


def check_start(start_mm, config: ExperimentConfig | None = None) -> tuple[float, float]:
    """``start_mm`` as (x, y) if the ball fits there on the plate; ValueError otherwise."""
    x, y = (float(v) for v in start_mm)
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"start must be finite, not ({x}, {y})")
    limit = start_limit_mm(config)
    if max(abs(x), abs(y)) > limit:
        raise ValueError(
            f"start ({x:g}, {y:g}) mm is off the plate: the ball's centre must be "
            f"within ±{limit:g} mm of the centre in x and y"
        )
    return x, y


@dataclass
class RunResult:
    """One run: its start, final loop state and reason, the true-ball trace and the metrics;
    ``recorder_error`` says why the recorder was dropped during the run ("" if it was not)."""

    start_mm: tuple[float, float]
    state: str
    reason: str
    trace: dict
    metrics: RunMetrics
    recorder_error: str = ""

    def to_dict(self) -> dict:
        return {
            "start_mm": list(self.start_mm),
            "state": self.state,
            "reason": self.reason,
            **self.metrics.to_dict(),
        }


def build_sim_loop(controller, config: ExperimentConfig, *, estimator=None, clock=None):
    """A :class:`~stewart_gui.core.loop.ControlLoop` closed around a fresh SimRig.

    Returns ``(loop, rig)``, sharing one clock: by default a SimClock, so ``loop.run(duration)``
    runs as fast as the CPU allows; pass a :class:`~stewart_gui.core.loop.WallClock` for a live
    simulation (the GUI: ``loop.start()``). With ``camera="virtual"`` the real vision pipeline
    sees the virtual camera's frames and the loop ticks once per frame.
    """
    from stewart_gui.core.loop import SimClock
    from stewart_gui.core.rig import SimulatedRig, build_loop
    from stewart_gui.core.sim.rig import SimRig

    profile = config.profile()
    sim = SimRig(
        profile.sim_config(seed=config.seed, ball=config.ball, rim=config.rim),
        clock=clock or SimClock(),
    )
    sim.connect()
    virtual = profile.sensor == "camera"
    if virtual:
        sim.open()
    if hasattr(controller, "set_delay"):  # a latency-compensating controller: tell it the rig's
        controller.set_delay(profile.control_delay_s, profile.stamp_lag_s)
    if hasattr(controller, "set_servo_play"):  # and the play of its servos, to undo it
        real = not profile.ideal_servos
        controller.set_servo_play(
            profile.backlash_deg if real else 0.0,
            profile.dead_band_deg if real else 0.0,
            # the rated speed, the lifting half of the moves slower by the load's share
            60.0 / profile.servo_speed_s_per_60deg * (1.0 - 0.5 * profile.load_slowdown)
            if real
            else 0.0,
        )
    loop = build_loop(
        SimulatedRig(sim),
        controller,
        estimator=estimator or _estimator(config.estimator),
        vision_config=_vision_config_for(sim, profile.camera_scale) if virtual else None,
        ideal_sensor=not virtual,
        period_s=None if virtual else config.control_period_s,
        telemetry_s=config.duration_s + 1.0,
    )
    return loop, sim


def _vision_config_for(rig, scale: float = 1.0):
    """The vision settings a user would make: the ball's colour learned by clicking on it in a
    frame of the virtual camera, the plate's size (measured ``scale`` times too large: a
    camera off scale) and the camera's focal length given."""
    from stewart_gui.core.vision import VisionConfig, hsv_range_from_click

    return VisionConfig(
        ball=hsv_range_from_click(*calibration_click(rig)),
        ball_diameter_mm=2 * rig.plant.config.ball.radius_mm,
        plate_width_mm=rig.plant.config.plate_size_mm * scale,
        plate_height_mm=rig.plant.config.plate_size_mm * scale,
        camera_focal_px=rig.camera.focal_px,
    )


def _pipeline_for(rig):
    """A vision pipeline set up as :func:`_vision_config_for` says."""
    from stewart_gui.core.vision import VisionPipeline

    return VisionPipeline(_vision_config_for(rig))


def calibration_click(rig) -> tuple[np.ndarray, int, int]:
    """A frame of the ball at the level plate's centre and the pixel to click on: (frame, x, y)."""
    ball = rig.plant.config.ball
    eye = np.eye(3)
    img = rig.camera.render(eye, (0, 0, 0), (0, 0), ball.radius_mm, ball.colour_bgr).copy()
    (u, v), _ = rig.camera.ball_pixel(eye, (0, 0, 0), (0, 0), ball.radius_mm)
    return img, int(round(u)), int(round(v))


def _estimator(name: str):
    from stewart_gui.core.control import make_estimator

    return make_estimator(name)


#: Set points to track, by the name ``trajectory`` takes.
TRAJECTORY_KINDS = ("circle", "eight", "square")


def trajectory(
    kind: str = "circle",
    size_mm: float = 80.0,
    period_s: float = 8.0,
    config: ExperimentConfig | None = None,
):
    """A set point to track, once round per ``period_s``, reaching ``size_mm`` from the centre
    along x: a circle of that radius, a figure eight twice that wide and as high, or a square of
    side twice that (control.Circle, FigureEight, Square). ValueError if it leaves the plate."""
    from stewart_gui.core.control import make_trajectory

    if kind not in TRAJECTORY_KINDS:
        raise ValueError(f"unknown trajectory {kind!r} (known: {', '.join(TRAJECTORY_KINDS)})")
    _require_positive(size_mm, "trajectory size")
    _require_positive(period_s, "trajectory period")
    limit = start_limit_mm(config)
    if size_mm > limit:
        raise ValueError(
            f"the {kind} of size {size_mm:g} mm leaves the plate (at most {limit:g} mm)"
        )
    if kind == "circle":
        return make_trajectory("circle", radius_mm=size_mm, period_s=period_s)
    if kind == "eight":
        return make_trajectory(
            "figure8", width_mm=2 * size_mm, height_mm=size_mm, period_s=period_s
        )
    return make_trajectory("square", side_mm=2 * size_mm, period_s=period_s)


def circle(radius_mm: float = 80.0, period_s: float = 8.0):
    """The issue's tracking test: an 80 mm circle of period 8 s (a control.Circle)."""
    return trajectory("circle", radius_mm, period_s)


def controller_factory(spec: str):
    """Fresh controllers for ``spec``: "pid", a shipped preset name (e.g. "fuzzy-pd",
    "tuned-pd"), a rule-set .json or a .fis file."""
    from stewart_gui.core.control import make_controller

    make_controller(spec)  # fail now, with its message, on a bad name or file
    return lambda: make_controller(spec)


def run_experiment(
    make_controller,
    start_mm,
    config: ExperimentConfig | None = None,
    *,
    push: Push | None = None,
    trajectory=None,
    estimator=None,
    recorder=None,
) -> RunResult:
    """Place the ball at ``start_mm``, run the controller for ``config.duration_s``, measure.

    Parameters
    ----------
    make_controller : callable
        Returns a fresh controller (each run gets its own).
    start_mm : tuple of float
        Where the ball is placed, at rest.
    config : ExperimentConfig
    push : Push, optional
        A disturbance during the run.
    trajectory : Trajectory or callable, optional
        Set point to track (``.position(t_s)`` or ``t_s -> (x, y)``; default: the centre).
    recorder : Recorder, optional
        Gets every tick (and frame); the caller closes it.
    """
    config = config or ExperimentConfig()
    start_mm = check_start(start_mm, config)
    if push is not None:
        check_push(push, config)
    loop, rig = build_sim_loop(make_controller(), config, estimator=estimator)
    if trajectory is not None:
        loop.set_setpoint(trajectory)
    loop.recorder = recorder
    rig.place_ball(*start_mm)
    n = int(math.ceil(config.duration_s / loop.config.period_s)) + 2
    trace = {k: np.empty(n) for k in ("t_s", "x_mm", "y_mm", "setpoint_x_mm", "setpoint_y_mm")}
    count = 0

    def _record(_index: int) -> None:
        nonlocal count
        if count < n:
            t = rig.time_s
            x, y = rig.ball_mm
            sx, sy = loop.setpoint_at(t)
            for key, v in zip(trace, (t, x, y, sx, sy)):
                trace[key][count] = v
            count += 1

    loop.tick_done.connect(_record)
    if push is not None:
        state = loop.run(push.t_s)
        if state.value == "idle":
            rig.push(push.dvx_mm_s, push.dvy_mm_s)
            state = loop.run(config.duration_s - push.t_s, resume=True)
    else:
        state = loop.run(config.duration_s)
    trace = {k: v[:count] for k, v in trace.items()}
    lost_at = rig.time_s if state.value == "fault" and "ball lost" in loop.reason else None
    if count < 2:
        metrics = RunMetrics(config.band_mm, None, math.inf, math.inf, 0.0, None, None, lost_at)
    else:
        metrics = compute_metrics(
            trace["t_s"],
            trace["x_mm"],
            trace["y_mm"],
            trace["setpoint_x_mm"],
            trace["setpoint_y_mm"],
            band_mm=config.band_mm,
            tracking=trajectory is not None,
            ball_lost_at_s=lost_at,
        )
    return RunResult(tuple(start_mm), state.value, loop.reason, trace, metrics, loop.recorder_error)


# -- the paper's table --------------------------------------------------------------------------

#: The seed paper's results, for the table printed beside ours.
PAPER_RESULTS = {
    "fuzzy1": "~75 mm band, never settled",
    "fuzzy2": "~40 mm band, never settled",
    "fuzzy3": "unstable",
    "fuzzy-pd": "~10 mm band, settled in 40 s",
    "pid": "(not in the paper: baseline)",
}


def summarise(runs: list[RunResult]) -> dict:
    """Aggregate runs of one controller: how many settled, worst settling time and band."""
    settled = [t for r in runs if (t := r.metrics.settling_time_s) is not None]
    return {
        "runs": len(runs),
        "settled": len(settled),
        "lost": sum(r.metrics.ball_lost for r in runs),
        "settling_time_s_max": max(settled) if len(settled) == len(runs) and settled else None,
        "settling_time_s_mean": float(np.mean(settled)) if settled else None,
        "band_peak_mm_max": max(r.metrics.band_peak_mm for r in runs),
        "band_rms_mm_mean": float(np.mean([r.metrics.band_rms_mm for r in runs])),
        "overshoot_pct_max": max(r.metrics.overshoot_pct for r in runs),
    }


def save_plots(runs: list[RunResult], path, title: str = "") -> None:
    """Trajectories on the plate and distance from the set point against time, as one PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_xy, ax_e) = plt.subplots(1, 2, figsize=(11, 4.8))
    for r in runs:
        tr = r.trace
        label = f"from ({r.start_mm[0]:.0f}, {r.start_mm[1]:.0f})"
        ax_xy.plot(tr["x_mm"], tr["y_mm"], lw=0.8, label=label)
        err = np.hypot(tr["x_mm"] - tr["setpoint_x_mm"], tr["y_mm"] - tr["setpoint_y_mm"])
        ax_e.plot(
            tr["t_s"] - tr["t_s"][0] if len(tr["t_s"]) else tr["t_s"], err, lw=0.8, label=label
        )
    if runs:
        band = runs[0].metrics.band_mm
        ax_e.axhline(band, color="k", ls="--", lw=0.7, label=f"{band:g} mm band")
    ax_xy.set(
        xlim=(-150, 150),
        ylim=(-150, 150),
        aspect="equal",
        xlabel="x (mm)",
        ylabel="y (mm)",
        title="ball on the plate",
    )
    ax_e.set(xlabel="time (s)", ylabel="distance from set point (mm)", title="error")
    ax_e.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# -- tuning a fuzzy PD on the simulator ------------------------------------------------------------

#: Tuned parameters: the two input gains of the binding, the output's limit, and a warp of each
#: input's term placement (1: as given; < 1 pulls the inner terms toward zero, > 1 pushes out).
TUNE_PARAMS = ("error_gain", "rate_gain", "output_limit_deg", "error_warp", "rate_warp")


def _signal_inputs(ruleset: dict) -> dict[str, str]:
    """Map binding signal ("error", "rate") to the input variable that carries it."""
    return {b["signal"]: name for name, b in ruleset["binding"]["inputs"].items()}


def base_tuning(ruleset: dict) -> np.ndarray:
    """The parameter vector (see :data:`TUNE_PARAMS`) that reproduces ``ruleset`` unchanged."""
    sig = _signal_inputs(ruleset)
    if "error" not in sig or "rate" not in sig:
        raise ValueError("tuning needs a PD rule set: inputs bound to 'error' and 'rate'")
    gains = ruleset["binding"]["inputs"]
    out_hi = float(ruleset["outputs"][0]["range"][1])
    return np.array([gains[sig["error"]]["gain"], gains[sig["rate"]]["gain"], out_hi, 1.0, 1.0])


def _warp(params: list, half_range: float, gamma: float) -> list:
    return [
        math.copysign(half_range * min(1.0, abs(p) / half_range) ** gamma, p)
        if abs(p) <= half_range
        else p
        for p in params
    ]


def apply_tuning(ruleset: dict, params, *, name: str | None = None) -> dict:
    """A copy of the rule-set dict with the parameters of :data:`TUNE_PARAMS` applied."""
    import copy

    e_gain, r_gain, limit, e_warp, r_warp = (float(v) for v in params)
    if min(e_gain, r_gain, limit, e_warp, r_warp) <= 0:
        raise ValueError(f"tuning parameters must be positive: {list(params)}")
    d = copy.deepcopy(ruleset)
    sig = _signal_inputs(d)
    d["binding"]["inputs"][sig["error"]]["gain"] = e_gain
    d["binding"]["inputs"][sig["rate"]]["gain"] = r_gain
    for var in d["inputs"]:
        warps = {sig["error"]: e_warp, sig["rate"]: r_warp}
        gamma = warps.get(var["name"], 1.0)
        half = max(abs(float(var["range"][0])), abs(float(var["range"][1])))
        for term in var["terms"]:
            term["params"] = _warp(term["params"], half, gamma)
    for var in d["outputs"]:
        k = limit / max(abs(float(var["range"][0])), abs(float(var["range"][1])))
        var["range"] = [float(v) * k for v in var["range"]]
        for term in var["terms"]:
            if term["shape"] in ("triangle", "trapezoid"):
                term["params"] = [float(p) * k for p in term["params"]]
    if name:
        d["name"] = name
    return d
