"""The ball-on-plate plant: a pymunk space of the plate seen from above.

Coordinates are the plate's own (mm, origin at the plate centre, x right and y up as the camera
sees it, see docs/architecture.md "Axes and signs"). The ball is a pymunk circle with infinite
moment (its spin is folded into the acceleration factor) and the rim is four static segments.

Rolling without slipping on a plate tilted by θ gives a = k·g·sin θ along the slope, with k = 5/7
for a solid ball and 3/5 for a thin shell (a ping-pong ball). In the plate's frame, gravity is
``-g · (third row of R)`` with R = Rz·Ry·Rx, i.e. ``g·(sin p, -cos p·sin r, -cos p·cos r)``
whatever the yaw, so the in-plane acceleration is ``k·g·(sin p, -cos p·sin r)``: positive pitch
sends the ball toward +x, positive roll toward -y.

Beyond the constant-tilt law (each off by default, so the ideal plant is exactly k·g·sin θ):

- Rolling resistance, the textbook a = k·g·(sin θ − c_rr·cos θ): a deceleration k·c_rr·g·cos θ
  against the motion; a ball at rest stays at rest only while k·g·sin θ ≤ k·c_rr·g·cos θ, and
  starts rolling (from zero speed, no false stiction) as soon as the slope beats it.
- Air drag: ½·ρ·C_d·A·v² against the motion, divided by the ball's effective mass m/k.
- Plate motion (``plate_motion``): the terms a rotating plate adds in its own frame, per axis
  k·(x·θ̇² − h·θ̈), with θ the tilt that pushes the ball along that axis and h the height of the
  ball's centre above the plate's rotation centre (its radius plus ``pivot_below_mm``).
- Level bias: the plate at home is ``level_roll_deg`` / ``level_pitch_deg`` off level.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pymunk

G_MM_S2 = 9810.0
_RIM_MM = 10.0  # half-thickness of the rim walls

ROLLING_FACTOR = {"solid": 5.0 / 7.0, "shell": 3.0 / 5.0}


@dataclass(frozen=True)
class BallSpec:
    """A ball: ``kind`` is "solid" or "shell"; radius in mm; colour as BGR for the camera."""

    name: str
    kind: str
    radius_mm: float
    mass_g: float
    colour_bgr: tuple[int, int, int]

    @property
    def rolling_factor(self) -> float:
        """k in a = k·g·sin θ."""
        return ROLLING_FACTOR[self.kind]


BALLS: dict[str, BallSpec] = {
    "ping-pong": BallSpec("ping-pong", "shell", 20.0, 2.7, (0, 120, 255)),
    "steel": BallSpec("steel", "solid", 12.7, 67.0, (200, 200, 205)),
    "rubber": BallSpec("rubber", "solid", 17.5, 25.0, (40, 40, 220)),
}


def ball_spec(name: str) -> BallSpec:
    """The ball called ``name`` (one of :data:`BALLS`); ValueError naming the choices otherwise."""
    try:
        return BALLS[name]
    except KeyError:
        raise ValueError(f"unknown ball {name!r}; choose one of {', '.join(BALLS)}") from None


@dataclass
class PlantConfig:
    """Parameters of the plant.

    plate_size_mm: side of the square plate. rim: True puts a wall at the plate's edge (the ball
    bounces off it with ``rim_restitution``); False lets the ball roll off, which
    :attr:`BallPlant.on_plate` reports. rolling_resistance: c_rr, dimensionless. substep_s: the
    physics step (the plant subdivides any longer step).
    """

    plate_size_mm: float = 300.0
    ball: BallSpec = field(default_factory=lambda: BALLS["ping-pong"])
    rim: bool = True
    rim_restitution: float = 0.5
    rolling_resistance: float = 0.0005
    substep_s: float = 0.005
    drag_coefficient: float = 0.0
    air_density_kg_m3: float = 1.2
    plate_motion: bool = False
    pivot_below_mm: float = 0.0
    level_roll_deg: float = 0.0
    level_pitch_deg: float = 0.0


class BallPlant:
    """The ball on the plate, integrated by pymunk.

    Parameters
    ----------
    config : PlantConfig
        Plate, ball, rim and physics step.
    """

    def __init__(self, config: PlantConfig | None = None) -> None:
        self.config = config or PlantConfig()
        cfg = self.config
        self.space = pymunk.Space()
        self.space.iterations = 5
        self.body = pymunk.Body(cfg.ball.mass_g / 1000.0, math.inf)
        self.shape = pymunk.Circle(self.body, cfg.ball.radius_mm)
        self.shape.elasticity = 1.0
        self.shape.friction = 0.0
        self.space.add(self.body, self.shape)
        self._rim: list[pymunk.Segment] = []
        self._roll_deg = 0.0
        self._pitch_deg = 0.0
        self._gx = 0.0
        self._gy = 0.0
        self._resist = 0.0
        self._drag_per_mm = 0.0
        self._rates = (0.0, 0.0, 0.0, 0.0)  # roll, pitch rates (deg/s) and accelerations (deg/s²)
        self._update_drag()
        self.on_plate = True
        self.time_s = 0.0
        self.set_rim(cfg.rim)
        self.set_tilt(0.0, 0.0)

    # -- configuration -------------------------------------------------------------------
    def set_rim(self, rim: bool) -> None:
        """Put the rim on (True) or take it off (False: the ball can fall off the plate)."""
        self.config.rim = rim
        if self._rim:
            self.space.remove(*self._rim)
            self._rim = []
        if rim:
            # Thick walls whose inner face is the plate's edge: nothing tunnels through them.
            t = _RIM_MM
            h = self.config.plate_size_mm / 2.0 + t
            corners = [(-h, -h), (h, -h), (h, h), (-h, h)]
            for a, b in zip(corners, corners[1:] + corners[:1]):
                seg = pymunk.Segment(self.space.static_body, a, b, t)
                seg.elasticity = self.config.rim_restitution
                seg.friction = 0.0
                self._rim.append(seg)
            self.space.add(*self._rim)

    def set_ball(self, ball: BallSpec) -> None:
        """Swap the ball (keeps its position and velocity)."""
        self.config.ball = ball
        self.body.mass = ball.mass_g / 1000.0
        self.shape.unsafe_set_radius(ball.radius_mm)
        self._update_drag()
        self.set_tilt(self._roll_deg, self._pitch_deg)

    def _update_drag(self) -> None:
        """Drag deceleration per (mm/s)² of speed: k·½·ρ·C_d·π·r² / m, in 1/mm."""
        cfg = self.config
        r_m = cfg.ball.radius_mm / 1000.0
        force_per_v2 = 0.5 * cfg.air_density_kg_m3 * cfg.drag_coefficient * math.pi * r_m * r_m
        per_m = cfg.ball.rolling_factor * force_per_v2 / (cfg.ball.mass_g / 1000.0)
        self._drag_per_mm = per_m / 1000.0

    def set_tilt(
        self,
        roll_deg: float,
        pitch_deg: float,
        rates_deg_s: tuple[float, float] = (0.0, 0.0),
        accels_deg_s2: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        """The plate's actual tilt (as commanded: the level bias is added here); sets the
        in-plane acceleration of the ball. ``rates_deg_s`` and ``accels_deg_s2`` (roll, pitch)
        feed the plate-motion terms when ``config.plate_motion`` is on."""
        self._roll_deg = roll_deg
        self._pitch_deg = pitch_deg
        cfg = self.config
        r = math.radians(roll_deg + cfg.level_roll_deg)
        p = math.radians(pitch_deg + cfg.level_pitch_deg)
        k = cfg.ball.rolling_factor
        self._gx = k * G_MM_S2 * math.sin(p)
        self._gy = -k * G_MM_S2 * math.cos(p) * math.sin(r)
        self._resist = k * cfg.rolling_resistance * G_MM_S2 * math.cos(p) * math.cos(r)
        if cfg.plate_motion:
            self._rates = (
                math.radians(rates_deg_s[0]),
                math.radians(rates_deg_s[1]),
                math.radians(accels_deg_s2[0]),
                math.radians(accels_deg_s2[1]),
            )

    # -- state ---------------------------------------------------------------------------
    def place(self, x_mm: float, y_mm: float, vx_mm_s: float = 0.0, vy_mm_s: float = 0.0) -> None:
        """Put the ball at (x, y) with velocity (vx, vy); it is on the plate again."""
        self.body.position = (x_mm, y_mm)
        self.body.velocity = (vx_mm_s, vy_mm_s)
        self.space.reindex_shapes_for_body(self.body)
        self.on_plate = True

    def push(self, dvx_mm_s: float, dvy_mm_s: float) -> None:
        """An impulse: add (dvx, dvy) to the ball's velocity."""
        vx, vy = self.body.velocity
        self.body.velocity = (vx + dvx_mm_s, vy + dvy_mm_s)

    @property
    def position_mm(self) -> tuple[float, float]:
        p = self.body.position
        return (p.x, p.y)

    @property
    def velocity_mm_s(self) -> tuple[float, float]:
        v = self.body.velocity
        return (v.x, v.y)

    # -- time ----------------------------------------------------------------------------
    def step(self, dt_s: float) -> None:
        """Advance by ``dt_s`` in substeps of at most ``config.substep_s``.

        A step under a microsecond only advances the clock: pymunk resolves contacts with a
        velocity of penetration / dt, which such a step would make explode.
        """
        if dt_s < 1e-6:
            self.time_s += max(dt_s, 0.0)
            return
        n = max(1, math.ceil(dt_s / self.config.substep_s - 1e-9))
        h = dt_s / n
        body = self.body
        space = self.space
        cfg = self.config
        half = cfg.plate_size_mm / 2.0
        k = cfg.ball.rolling_factor
        lever_mm = cfg.ball.radius_mm + cfg.pivot_below_mm
        drag = self._drag_per_mm
        for _ in range(n):
            if not self.on_plate:
                break
            vx, vy = body.velocity
            speed = math.hypot(vx, vy)
            gx, gy = self._gx, self._gy
            if cfg.plate_motion:
                # Per axis the tilt that pushes the ball: pitch along x, minus roll along y.
                wr, wp, ar, ap = self._rates
                x, y = body.position
                gx += k * (x * wp * wp - lever_mm * ap)
                gy += k * (y * wr * wr + lever_mm * ar)
            if drag and speed > 0.0:
                gx -= drag * speed * vx
                gy -= drag * speed * vy
            resist = self._resist
            if speed > resist * h:
                space.gravity = (gx - resist * vx / speed, gy - resist * vy / speed)
            else:
                # Slower than resistance can stop in one step: at rest unless the slope beats
                # the resistance, and then it rolls off with the difference (never held by a
                # velocity reset each step).
                slope = math.hypot(gx, gy)
                if slope <= resist:
                    body.velocity = (0.0, 0.0)
                    space.gravity = (0.0, 0.0)
                else:
                    f = (slope - resist) / slope
                    space.gravity = (gx * f, gy * f)
            space.step(h)
            x, y = body.position
            if abs(x) > half or abs(y) > half:
                self.on_plate = False  # its centre is past the edge: it falls (or got out)
        self.time_s += dt_s
