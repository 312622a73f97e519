"""The layout a recording opens with: the 3D view's eye and background, and named plots.

A recording carries its own blueprint (the viewer's layout). rerun frames a 3D view on everything
in it unless told otherwise, which for a 200 m ground plane puts the arm in a single pixel; so the
3D view opens from a camera of the MuJoCo model (:func:`eye_from_camera`), on a solid background
colour that neither the ground, the robot nor a white ball share, without the line grid (the
ground is drawn). Beside it, one time-series view per :class:`Plot`, each with a title that says
its units, so that no plot mixes quantities of different scales. rerun 0.41 plots every view
against the timeline selected in the time panel (:mod:`nac_robot.recording.writer` says what
follows for the values logged).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from nac_robot.errors import InvalidInputError
from nac_robot.recording.common import TIMELINE_SIM_TIME

VIEW_BACKGROUND_RGB: tuple[int, int, int] = (135, 184, 224)
"""The 3D view's solid background (sRGB 0-255): a sky blue. rerun's default 3D background is near
white, like a baseball; a known solid colour also lets a screenshot check find the view."""


def eye_from_camera(model: mujoco.MjModel, camera: str) -> rrb.EyeControls3D:
    """The 3D view's eye at the MuJoCo camera named ``camera`` (:class:`InvalidInputError` if the
    model has none of that name).

    The eye sits at the camera's position (at ``qpos0``) with its up axis, and looks along its
    optical axis (-z of the camera frame) at the point of that axis nearest to the mean position
    of the model's bodies (the world body left out), at least 0.5 m ahead; it orbits about that
    point.
    """
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    if cam < 0:
        names = [model.cam(i).name for i in range(model.ncam)]
        raise InvalidInputError(f"view_camera: the model has no camera {camera!r}; it has {names}")
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    mujoco.mj_comPos(model, d)
    mujoco.mj_camlight(model, d)  # camera poses, also of tracking cameras
    position = np.array(d.cam_xpos[cam], dtype=np.float64)  # (3,) [m]
    axes = np.array(d.cam_xmat[cam], dtype=np.float64).reshape(3, 3)  # columns: camera x, y, z
    forward, up = -axes[:, 2], axes[:, 1]
    centre = d.xpos[1:].mean(axis=0) if model.nbody > 1 else np.zeros(3)
    ahead = max(float((centre - position) @ forward), 0.5)  # [m]
    return rrb.EyeControls3D(
        kind=rrb.Eye3DKind.Orbital,
        position=position,
        look_target=position + ahead * forward,
        eye_up=up,
    )


@dataclass(frozen=True)
class Series:
    """One series of a plot: an entity of ``Scalars`` (e.g. ``"curves/episode/distance_m"``), its
    ``label`` in the legend, its colour ``rgb`` (sRGB 0-255; None: the viewer's choice), and
    whether it is drawn as ``points`` (one marker per value, e.g. per episode) instead of a line.
    """

    entity: str
    label: str
    rgb: tuple[int, int, int] | None = None
    points: bool = False

    def style(self) -> rr.AsComponents:
        """The static archetype that names and colours the series."""
        colors = None if self.rgb is None else [self.rgb]
        if self.points:
            return rr.SeriesPoints(names=self.label, colors=colors, marker_sizes=2.5)
        return rr.SeriesLines(names=self.label, colors=colors, widths=2.0)


@dataclass(frozen=True)
class Plot:
    """A time-series view: a title with units (e.g. ``"distance per episode [m]"``), its series."""

    title: str
    series: tuple[Series, ...] = ()
    subtree: str | None = None
    """An entity path whose every ``Scalars`` descendant is drawn too (for series whose names are
    known only when they are logged, e.g. the return's terms)."""
    y_range: tuple[float, float] | None = None
    """A fixed range of the value axis (None: fitted to the data)."""
    legend: rrb.Corner2D | None = rrb.Corner2D.LeftTop
    """The legend's corner (None: no legend, for a plot its title names)."""

    def view(self) -> rrb.TimeSeriesView:
        contents = [f"+ /{s.entity}" for s in self.series]
        if self.subtree is not None:
            contents.append(f"+ /{self.subtree}/**")
        if not contents:
            raise InvalidInputError(f"plot {self.title!r} has no series")
        axis = None if self.y_range is None else rrb.ScalarAxis(range=self.y_range)
        legend = rrb.PlotLegend(visible=False)
        if self.legend is not None:
            legend = rrb.PlotLegend(corner=self.legend)
        return rrb.TimeSeriesView(
            origin="/", contents=contents, name=self.title, axis_y=axis, plot_legend=legend
        )


@dataclass(frozen=True)
class Tab:
    """A tab beside the joint angles under the stacked plots: one plot, a grid of them with
    ``columns`` columns (None: rerun's choice), or tabs of its own (``tabs``, e.g. a learner's
    figures by kind, so that each tab holds a few plots a person can read)."""

    name: str
    plots: tuple[Plot, ...] = ()
    columns: int | None = None
    tabs: tuple[Tab, ...] = ()
    """Tabs inside this one (then ``plots`` is empty)."""

    def __post_init__(self) -> None:
        if bool(self.plots) == bool(self.tabs):
            raise InvalidInputError(f"tab {self.name!r} needs either plots or tabs, not both")

    def every_plot(self) -> tuple[Plot, ...]:
        """Its plots and those of the tabs inside it."""
        return (*self.plots, *(p for t in self.tabs for p in t.every_plot()))

    def container(self) -> rrb.Container | rrb.View:
        if self.tabs:
            return rrb.Tabs(*(t.container() for t in self.tabs), name=self.name)
        if len(self.plots) == 1:
            return self.plots[0].view()
        return rrb.Grid(*(p.view() for p in self.plots), name=self.name, grid_columns=self.columns)


@dataclass(frozen=True)
class Layout:
    """What a recording opens with besides its 3D view."""

    plots: tuple[Plot, ...] = (Plot("per episode", subtree="metrics"),)
    """Views stacked beside the 3D view, top to bottom."""
    tabs: tuple[Tab, ...] = ()
    """Tabs under them (e.g. a grid of a learner's figures); the joint angles are the last."""
    timeline: str = TIMELINE_SIM_TIME
    """The timeline the time panel opens on (every plot is drawn against it)."""
    view_camera: str | None = None
    """The MuJoCo camera the 3D view opens from (None: rerun frames the scene)."""

    def series(self) -> list[Series]:
        """Every series of every plot (their styles are logged static, once)."""
        plots = [*self.plots, *(p for t in self.tabs for p in t.every_plot())]
        return [s for p in plots for s in p.series]


def blueprint(
    layout: Layout, eye: rrb.EyeControls3D | None, joints_window_s: float | None
) -> rrb.Blueprint:
    """The blueprint of ``layout``: the 3D view of ``world`` (three fifths of the width) from
    ``eye`` (None: rerun frames the scene), the plots beside it, and under them (as high as 2.2
    of them, room for two rows of plots at 900 px) the tabs and one with the joint angles
    (``joints/*``), which on ``sim_time`` shows ``joints_window_s`` [s]
    before the time cursor (None: everything); the other panels collapsed."""
    windows = None
    if joints_window_s is not None:
        cursor = rrb.TimeRangeBoundary.cursor_relative
        start, end = cursor(seconds=-joints_window_s), cursor(seconds=0.0)
        windows = [rrb.VisibleTimeRange(TIMELINE_SIM_TIME, start=start, end=end)]
    joints = rrb.TimeSeriesView(origin="joints", name="joint angles [rad]", time_ranges=windows)
    tabs = rrb.Tabs(*(t.container() for t in layout.tabs), joints)
    column: Sequence[rrb.Container | rrb.View] = [*(p.view() for p in layout.plots), tabs]
    shares = [1.0] * len(layout.plots) + [2.2 if layout.tabs else 1.0]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(
                origin="world",
                name="world",
                eye_controls=eye,
                background=VIEW_BACKGROUND_RGB,
                line_grid=rrb.LineGrid3D(visible=False),  # the ground is drawn; no grid
            ),
            rrb.Vertical(*column, row_shares=shares),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=layout.timeline, state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),  # the 3D view gets the room
        rrb.SelectionPanel(state="collapsed"),
    )
