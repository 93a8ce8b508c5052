"""The re-simulation worker: replays the recorded town run in libsumo and branches it at each sample.

It runs in a process of its own (spawned, never importing torch: libsumo is one simulation per process, and
forking a process that runs torch's thread pools is unsafe). One replay serves every query of a batch:
queries are taken in time order, and at each one the process forks; the child applies the edits, simulates
the horizon, converts the futures and sends them back through a pipe, and the parent replays on. A fork
copies the simulation exactly, which SUMO's own state files do not (see xhgp/synth/resim_bundle.py).

Every frame is rounded as SUMO's FCD output writes it (2 decimals) and converted as the export converts it
(`body_along_path` for vehicles, on the stretch of their path the horizon needs, which gives the same
result as the whole path; `smooth_jumps` for pedestrians), so an unedited branch reproduces the dataset's
annotations.
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import pickle
import signal
from collections import deque
from dataclasses import dataclass, field
from types import ModuleType

import numpy as np

from xhgp.constants import FUTURE_FRAMES
from xhgp.resim.world_edits import InsertPerson, InsertVehicle, RemoveAgent, WorldEdit
from xhgp.synth.agent_types import BY_SUMO_ID
from xhgp.synth.simulate import PEDESTRIAN_MAX_SPEED, STEP_S, body_along_path, smooth_jumps

FUTURE_STEPS = FUTURE_FRAMES
FCD_DECIMALS = 2
ROUTE_AHEAD_M = 300.0  # an inserted moving vehicle's route: its lane's continuation for this far
PLACEMENT_TOLERANCE_M = 1.0  # an inserted vehicle further than this from where it was asked for is refused
FOOTWAY_TOLERANCE_M = 4.0  # a pedestrian: crossings are 4 m wide, SUMO puts walkers on stripes across them
WAIT_S = 10.0  # a standing pedestrian waits longer than the horizon
ARRIVAL_MARGIN_M = 0.3  # an inserted walker walks to this near its footway's or crossing's end (and leaves)
MIN_MOVING_SPEED = 0.1  # m/s: the top speed given to an inserted moving vehicle declared slower than this
TRIM_EVERY = 20  # replay steps between trims of the recorded frames
TRIM_MARGIN = 2  # frames kept before the first one a conversion reads: one a horizon can add, one spare

# libsumo's variable ids (libsumo.constants): position, angle, speed, type
_POSITION, _ANGLE, _SPEED, _TYPE = 0x42, 0x43, 0x40, 0x4F


@dataclass(frozen=True)
class ResimQuery:
    """Branch the replay after simulation step `step` (the sample's time) and apply `edits` there; the
    answer holds every agent's future, or those within `radius_m` of `near` at the sample's time (an agent
    that appears later, an inserted one say: where it first appears), or only `agents` of those."""

    key: str
    step: int
    edits: tuple[WorldEdit, ...] = ()
    near: tuple[float, float] | None = None  # only agents within radius_m of this map point (None: all)
    radius_m: float = 120.0
    agents: tuple[str, ...] | None = None  # only these SUMO agents (None: every one)


@dataclass(frozen=True)
class AgentFuture:
    """One agent over the FUTURE_STEPS steps after the sample, as the dataset would have annotated it.

    xy: [12, 2] box centre, map frame, metres (NaN where the agent is not in the simulation);
    yaw: [12] radians; speed: [12] m/s; vtype: SUMO vType id."""

    vtype: str
    xy: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray


@dataclass(frozen=True)
class SimulatedFuture:
    """What the simulation did after a query's sample: every agent's future keyed by SUMO id, or `refused`
    saying why the edits could not be applied (then `agents` is empty)."""

    key: str
    step: int
    agents: dict[str, AgentFuture] = field(default_factory=dict)
    refused: str | None = None


class _Recorder:
    """The FCD frames of every agent in the simulation that a conversion can still read: {id: [(step, x, y,
    angle, speed)]} (`trim` drops the older ones), and each agent's vType.

    `only`: record just these agents and those that enter later, of `named` if set (a branch's: the agents
    its query asks for)."""

    def __init__(self, sumo: ModuleType) -> None:
        self.sumo = sumo
        self.frames: dict[str, list[tuple[int, float, float, float, float]]] = {}
        self.vtype: dict[str, str] = {}
        self.persons: set[str] = set()
        self.only: set[str] | None = None
        self.named: set[str] | None = None
        self.arrived: set[str] = set()  # since the last trim

    def watch(self) -> None:
        s = self.sumo
        for vid in s.simulation.getDepartedIDList():
            s.vehicle.subscribe(vid, [_POSITION, _ANGLE, _SPEED, _TYPE])
            self._entered(vid)
        for pid in s.simulation.getDepartedPersonIDList():
            s.person.subscribe(pid, [_POSITION, _ANGLE, _SPEED, _TYPE])
            self.persons.add(pid)
            self._entered(pid)
        self.arrived.update(s.simulation.getArrivedIDList())
        self.arrived.update(s.simulation.getArrivedPersonIDList())

    def _entered(self, aid: str) -> None:
        if self.only is not None and (self.named is None or aid in self.named):
            self.only.add(aid)

    def collect(self, step: int) -> None:
        self.watch()
        r = FCD_DECIMALS
        only = self.only
        for results in (
            self.sumo.vehicle.getAllSubscriptionResults(),
            self.sumo.person.getAllSubscriptionResults(),
        ):
            for aid, v in results.items():
                if only is not None and aid not in only:
                    continue
                x, y = v[_POSITION][:2]
                self.frames.setdefault(aid, []).append(
                    (step, round(x, r), round(y, r), round(v[_ANGLE], r), round(v[_SPEED], r))
                )
                if aid not in self.vtype:
                    self.vtype[aid] = v[_TYPE].split("@", 1)[0]  # car@slow: a vehicle's own copy of car

    def trim(self, step: int) -> None:
        """Drop the frames no conversion of a horizon starting after `step` reads (`_needed`) and those of
        agents that arrived (a SUMO id never comes back): the same frames reach `_convert`, so answers do not
        change, and a fork copies less."""
        for aid in self.arrived:
            self.frames.pop(aid, None)
        self.arrived.clear()
        for aid, frames in self.frames.items():
            unread = _needed(frames, step + 1, BY_SUMO_ID[self.vtype[aid]].length, aid in self.persons)
            if unread > TRIM_MARGIN:  # a horizon's first frame can shorten the tail a vehicle reads by one
                del frames[: unread - TRIM_MARGIN]


def completed_step(sumo: ModuleType) -> int:
    """The last step whose positions the simulation holds (FCD time = step * 0.5 s)."""
    return round(sumo.simulation.getTime() / STEP_S) - 1


def _route_ahead(sumo: ModuleType, lane_id: str) -> list[str]:
    """The normal edges from `lane_id` on (its own edge first unless it is a junction's internal lane),
    following straight-on links first, for ROUTE_AHEAD_M metres."""
    edges, lane, length = [], lane_id, 0.0
    if not lane.startswith(":"):
        edges.append(sumo.lane.getEdgeID(lane))
    while length < ROUTE_AHEAD_M:
        links = sumo.lane.getLinks(lane)
        if not links:
            break
        link = next((k for k in links if k[6] == "s"), links[0])
        lane = link[0]
        if lane.startswith(":"):
            continue
        edge = sumo.lane.getEdgeID(lane)
        if edge in edges:
            break
        edges.append(edge)
        length += sumo.lane.getLength(lane)
    return edges


def _entry_edge(sumo: ModuleType, internal_lane: str) -> str | None:
    """The normal edge whose connection runs through a junction's internal lane."""
    for lane in sumo.lane.getIDList():
        if lane.startswith(":"):
            continue
        for link in sumo.lane.getLinks(lane):
            via = link[4]
            while via:
                if via == internal_lane:
                    return sumo.lane.getEdgeID(lane)
                nxt = sumo.lane.getLinks(
                    via
                )  # an internal lane's link: (next normal lane, ..., via: next internal)
                via = nxt[0][4] if nxt else ""
    return None


def _front(edit: InsertVehicle) -> tuple[float, float]:
    """Where SUMO puts a vehicle: its front bumper, half its length ahead of the box centre."""
    half = 0.5 * BY_SUMO_ID[edit.vtype].length
    return edit.xy[0] + half * math.cos(edit.yaw), edit.xy[1] + half * math.sin(edit.yaw)


def _insert(sumo: ModuleType, edit: InsertVehicle) -> str | None:
    """Add the vehicle where it was asked for (inserted there at the next step, junctions included); None,
    or why SUMO cannot put it there.

    A stopped vehicle is mapped by SUMO onto the lane that best fits its position and heading (moveToXY,
    keepRoute=2). A moving one needs a route: from the lane under its centre on, straight on where it can."""
    kind = BY_SUMO_ID[edit.vtype]
    try:
        edge, pos, lane_index = sumo.simulation.convertRoad(edit.xy[0], edit.xy[1], False, kind.vclass)
    except Exception as exc:  # libsumo.TraCIException: no lane for that class near the point
        return f"no {kind.vclass} lane under {edit.sumo_id} ({exc})"
    if math.dist(sumo.simulation.convert2D(edge, pos, lane_index), edit.xy) > PLACEMENT_TOLERANCE_M:
        return f"{edit.sumo_id} is more than {PLACEMENT_TOLERANCE_M:g} m from the nearest {kind.vclass} lane"
    lane_id = f"{edge}_{lane_index}"
    edges = _route_ahead(sumo, lane_id)
    if edge.startswith(":"):
        entry = _entry_edge(sumo, lane_id)
        edges = [entry, *edges] if entry else edges
    if not edges:
        return f"no route continues from the lane under {edit.sumo_id}"
    if not edit.stopped:
        lane_yaw = math.radians(90.0 - sumo.lane.getAngle(lane_id, pos))
        if abs(math.remainder(lane_yaw - edit.yaw, 2 * math.pi)) > math.radians(45):
            return f"{edit.sumo_id} faces against the lane under it, so SUMO cannot drive it"
    route = f"xhgp-route-{edit.sumo_id}"
    sumo.route.add(route, edges)
    speed = 0.0 if edit.stopped else edit.speed
    sumo.vehicle.add(edit.sumo_id, route, typeID=edit.vtype, depart="now", departSpeed=f"{speed:.3f}")
    front = _front(edit)
    sumo.vehicle.moveToXY(
        edit.sumo_id,
        "",
        -1,
        front[0],
        front[1],
        90.0 - math.degrees(edit.yaw),
        keepRoute=2 if edit.stopped else 1,
    )
    if edit.stopped:
        sumo.vehicle.setSpeedMode(edit.sumo_id, 0)
        sumo.vehicle.setSpeed(edit.sumo_id, 0.0)
    else:  # its declared speed is its top speed: it still brakes for what is ahead, never speeds up past it
        sumo.vehicle.setMaxSpeed(edit.sumo_id, max(speed, MIN_MOVING_SPEED))
    return None


def _insert_person(sumo: ModuleType, edit: InsertPerson) -> str | None:
    """Add the pedestrian on the footway or crossing under it; None, or why SUMO cannot put it there."""
    try:
        edge, pos, lane_index = sumo.simulation.convertRoad(edit.xy[0], edit.xy[1], False, "pedestrian")
    except Exception as exc:  # libsumo.TraCIException
        return f"no footway or crossing under {edit.sumo_id} ({exc})"
    if math.dist(sumo.simulation.convert2D(edge, pos, lane_index), edit.xy) > FOOTWAY_TOLERANCE_M:
        return f"{edit.sumo_id} is more than {FOOTWAY_TOLERANCE_M:g} m from a footway or crossing"
    lane_id = f"{edge}_{lane_index}"
    sumo.person.add(edit.sumo_id, edge, pos, depart=-3, typeID="ped")  # -3: now
    if edit.stopped:
        sumo.person.appendWaitingStage(edit.sumo_id, WAIT_S)
    else:
        lane_yaw = math.radians(90.0 - sumo.lane.getAngle(lane_id, pos))
        forward = abs(math.remainder(lane_yaw - edit.yaw, 2 * math.pi)) <= math.pi / 2
        end = (
            sumo.lane.getLength(lane_id) - ARRIVAL_MARGIN_M if forward else ARRIVAL_MARGIN_M
        )  # 0 reads as unset
        sumo.person.appendWalkingStage(edit.sumo_id, [edge], end, speed=max(edit.speed, 0.1))
    return None


def _apply(sumo: ModuleType, edits: tuple[WorldEdit, ...], persons: set[str]) -> str | None:
    vehicles = set(sumo.vehicle.getIDList())
    people = set(sumo.person.getIDList())
    for edit in edits:
        if isinstance(edit, RemoveAgent):
            if edit.sumo_id in vehicles:  # a subscription outliving its vehicle fails the next step
                sumo.vehicle.unsubscribe(edit.sumo_id)
                sumo.vehicle.remove(edit.sumo_id)
            elif edit.sumo_id in people:
                sumo.person.unsubscribe(edit.sumo_id)
                sumo.person.remove(edit.sumo_id)
            else:
                return f"{edit.sumo_id} is not in the simulation at the sample's time"
        elif isinstance(edit, InsertVehicle):
            why = _insert(sumo, edit)
            if why:
                return why
        elif isinstance(edit, InsertPerson):
            why = _insert_person(sumo, edit)
            if why:
                return why
    return None


PEDESTRIAN_TAIL = 40  # frames before the horizon that smoothing can reach (its windows span up to 17)


def _tail(frames: list[tuple], first_future: int, length: float) -> list[tuple]:
    """The frames a vehicle's conversion needs: from the last frame whose bumper path to the horizon's start
    is longer than the vehicle (its rear is interpolated there), or all of them. The result for the horizon's
    frames is the same as with the whole track (up to float rounding of the arc length)."""
    start = next((i for i in range(len(frames) - 1, -1, -1) if frames[i][0] < first_future), -1) + 1
    chunk = 32
    while True:
        lo = max(start - chunk, 0)
        xy = np.asarray([f[1:3] for f in frames[lo : start + 1]], dtype=np.float64)
        back = np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1)[::-1])  # arc from the horizon back
        reach = np.flatnonzero(back > length + 1.0)
        if len(reach):
            return frames[max(start - 2 - int(reach[0]), 0) :]  # one frame before the one it needs
        if lo == 0:
            return frames
        chunk *= 4


