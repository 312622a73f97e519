"""The demonstrated bat swing: the sweet spot's position and the bat's orientation over time.

The paper's robot is first taught the T-ball swing by imitation (Peters & Schaal 2008, Sec. 4.2,
Fig. 5(b)); this module holds the demonstration side of that step, in Cartesian space and without
a simulator: a generated swing (:func:`default_demonstration`: the sweet spot on a horizontal arc,
its angle on a minimum-jerk profile from rest to rest, Flash & Hogan 1985, at the ball at contact
moving along the field direction +x) or a user's own file (:func:`load_demonstration`).

**CSV**: a header naming the columns ``t,x,y,z,qw,qx,qy,qz`` (any order; extra columns ignored),
then one row per sample: time ``t`` [s] (strictly increasing), the sweet spot's position ``x,y,z``
[m] in the world frame (z up, field along +x), and the orientation of the sweet-spot site's frame
as a unit quaternion ``qw,qx,qy,qz`` (MuJoCo's scalar-first convention). ``#`` starts a comment.
**NPZ**: arrays ``t`` (T,) [s], ``position`` (T, 3) [m] and ``quat_wxyz`` (T, 4).

Errors name the sample (``row i``, 0-based; for a CSV also the file line) and what is wrong. A pose
the arm cannot reach is reported by the inverse kinematics (:func:`nac_robot.swing.ik.solve_ik`).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from nac_robot.errors import ConfigError, InvalidInputError
from nac_robot.tball.constants import BALL_REST_POSITION_M, SHOULDER_POSITION_M

CSV_COLUMNS: tuple[str, ...] = ("t", "x", "y", "z", "qw", "qx", "qy", "qz")
"""Columns a demonstration CSV must have (any order)."""

MIN_SAMPLES = 10
"""Fewest samples a demonstration may have (the DMP fit needs a path, not a handful of points)."""

AIM_BELOW_BALL_M = 0.05
"""Default height of the demonstrated swing plane below the ball's centre [m]."""

QUAT_NORM_TOLERANCE = 1e-3
"""Largest allowed | ||q|| - 1 | of a quaternion in a file (it is then normalised exactly)."""


def _row_label(i: int) -> str:
    return f"row {i}"


