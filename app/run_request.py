"""A run's definition: its events, the `Run` a worker simulates (and the player plays back),
and `new_run`, which validates a submission with the core into a Run and its storage row."""

from __future__ import annotations

import uuid
from collections.abc import Mapping
from dataclasses import asdict, dataclass, replace

import numpy as np

from app.disturbance_input import resolve_disturbance
from app.jobs import Job, JobEvent, check_source, resolve_runs
from app.limits import LogLimits
from app.playback import Pose
from app.storage import now_iso
from hilare_core.controller import ControllerParams
from hilare_core.controllers import Controller
from hilare_core.disturbance import DisturbanceProfile, validate_seed
from hilare_core.errors import require, require_finite
from hilare_core.maps import ObstacleMap
from hilare_core.results import SimulationResult
from hilare_core.robot import RobotSpec
from hilare_core.run_inputs import timeout_s
from hilare_core.scenario import parse_controller
from hilare_core.simulate import DEFAULT_VELOCITY_WINDOW_S, simulate

MIN_SPEED = 1.0
MAX_SPEED = 100.0
BATCH, REALTIME = "batch", "realtime"  # the worker pools


@dataclass(frozen=True)
class RunEvent(JobEvent):
    """A run's event; ``pose`` events carry the `Pose` and no record."""

    pose: Pose | None = None


@dataclass(eq=False)
class Run(Job):
    """An active run: its inputs and, for realtime runs, the playback clock."""

    realtime: bool = False
    speed: float = 1.0
    waypoints: np.ndarray = None  # type: ignore[assignment]
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    robot: RobotSpec = RobotSpec()
    params: ControllerParams = ControllerParams()
    velocity_window_s: float = DEFAULT_VELOCITY_WINDOW_S
    disturbance: DisturbanceProfile = DisturbanceProfile()
    seed: int = 0
    controller: Controller = Controller()
    paused: bool = False
    played_s: float = 0.0  # simulated time played before `anchor`
    anchor: float | None = None  # monotonic time the playback last started; None when held
    duration_s: float | None = None  # of the simulated run, once known
    result: SimulationResult | None = None  # the simulated run being played back

    def played(self, now: float) -> float:
        """Simulated seconds played at monotonic time `now`."""
        if self.anchor is None:
            return self.played_s
        return self.played_s + (now - self.anchor) * self.speed

    def hold(self, now: float) -> None:
        """Stop the playback clock where it is."""
        self.played_s = self.played(now)
        self.anchor = None

    def simulate(self, max_duration_s: float | None = None) -> SimulationResult:
        return simulate(
            self.waypoints,
            start_pose=self.start_pose,
            robot=self.robot,
            params=self.params,
            velocity_window_s=self.velocity_window_s,
            max_duration_s=max_duration_s,
            disturbance=self.disturbance,
            seed=self.seed,
            controller=self.controller,
        )


def merge_poses(last: RunEvent, new: RunEvent) -> RunEvent | None:
    """Two poses of one run waiting for delivery become the newer with both trails."""
    if not (last.pose and new.pose and last.job_id == new.job_id):
        return None
    trail = np.concatenate([last.pose.trail_xy_mm, new.pose.trail_xy_mm])
    true_trail = np.concatenate([last.pose.true_trail_xy_mm, new.pose.true_trail_xy_mm])
    return replace(new, pose=replace(new.pose, trail_xy_mm=trail, true_trail_xy_mm=true_trail))


def new_run(
    waypoints=None,
    *,
    preset: str | None = None,
    start_pose=None,
    params: Mapping[str, float] | None = None,
    velocity_window_s: float = DEFAULT_VELOCITY_WINDOW_S,
    realtime: bool = False,
    speed: float = 1.0,
    source: str = "api",
    disturbance=None,
    seed: int = 0,
    obstacle_map: ObstacleMap | None = None,
    controller=None,
    max_run_duration_s: float = 900.0,
    log_limits: LogLimits | None = None,
) -> tuple[Run, dict]:
    """A validated run and its storage row (status `queued`); InputError naming the field.

    Args:
        waypoints: (n, 2) waypoints [mm], or None with `preset`.
        preset: a preset name; its waypoints and (unless `start_pose` is given) start pose.
        start_pose: (x [mm], y [mm], θ [rad]); default waypoint 0 facing waypoint 1.
        params: controller and robot fields by name (`hilare simulate --set`).
        velocity_window_s: trailing window of the measured linear velocity [s].
        realtime: play back at `speed` × real time (1-100) instead of as fast as possible.
        source: "api" or "gui".
        disturbance: a profile name (`ideal`, `experiment`), a mapping of its fields or a
            DisturbanceProfile (`app.disturbance_input`); None is `ideal`.
        seed: the run's seed, an int in [0, 2^63 - 1].
        obstacle_map: the platform the run is on, kept with the record (its scenario and
            MCAP log show it; the simulation does not use it).
        controller: the control law: a name or {"name": law, parameter: value, ...};
            None is Kanayama's.
        max_run_duration_s: the server's longest run [s]; log_limits: its row cap and log quota
            (InsufficientStorage, 507, when the run's logs could pass it).
    """
    check_source(source)
    law = Controller() if controller is None else parse_controller(controller, "controller")
    profile = resolve_disturbance(disturbance)
    seed = validate_seed(seed)
    speed = require_finite("speed", speed)
    require(
        MIN_SPEED <= speed <= MAX_SPEED,
        "speed",
        f"must be between {MIN_SPEED:g} and {MAX_SPEED:g} (× real time), got {speed:g}",
    )
    points, pose, robot, ctrl, window_s = resolve_runs(
        waypoints, preset, start_pose, params, velocity_window_s, max_run_duration_s
    )
    if log_limits is not None:
        log_limits.check(timeout_s(points, pose, ctrl.v_r_mm_s), robot.dt_s)
    run = Run(
        id=str(uuid.uuid4()),
        pool=REALTIME if realtime else BATCH,
        realtime=bool(realtime),
        speed=speed,
        waypoints=points,
        start_pose=pose,
        robot=robot,
        params=ctrl,
        velocity_window_s=window_s,
        disturbance=profile,
        seed=seed,
        controller=law,
    )
    row = {
        "id": run.id,
        "created_at": now_iso(),
        "source": source,
        "realtime": run.realtime,
        "speed": speed,
        "preset": preset,
        "waypoints": points.tolist(),
        "start_pose": list(pose),
        "params": {**asdict(ctrl), **asdict(robot)},
        "velocity_window_s": window_s,
        "disturbance": asdict(profile),
        "seed": seed,
        "map": None if obstacle_map is None else obstacle_map.as_dict(),
        "controller": {"name": law.name, **law.values},
    }
    return run, row