def _horizon_start(frames: list[tuple], first_future: int) -> int:
    """The index of the first frame at or after step `first_future` (len(frames) if none)."""
    i = len(frames)
    while i > 0 and frames[i - 1][0] >= first_future:
        i -= 1
    return i


def _needed(frames: list[tuple], first_future: int, length: float, pedestrian: bool) -> int:
    """How many leading frames a conversion of a horizon starting at `first_future` (or later) does not read."""
    if pedestrian:
        return max(_horizon_start(frames, first_future) - PEDESTRIAN_TAIL, 0)
    return len(frames) - len(_tail(frames, first_future, length))


def _convert(frames: list[tuple], vtype: str, steps: range, pedestrian: bool) -> AgentFuture:
    """An agent's horizon frames converted as the export converts its track (simulate.read_tracks)."""
    length = BY_SUMO_ID[vtype].length
    used = frames[_needed(frames, steps[0], length, pedestrian) :]
    arr = np.asarray(used, dtype=np.float64)
    yaw = np.radians(90.0 - arr[:, 3])
    if pedestrian:
        xy = smooth_jumps(arr[:, 1:3], PEDESTRIAN_MAX_SPEED * STEP_S)
    else:  # from a tail, the first frame's yaw only places rears the horizon never reaches
        xy, yaw = body_along_path(arr[:, 1:3], float(yaw[0]), length)
    out_xy = np.full((len(steps), 2), np.nan)
    out_yaw = np.full(len(steps), np.nan)
    out_speed = np.full(len(steps), np.nan)
    index = {int(s): i for i, s in enumerate(arr[:, 0])}
    for k, step in enumerate(steps):
        i = index.get(step)
        if i is not None:
            out_xy[k], out_yaw[k], out_speed[k] = xy[i], yaw[i], arr[i, 4]
    return AgentFuture(vtype, out_xy, out_yaw, out_speed)