@dataclass(frozen=True, eq=False)
class Demonstration:
    """A demonstrated bat path, sampled at increasing times. The constructor validates the arrays
    (finite, shapes, increasing time, unit quaternions), raising
    :class:`~nac_robot.errors.InvalidInputError` that names the first bad row."""

    t_s: np.ndarray  # (T,) sample times [s], strictly increasing
    position_m: np.ndarray  # (T, 3) sweet-spot site position in the world frame [m]
    quat_wxyz: np.ndarray  # (T, 4) the site frame, unit (w, x, y, z), made sign-continuous
    row_label: Callable[[int], str] = field(default=_row_label, repr=False, compare=False)

    def __post_init__(self) -> None:
        row = self.row_label  # names sample i in an error
        try:
            t = np.array(self.t_s, dtype=float)
            p = np.array(self.position_m, dtype=float)
            q = np.array(self.quat_wxyz, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(f"demonstration arrays must be numeric: {exc}") from None
        if t.ndim != 1:
            raise InvalidInputError(f"time must be a 1-D array (T,), got shape {t.shape}")
        n = t.shape[0]
        if p.shape != (n, 3):
            raise InvalidInputError(f"position must have shape (T, 3) = ({n}, 3), got {p.shape}")
        if q.shape != (n, 4):
            raise InvalidInputError(f"quaternion must have shape (T, 4) = ({n}, 4), got {q.shape}")
        if n < MIN_SAMPLES:
            raise InvalidInputError(
                f"a demonstration needs at least {MIN_SAMPLES} samples, got {n}"
            )
        for name, arr in (("time", t[:, None]), ("position", p), ("quaternion", q)):
            bad = ~np.isfinite(arr).all(axis=1)
            if bad.any():
                i = int(np.argmax(bad))
                raise InvalidInputError(f"{row(i)}: {name} is not finite ({arr[i].tolist()})")
        dt = np.diff(t)
        if (dt <= 0.0).any():
            i = int(np.argmax(dt <= 0.0)) + 1
            raise InvalidInputError(
                f"{row(i)}: time {t[i]!r} s is not after the previous sample's {t[i - 1]!r} s "
                "(time must be strictly increasing)"
            )
        norm = np.linalg.norm(q, axis=1)
        bad = np.abs(norm - 1.0) > QUAT_NORM_TOLERANCE
        if bad.any():
            i = int(np.argmax(bad))
            raise InvalidInputError(
                f"{row(i)}: quaternion (qw, qx, qy, qz) = {q[i].tolist()} has norm {norm[i]:.6g}; "
                f"it must be a unit quaternion (norm 1 within {QUAT_NORM_TOLERANCE:g})"
            )
        q = q / norm[:, None]
        # q and -q are the same rotation: flip signs so consecutive samples are on the same side.
        flip = np.cumprod(np.where(np.einsum("ij,ij->i", q[1:], q[:-1]) < 0.0, -1.0, 1.0))
        q[1:] *= flip[:, None]
        for name, value in (("t_s", t), ("position_m", p), ("quat_wxyz", q)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def n_samples(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample [s]."""
        return float(self.t_s[-1] - self.t_s[0])

    def velocity_mps(self) -> np.ndarray:
        """Sweet-spot velocity by second-order finite differences [m/s]. # (T, 3)"""
        return np.gradient(self.position_m, self.t_s, axis=0)

    def speed_mps(self) -> np.ndarray:
        """Sweet-spot speed [m/s]. # (T,)"""
        return np.linalg.norm(self.velocity_mps(), axis=1)

    def rotation_matrices(self) -> np.ndarray:
        """Orientation as rotation matrices, columns = site axes in the world frame. # (T, 3, 3)"""
        return Rotation.from_quat(self.quat_wxyz, scalar_first=True).as_matrix()

    def resampled(self, dt_s: float) -> Demonstration:
        """The same path on a uniform grid ``t_0, t_0 + dt, ...`` up to the last sample time.

        Position is interpolated linearly, orientation by spherical linear interpolation (slerp).
        The last grid point is the last sample time exactly, so the path ends where it ended.
        """
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise InvalidInputError(f"resampling step must be a positive time [s], got {dt_s!r}")
        n = max(int(math.ceil(self.duration_s / dt_s - 1e-9)) + 1, 2)
        t = self.t_s[0] + dt_s * np.arange(n)
        t[-1] = self.t_s[-1]
        if t[-1] <= t[-2]:  # the last step would be (numerically) empty
            t = np.delete(t, -2)
        pos = np.stack([np.interp(t, self.t_s, self.position_m[:, k]) for k in range(3)], axis=1)
        slerp = Slerp(self.t_s, Rotation.from_quat(self.quat_wxyz, scalar_first=True))
        return Demonstration(t, pos, slerp(t).as_quat(scalar_first=True))

    def shifted_to_zero(self) -> Demonstration:
        """The same path with time measured from its first sample (t_0 = 0)."""
        return Demonstration(self.t_s - self.t_s[0], self.position_m, self.quat_wxyz)


@dataclass(frozen=True)
class SwingDemoConfig:
    """Parameters of the generated demonstration swing (:func:`default_demonstration`).

    The sweet spot moves on a horizontal circle of radius ``arc_radius_m`` about a vertical axis
    through ``arc_centre_xy_m``, at height ``height_m``. At ``contact_time_s`` it crosses the field
    line on the far side of the centre (:meth:`contact_point_m`), moving along +x at
    ``contact_speed_mps``; the arc angle follows a minimum-jerk profile over ``duration_s``.

    Defaults fit the T-ball world (``nac_robot.tball.constants``): the arc is centred below the
    shoulder, so the swing is mostly the shoulder's yaw. The ball is one outstretched arm + bat
    (1.26 m) from the shoulder; a radius of 1.19 m keeps the elbow bent at contact, away from the
    singular pose. The swing plane is 5 cm below the ball's centre because at speed the
    centrifugal pull lifts arm and bat by a few centimetres (the imitation's ``closest_approach``
    shows how much). The moderate contact speed touches the ball without the best possible hit,
    like the paper's imitated swing (Fig. 5(c)), and leaves learning room to improve.
    """

    duration_s: float = 0.66
    """Swing duration from rest to rest [s]."""
    contact_time_s: float = 0.33
    """Time of bat-ball contact from the start of the swing [s], in (0, duration_s); at
    ``duration_s / 2`` the contact is at the swing's peak speed."""
    contact_speed_mps: float = 10.0
    """Speed of the sweet spot at contact [m/s], along +x."""
    arc_radius_m: float = 1.19
    """Radius of the sweet spot's circular arc [m]."""
    arc_centre_xy_m: tuple[float, float] | None = None
    """Horizontal position of the arc's vertical axis [m]; None = ``SHOULDER_POSITION_M[:2]``."""
    height_m: float | None = None
    """Height of the swing plane (the sweet spot's z) [m]; None = :data:`AIM_BELOW_BALL_M` below
    the centre of the ball on the tee (``BALL_REST_POSITION_M[2]``)."""
    arc_side: int = +1
    """Side of the field line the arc centre (and the arm) is on: +1 = +y (the sweet spot turns
    counter-clockwise seen from above), -1 = -y."""
    bat_tilt_deg: float = 8.0
    """Tilt of the bat's axis below the horizontal towards the barrel [deg]; the bat stays radial
    to the arc. The shoulder-to-ball line is tilted 13.8 deg; a flatter bat is lifted less by the
    centrifugal pull, a level one cannot be reached with the hands 0.30 m below the shoulder."""
    bat_roll_deg: float = 0.0
    """Rotation of the site frame about the bat's (round) axis [deg]: the wrist's twist."""
    sample_rate_hz: float = 500.0
    """Samples per second of the generated demonstration [Hz]."""

    def __post_init__(self) -> None:
        def need(ok: bool, what: str) -> None:
            if not ok:
                raise ConfigError(f"SwingDemoConfig: {what}")

        for name in ("duration_s", "contact_speed_mps", "arc_radius_m", "sample_rate_hz"):
            value = getattr(self, name)
            need(math.isfinite(value) and value > 0.0, f"{name} must be > 0, got {value!r}")
        need(
            0.0 < self.contact_time_s < self.duration_s,
            f"contact_time_s must be in (0, duration_s = {self.duration_s}), "
            f"got {self.contact_time_s!r}",
        )
        need(self.arc_side in (-1, 1), f"arc_side must be +1 or -1, got {self.arc_side!r}")
        tilt, roll = self.bat_tilt_deg, self.bat_roll_deg
        need(abs(tilt) < 80.0, f"bat_tilt_deg must be in (-80, 80), got {tilt!r}")
        need(
            self.duration_s * self.sample_rate_hz >= MIN_SAMPLES,
            f"duration_s * sample_rate_hz must give at least {MIN_SAMPLES} samples",
        )
        need(math.isfinite(roll), f"bat_roll_deg must be finite, got {roll!r}")
        if self.height_m is not None:
            need(math.isfinite(self.height_m), f"height_m must be finite, got {self.height_m!r}")
        swept = self.swept_angle_rad()
        need(
            swept < 2.0 * math.pi,
            f"the swing would sweep {math.degrees(swept):.0f} deg around the arc (more than a "
            "full turn); lower contact_speed_mps or duration_s, or raise arc_radius_m",
        )
        if self.arc_centre_xy_m is not None:
            need(
                len(self.arc_centre_xy_m) == 2 and all(map(math.isfinite, self.arc_centre_xy_m)),
                f"arc_centre_xy_m must be 2 finite numbers [m], got {self.arc_centre_xy_m!r}",
            )

    def arc_centre_m(self) -> np.ndarray:
        """The arc's centre at the swing's height [m]. # (3,)"""
        xy = SHOULDER_POSITION_M[:2] if self.arc_centre_xy_m is None else self.arc_centre_xy_m
        z = BALL_REST_POSITION_M[2] - AIM_BELOW_BALL_M if self.height_m is None else self.height_m
        return np.array([xy[0], xy[1], z], dtype=float)

    def contact_point_m(self) -> np.ndarray:
        """Where the sweet spot is at contact [m]: the radius away from the centre across the
        field, on the far side from ``arc_side``. # (3,)"""
        return self.arc_centre_m() - self.arc_side * self.arc_radius_m * np.array([0.0, 1.0, 0.0])

    def swept_angle_rad(self) -> float:
        """Total arc angle the sweet spot sweeps over the swing [rad]: ``v T / (R s'(tau_c))``."""
        tau_c = self.contact_time_s / self.duration_s
        return self.contact_speed_mps * self.duration_s / (self.arc_radius_m * _min_jerk_d1(tau_c))


def _min_jerk(tau: float | np.ndarray) -> float | np.ndarray:
    """Minimum-jerk profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1] (Flash & Hogan)."""
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def _min_jerk_d1(tau: float) -> float:
    """ds/dtau = 30 tau^2 (1 - tau)^2; its peak is 1.875 at tau = 1/2."""
    return 30.0 * tau**2 * (1.0 - tau) ** 2


def bat_frame(
    radial: np.ndarray, tangent: np.ndarray, tilt_rad: float, roll_rad: float
) -> np.ndarray:
    """Orientation of the sweet-spot site frame for a bat lying along an arc's radius: rotation
    matrices whose columns are the site's x, y, z axes in the world frame. # (T, 3, 3)

    The site frame of ``assets/bat.xml`` has the bat's long axis, knob to barrel, as x. Here x is
    the unit horizontal outward ``radial`` direction (T, 3) tilted down by ``tilt_rad``; y is the
    swing direction ``tangent`` (T, 3), perpendicular to it; z = x cross y (about "up" for a level
    bat); then y and z are turned about the bat's axis by ``roll_rad``. With the arm's contact
    pose (``CONTACT_POSE_RAD``) the site has exactly this frame with tilt 13.8 deg and roll 0.
    """
    x_axis = math.cos(tilt_rad) * radial - math.sin(tilt_rad) * np.array([0.0, 0.0, 1.0])
    z_axis = np.cross(x_axis, tangent)
    c, s = math.cos(roll_rad), math.sin(roll_rad)
    return np.stack([x_axis, c * tangent + s * z_axis, -s * tangent + c * z_axis], axis=-1)


def default_demonstration(config: SwingDemoConfig | None = None) -> Demonstration:
    """Generate the demonstrated swing described by ``config`` (defaults if None), sampled at
    ``config.sample_rate_hz`` from 0 to ``config.duration_s``.

    The arc angle is ``phi(t) = phi_c + omega_sign * Phi * (s(t/T) - s(t_c/T))`` with the
    minimum-jerk profile ``s`` and swept angle ``Phi = v T / (R s'(t_c/T))``, so the sweet spot
    ``c + R (cos phi, sin phi, 0)`` is at the contact point at ``t_c``, moves along +x there at
    ``v`` [m/s], and starts and ends at rest (``s'`` = ``s''`` = 0 at both ends).
    """
    cfg = config if config is not None else SwingDemoConfig()
    n = int(round(cfg.duration_s * cfg.sample_rate_hz)) + 1
    t = np.linspace(0.0, cfg.duration_s, n)
    centre = cfg.arc_centre_m()
    # At contact the sweet spot is at centre - side * R * y_hat; its angle about the centre:
    phi_c = math.atan2(-cfg.arc_side, 0.0)
    # Motion along +x at contact: d/dt (cos phi, sin phi) = omega (-sin phi_c, cos phi_c) = +x.
    omega_sign = -math.sin(phi_c)  # = +1 for arc_side = +1 (counter-clockwise from above)
    tau = t / cfg.duration_s
    tau_c = cfg.contact_time_s / cfg.duration_s
    phi = phi_c + omega_sign * cfg.swept_angle_rad() * (_min_jerk(tau) - _min_jerk(tau_c))
    radial = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=1)  # (T, 3)
    tangent = omega_sign * np.stack([-np.sin(phi), np.cos(phi), np.zeros_like(phi)], axis=1)
    rot = bat_frame(radial, tangent, math.radians(cfg.bat_tilt_deg), math.radians(cfg.bat_roll_deg))
    quat = Rotation.from_matrix(rot).as_quat(scalar_first=True)
    return Demonstration(t, centre + cfg.arc_radius_m * radial, quat)


def save_demonstration(demo: Demonstration, path: str | Path) -> Path:
    """Write ``demo`` as CSV (``.csv``) or NPZ (``.npz``), in the format :func:`load_demonstration`
    reads. Values are written with 17 significant digits, so a CSV round-trips exactly."""
    path = Path(path)
    suffix = path.suffix.lower()
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".npz":
        np.savez(path, t=demo.t_s, position=demo.position_m, quat_wxyz=demo.quat_wxyz)
    elif suffix == ".csv":
        table = np.column_stack([demo.t_s, demo.position_m, demo.quat_wxyz])
        with path.open("w", newline="") as fh:
            fh.write(",".join(CSV_COLUMNS) + "\n")
            for row in table:
                fh.write(",".join(repr(float(v)) for v in row) + "\n")
    else:
        raise InvalidInputError(f"demonstration file must end in .csv or .npz, got {path.name!r}")
    return path


def load_demonstration(path: str | Path) -> Demonstration:
    """Read a demonstration from a CSV or NPZ file (format in the module docstring).

    Raises:
        InvalidInputError: the file is missing or unreadable, a column/array is missing, or a row
            is bad (non-finite, time not increasing, non-unit quaternion), naming the row.
    """
    path = Path(path)
    if not path.is_file():
        raise InvalidInputError(f"demonstration file {str(path)!r} does not exist")
    suffix = path.suffix.lower()
    if suffix == ".npz":
        return _load_npz(path)
    if suffix == ".csv":
        return _load_csv(path)
    raise InvalidInputError(f"demonstration file must end in .csv or .npz, got {path.name!r}")


def _load_npz(path: Path) -> Demonstration:
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: np.asarray(data[name]) for name in data.files}
    except (OSError, ValueError) as exc:
        raise InvalidInputError(f"{path.name}: not a readable .npz file ({exc})") from None
    required = ("t", "position", "quat_wxyz")
    missing = [name for name in required if name not in arrays]
    if missing:
        raise InvalidInputError(
            f"{path.name}: missing array(s) {', '.join(missing)}; a demonstration .npz needs "
            f"{', '.join(required)} (found: {', '.join(sorted(arrays)) or 'none'})"
        )
    for name in required:
        if not np.issubdtype(arrays[name].dtype, np.number):
            raise InvalidInputError(
                f"{path.name}: array {name!r} must be numeric, got dtype {arrays[name].dtype}"
            )
    t, position, quat = (arrays[name] for name in required)
    return Demonstration(t, position, quat, row_label=lambda i: f"{path.name}: row {i}")


def _load_csv(path: Path) -> Demonstration:
    try:
        with path.open(newline="") as fh:
            lines = [(n, line) for n, line in enumerate(fh, start=1) if line.strip()]
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"{path.name}: not a readable text file ({exc})") from None
    lines = [(n, line) for n, line in lines if not line.lstrip().startswith("#")]
    if not lines:
        raise InvalidInputError(
            f"{path.name}: empty file; expected a header {','.join(CSV_COLUMNS)}"
        )
    rows = list(csv.reader([line for _, line in lines]))
    header = [name.strip().lower() for name in rows[0]]
    missing = [name for name in CSV_COLUMNS if name not in header]
    if missing:
        raise InvalidInputError(
            f"{path.name}: missing column(s) {', '.join(missing)} in the header (line "
            f"{lines[0][0]}: {','.join(header)}); required: {','.join(CSV_COLUMNS)}"
        )
    index = [header.index(name) for name in CSV_COLUMNS]
    file_lines = [n for n, _ in lines[1:]]
    table = np.empty((len(rows) - 1, len(CSV_COLUMNS)))
    for i, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise InvalidInputError(
                f"{path.name}: row {i} (line {file_lines[i]}) has {len(row)} values, the header "
                f"has {len(header)}"
            )
        for j, k in enumerate(index):
            try:
                table[i, j] = float(row[k])
            except ValueError:
                raise InvalidInputError(
                    f"{path.name}: row {i} (line {file_lines[i]}): column {CSV_COLUMNS[j]!r} is "
                    f"not a number ({row[k]!r})"
                ) from None
    return Demonstration(
        table[:, 0],
        table[:, 1:4],
        table[:, 4:8],
        row_label=lambda i: f"{path.name}: row {i} (line {file_lines[i]})",
    )