def _near(frames: list[tuple], query: ResimQuery) -> bool:
    """Whether an agent is within the query's radius at the sample's time (or first seen after it)."""
    if query.near is None:
        return True
    here = next((f for f in reversed(frames) if f[0] <= query.step), frames[0])
    return math.dist(here[1:3], query.near) <= query.radius_m


def _unsubscribe_all_but(sumo: ModuleType, kept: set[str]) -> None:
    """Stop SUMO reporting the agents not in `kept` (a third of a branch's time otherwise); a subscription
    only reads, so the simulation goes on exactly as before."""
    for vid in sumo.vehicle.getIDList():
        if vid not in kept:
            sumo.vehicle.unsubscribe(vid)
    for pid in sumo.person.getIDList():
        if pid not in kept:
            sumo.person.unsubscribe(pid)


def _branch(sumo: ModuleType, recorder: _Recorder, query: ResimQuery) -> SimulatedFuture:
    """In the forked child: edit, simulate the horizon, convert."""
    if query.near is not None or query.agents is not None:  # only the agents asked for need their frames
        inserted = {e.sumo_id for e in query.edits if isinstance(e, (InsertVehicle, InsertPerson))}
        recorder.named = None if query.agents is None else set(query.agents) | inserted  # checked below
        candidates = recorder.frames if recorder.named is None else recorder.named & recorder.frames.keys()
        recorder.only = {aid for aid in candidates if _near(recorder.frames[aid], query)}
    refused = _apply(sumo, query.edits, recorder.persons)
    if refused:
        return SimulatedFuture(query.key, query.step, refused=refused)
    if recorder.only is not None:
        _unsubscribe_all_but(sumo, recorder.only)
    steps = range(query.step + 1, query.step + 1 + FUTURE_STEPS)
    for step in steps:
        sumo.simulationStep()
        recorder.collect(step)
    for edit in query.edits:
        if isinstance(edit, (InsertVehicle, InsertPerson)):
            first = recorder.frames.get(edit.sumo_id, [(None, math.nan, math.nan)])[0]
            vehicle = isinstance(edit, InsertVehicle)
            where, tolerance = (
                (_front(edit), PLACEMENT_TOLERANCE_M) if vehicle else (edit.xy, FOOTWAY_TOLERANCE_M)
            )
            if first[0] != query.step + 1:
                return SimulatedFuture(
                    query.key, query.step, refused=f"SUMO did not insert {edit.sumo_id} at once"
                )
            off = math.dist(first[1:3], where)
            if not off <= tolerance:
                return SimulatedFuture(
                    query.key,
                    query.step,
                    refused=f"SUMO put {edit.sumo_id} {off:.2f} m from where it was asked for (at most {tolerance:g} m)",
                )
    agents = {}
    for aid in recorder.frames if recorder.only is None else recorder.only:
        frames = recorder.frames.get(aid)
        if not frames or frames[-1][0] < steps[0] or not _near(frames, query):
            continue
        agents[aid] = _convert(frames, recorder.vtype[aid], steps, aid in recorder.persons)
    return SimulatedFuture(query.key, query.step, agents)


class ReplayFailed(RuntimeError):
    """The worker could not replay the recording (its message says why)."""


class _Replay:
    """The worker's one libsumo simulation, kept between batches: a batch whose samples all lie at or after
    where the replay stands continues it; an earlier sample (or other options) starts it again."""

    def __init__(self) -> None:
        self.options: list[str] | None = None
        self.sumo = None
        self.recorder: _Recorder | None = None

    def at(self, options: list[str], step: int):
        """The simulation, standing at or before `step` (started again if it is past it)."""
        if self.sumo is None or options != self.options or completed_step(self.sumo) > step:
            self.close()
            os.environ.setdefault("LIBSUMO_AS_TRACI", "quiet")  # libsumo's import-time pyarrow version notice
            import libsumo

            try:
                libsumo.start(["sumo", *options])
            except Exception as exc:  # libsumo's TraCIException does not cross the process boundary intact
                message = exc.getString() if hasattr(exc, "getString") else str(exc)
                raise ReplayFailed(f"SUMO cannot load the recording's inputs: {message}") from None
            self.options, self.sumo, self.recorder = list(options), libsumo, _Recorder(libsumo)
        return self.sumo

    def advance(self, step: int) -> None:
        while completed_step(self.sumo) < step:
            self.sumo.simulationStep()
            done = completed_step(self.sumo)
            self.recorder.collect(done)
            if done % TRIM_EVERY == 0:
                self.recorder.trim(done)

    def close(self) -> None:
        if self.sumo is not None:
            self.sumo.close()
        self.sumo = self.recorder = None


_REPLAY = _Replay()


def advance_to(options: list[str], step: int) -> int:
    """Replay up to simulation step `step` and stop there, so that a later batch whose first sample is at
    `step` branches at once (a warm-up started before the queries are known); returns the step reached."""
    _REPLAY.at(options, step)
    try:
        _REPLAY.advance(step)
    except BaseException:
        _REPLAY.close()
        raise
    return completed_step(_REPLAY.sumo)


def run_batch(options: list[str], queries: list[ResimQuery], branches: int = 1) -> list[SimulatedFuture]:
    """Answer every query (in the order given) from one replay, continued from the last batch's where it
    can be (see _Replay); up to `branches` forked branches simulate at once while the replay goes on."""
    if not queries:
        return []
    order = sorted(range(len(queries)), key=lambda i: queries[i].step)
    sumo = _REPLAY.at(options, queries[order[0]].step)
    answers: dict[int, SimulatedFuture] = {}
    running: deque[tuple[int, _Branch]] = deque()
    try:
        for i in order:
            _REPLAY.advance(queries[i].step)
            if len(running) >= max(branches, 1):
                j, branch = running.popleft()
                answers[j] = branch.answer()
            running.append((i, _Branch(sumo, _REPLAY.recorder, queries[i])))
        while running:
            j, branch = running.popleft()
            answers[j] = branch.answer()
    except BaseException:
        for _, branch in running:
            branch.kill()
        _REPLAY.close()  # a replay that failed half-way is not continued
        raise
    return [answers[i] for i in range(len(queries))]


class _Branch:
    """One query simulated in a forked child of the replay; `answer` waits for it."""

    def __init__(self, sumo: ModuleType, recorder: _Recorder, query: ResimQuery) -> None:
        self.query = query
        read_end, write_end = os.pipe()
        self.pid = os.fork()
        if self.pid == 0:  # the child: everything it does dies with it
            gc.disable()  # a collection would touch, and so copy, the pages of the parent's objects
            os.close(read_end)
            try:
                payload = pickle.dumps(_branch(sumo, recorder, query))
            except BaseException as exc:  # reported to the parent, never raised in a fork
                message = (
                    exc.getString() if hasattr(exc, "getString") else str(exc)
                )  # libsumo's TraCIException
                refused = f"SUMO: {message or type(exc).__name__}"
                payload = pickle.dumps(SimulatedFuture(query.key, query.step, refused=refused))
            with os.fdopen(write_end, "wb") as out:
                out.write(payload)
            os._exit(0)
        os.close(write_end)
        self.read_end = read_end

    def answer(self) -> SimulatedFuture:
        """The child's answer; a child that died gives a refused one (the replay goes on)."""
        with os.fdopen(self.read_end, "rb") as inp:
            data = inp.read()
        _, status = os.waitpid(self.pid, 0)
        if data:
            return pickle.loads(data)
        why = (
            f"signal {os.WTERMSIG(status)}"
            if os.WIFSIGNALED(status)
            else f"exit status {os.waitstatus_to_exitcode(status)}"
        )
        return SimulatedFuture(
            self.query.key, self.query.step, refused=f"SUMO crashed while simulating this edit ({why})"
        )

    def kill(self) -> None:
        """Stop the child and reap it."""
        os.close(self.read_end)
        with contextlib.suppress(ProcessLookupError):
            os.kill(self.pid, signal.SIGKILL)
        os.waitpid(self.pid, 0)


def _forked(sumo: ModuleType, recorder: _Recorder, query: ResimQuery) -> SimulatedFuture:
    """One query's answer from a forked branch."""
    return _Branch(sumo, recorder, query).answer()
