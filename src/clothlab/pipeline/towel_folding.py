"""Alignment and the two folds of seed 003's pipeline on the simulator (seed
``003_6657a2c65b0f0622.txt``, "Folding" and Figure 1.9-1.16).

- ``align``: four of the keypoint detector's corners give the towel's pose (of up to eight
  detections, the four whose quadrilateral the towel's outline follows and fills, or a
  rectangle completed from three,
  :func:`~clothlab.pipeline.towel_corners.framed_rectangle`); while it is turned more than
  :attr:`FoldConfig.max_turn` or off-centre by more than :attr:`FoldConfig.max_offset`, a
  short edge's two corners are grasped, lifted and the
  towel is laid down again, centred and straight (the seed's repeated alignment). A
  lay-down can still end off centre (the towel hangs crooked, or lands a little short of its
  length), so each repeat moves the lay-down by how far off the last one ended. A towel
  whose fourth corner is only inferred (folded under) is lifted once by its other short
  edge, so that the corner hangs open; one whose cloth the top camera sees covers less than
  it showed hanging open from the lift (:attr:`FoldConfig.relay_below`) is lifted again too,
  by the other short edge than the last lift's. A simulation that diverges in a lift ends
  the trial (``other``).
- ``fold_1``: orthogonal to the long edges. The corners of one short edge are grasped 1 cm
  inside (the seed slides its grasps under the edges) and carried over the line halfway
  along the long edges by a dual-arm fold arc (:func:`clothlab.primitives.fold_arc`: the
  grasps rotated about the fold line, ending 4 cm higher, the distance between the grippers
  constant), lowered onto the stack and released.
- ``reposition``: the corners of the folded stack are detected again. The seed drags the
  towel to the centre and turns it by 60 and 30 degrees here to keep its arms in reach;
  floating grippers need none of that, but fold 1 drags the lower layer a few centimetres,
  so fold 2 is planned on the stack as it lies. Grippers that do not reach all of fold 2's
  arc (the arms, :mod:`clothlab.pipeline.towel_arms`) turn the stack a quarter about its
  centre while dragging it to the table's centre, and fold 2 is planned on it turned. Each
  fold halves the towel the way the grippers reach (:meth:`Folding._halving`).
- ``fold_2``: orthogonal to the first, both layers grasped.

An aligned towel that still lies folded (coverage below :attr:`FoldConfig.min_unfolded`,
judged from the simulator's state) ends the trial (``other``) before it is folded. A fold
fails (``other``) if it does not roughly halve the covered area (coverage after it
off from half the coverage before by more than :attr:`FoldConfig.halving_tolerance`).
"""

from __future__ import annotations

import math

import numpy as np

from clothlab.metrics import rectangularity
from clothlab.perception.keypoints import KeypointDetector
from clothlab.pipeline.towel import Outcome
from clothlab.pipeline.towel_configs import FoldConfig
from clothlab.pipeline.towel_corners import (
    framed_rectangle,
    halving_fold,
    order_corners,
    towel_turn,
)
from clothlab.pipeline.towel_motions import lay_down, release_both, turn_path
from clothlab.pipeline.towel_scene import HANG_XY, REGRASP_REACH, TowelCell
from clothlab.pipeline.towel_views import corner_detections
from clothlab.primitives.fold_arcs import arc_duration, fold_arc, fold_retreat
from clothlab.render import Camera, Renderer

#: Largest correction of the alignment's lay-down [m] (per axis): corners detected far out of
#: place must not throw the towel off the table.
MAX_SHIFT = 0.2
#: Duration of the drag and turn of a folded stack between the folds [s].
TURN_SECONDS = 4.0


class Folding:
    """The alignment and folding stages on one :class:`TowelCell`."""

    def __init__(
        self,
        cell: TowelCell,
        detector: KeypointDetector | None,
        config: FoldConfig | None = None,
        max_alignments: int = 4,
    ):
        self.cell = cell
        self.detector = detector
        self.config = config or FoldConfig()
        self.max_alignments = max_alignments  # as :func:`clothlab.pipeline.towel.run_pipeline`
        self._alignments = 0  # align calls that found four corners
        self._opened = False  # whether an alignment lifted the towel to open a folded corner
        #: [m^2] The towel's area as the robot saw it hanging open from the lift (span times
        #: depth, :attr:`clothlab.pipeline.unfold_ir.Unfolding.hung_area`), if known.
        self.hung_area: float | None = None
        self._seen_area: float | None = None  # [m^2] the cloth the top camera saw last
        self.corners: np.ndarray | None = None  # the flat towel's, before fold 1
        self.stack: np.ndarray | None = None  # the stack's, before fold 2
        self._fold_2_axis: np.ndarray | None = None  # fold 2 halves the stack along it
        self._relaid = False  # whether the towel lies as an alignment laid it down
        self._shift = np.zeros(2)  # of the alignment's lay-down [m]
        self._last_lifted: np.ndarray | None = None  # [m] (x, y) where the last lift's edge lies
        # The corner of self.corners / self.stack that completes a rectangle of three.
        self._corners_inferred: np.ndarray | None = None
        self._stack_inferred: np.ndarray | None = None

    def _corners(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The four corners (:func:`order_corners`), or ``None``, and the one of them that
        completes a rectangle of three detections (``None`` if all four were detected)."""
        config = self.config
        found = corner_detections(
            self.cell, self.detector, config.corner_threshold, config.corner_candidates
        )
        self._seen_area = float(np.count_nonzero(found.cloth)) / found.pixels_per_metre**2
        framed = framed_rectangle(found, config.inferred_weight)
        if framed is None:
            return None, None
        return order_corners(framed[0]), framed[1]

    def _reaches(self, grasps: np.ndarray, inferred: np.ndarray | None) -> tuple[float, float]:
        """How far each grasp at ``grasps`` (2, 2) [m] looks for cloth when it closes on
        nothing: farther at a corner that only completes the rectangle."""
        if inferred is None:
            return (REGRASP_REACH, REGRASP_REACH)
        near = np.linalg.norm(grasps - inferred, axis=1) < 1e-9
        reach = self.config.inferred_reach
        return tuple(reach if at else REGRASP_REACH for at in near)

    def align(self) -> Outcome:
        corners, inferred = self._corners()
        if corners is None:
            return Outcome(False, "keypoint_miss", detail={"reason": "fewer than 4 corners"})
        self._alignments += 1
        turn = towel_turn(corners, self.config.square_ratio)
        off_centre = corners.mean(axis=0) - np.asarray(HANG_XY)
        offset = float(np.linalg.norm(off_centre))
        detail = {"turn_deg": math.degrees(turn), "offset": offset}
        aligned = turn <= self.config.max_turn and offset <= self.config.max_offset
        # Seen from above it covers less than it showed hanging open: it lies folded, and is
        # lifted again (not as the last attempt).
        seen_over_hung = None
        if self.hung_area and self._seen_area is not None:
            seen_over_hung = detail["seen_over_hung"] = self._seen_area / self.hung_area
        lies_folded = seen_over_hung is not None and seen_over_hung < self.config.relay_below
        # A corner only inferred is folded under (or detected out of place), and a fold's
        # grasp there closes on nothing: lifted by the other short edge it hangs open. Once
        # (a lift for a misaligned towel does not count), and not as the last attempt, which
        # must leave the towel aligned.
        last = self._alignments >= self.max_alignments
        opening = inferred is not None and not self._opened and not last
        if aligned and not opening and (not lies_folded or last):
            coverage = self.cell.coverage()
            if coverage < self.config.min_unfolded:
                # Judged from the simulator's state, as a jury would see it: folding a towel
                # that still lies folded is no success, however well the folds halve it.
                reason = f"the towel lies folded ({coverage:.2f} < {self.config.min_unfolded})"
                return Outcome(False, "other", coverage, detail={**detail, "reason": reason})
            self.corners, self._corners_inferred = corners, inferred
            return Outcome(True, coverage=coverage, detail=detail)
        detail["relaid_for"] = (
            "misaligned" if not aligned else "a corner folded under" if opening else "folded"
        )
        self._opened = self._opened or (aligned and opening)
        if self._relaid:
            # A lay-down that ended off centre tends to do so again: the next one corrects.
            self._shift = np.clip(self._shift - off_centre, -MAX_SHIFT, MAX_SHIFT)
        self._relaid = True
        # Lift by a short edge and lay the towel down again, centred and straight: the one
        # without the inferred corner, if one is; a towel that lies folded after a lift, by
        # the other short edge than that lift's (lifted by the same edge, it tends to land
        # folded the same way again).
        edge = corners[:2]
        if inferred is not None and np.min(np.linalg.norm(edge - inferred, axis=1)) < 1e-9:
            edge = corners[2:]
        elif detail["relaid_for"] == "folded" and self._last_lifted is not None:
            apart = [
                np.linalg.norm(e.mean(axis=0) - self._last_lifted)
                for e in (corners[:2], corners[2:])
            ]
            edge = corners[:2] if apart[0] >= apart[1] else corners[2:]
        reaches = self._reaches(edge, inferred)
        grasped = self.cell.grasp_pair(edge, self.config.grasp_inset, reaches=reaches)
        if min(grasped) == 0:
            return Outcome(False, "grip_lost", detail={**detail, "grasped": grasped})
        # The towel's length as detected (its longest side), not as made: lifted by a short
        # edge it hangs about that far.
        length = max(float(np.linalg.norm(corners[k] - corners[k - 1])) for k in range(4))
        height = min(self.cell.hang_height, length + 0.25)
        span = 0.9 * float(np.linalg.norm(edge[0] - edge[1]))  # then stretched taut
        lay_down(
            self.cell, span, height, self._shift, stretch=True, swing_amplitude=self.config.swing
        )
        ends = release_both(self.cell)
        if self.cell.diverged:
            reason = f"simulation diverged: {self.cell.sim.divergence_reasons[0]}"
            return Outcome(False, "other", detail={**detail, "reason": reason})
        held = [self.cell.positions[e, :2].mean(axis=0) for e in ends if len(e)]
        self._last_lifted = np.mean(held, axis=0) if held else None
        detail["shift"] = self._shift.tolist()
        return Outcome(True, coverage=self.cell.coverage(), done=False, detail=detail)

    def _inset(self, grasps: np.ndarray, line: tuple) -> np.ndarray:
        """Grasp points inside the corners ``grasps`` (2, 2) [m], towards the fold line's
        middle."""
        middle = 0.5 * (line[0] + line[1])
        toward = middle - grasps
        toward /= np.linalg.norm(toward, axis=1, keepdims=True)
        return grasps + self.config.grasp_inset * toward

    def _halving(self, corners: np.ndarray, axes: list[np.ndarray]) -> tuple[np.ndarray, tuple]:
        """The fold that halves ``corners`` along the first of ``axes``
        (:func:`halving_fold`), unless the grippers reach more of the arc of another: along
        an axis the other way, or along the next axis either way (the arms: a far edge can
        lie out of their reach where the near one lies within). Floating grippers reach
        every arc, so they take the first."""
        best, best_share = None, -1.0
        for axis in axes:
            for sign in (1.0, -1.0):
                plan = halving_fold(corners, sign * np.asarray(axis, dtype=float))
                share = self.cell.reach_share(self._planned_arc(*plan))
                if share >= 1.0:
                    return plan
                if share > best_share:
                    best, best_share = plan, share
        return best

    def _fold_line(self, line: tuple) -> tuple[np.ndarray, np.ndarray]:
        """A point of the fold ``line`` at the height of the cloth's surface at its middle
        [m], shape (3,), and the line's direction, shape (3,)."""
        middle = 0.5 * (line[0] + line[1])
        height = float(self.cell.sim.surface_height(middle[None, None], 0.05)[0, 0])
        return np.array([line[0][0], line[0][1], height]), np.append(line[1] - line[0], 0.0)

    @staticmethod
    def _arc(held: np.ndarray, point: np.ndarray, direction: np.ndarray, frames: int):
        """The fold arc from grasps ``held`` (2, 3) [m] over the line through ``point`` along
        ``direction``, shape (frames, 2, 3)."""
        path = fold_arc(held, point, direction, frames)
        # A grasp on cloth that stands above the fold line (a curled corner) is rotated to
        # below it, under the table, and drags the towel through it: no gripper goes lower
        # than the lowest grasp.
        path[..., 2] = np.maximum(path[..., 2], held[:, 2].min())
        return path

    def _planned_arc(self, grasps: np.ndarray, line: tuple, frames: int = 24) -> np.ndarray:
        """The fold arc of grippers 1 and 0 [m], shape (frames, 2, 3), as planned before
        the grasps: from the grasp points on the cloth's surface."""
        points = self._inset(grasps, line)
        held = np.column_stack([points, self.cell.sim.surface_height(points[None], 0.02)[0]])
        return self._arc(held, *self._fold_line(line), frames)

    def _fold(
        self, grasps: np.ndarray, line: tuple, layers: int, inferred: np.ndarray | None = None
    ) -> Outcome:
        cell = self.cell
        before = cell.coverage()
        points = self._inset(grasps, line)
        reaches = self._reaches(grasps, inferred)
        counts = self.cell.grasp_pair(points, self.config.grasp_inset, layers, reaches)
        if min(counts) == 0:
            return Outcome(False, "grip_lost", detail={"grasped": counts})
        held = cell.gripper_positions()[[1, 0]]
        point, direction = self._fold_line(line)
        side = np.cross(direction, held - point)[:, 2]
        if not (np.all(side > 0) or np.all(side < 0)):
            # Corners detected out of place planned a line between the grasps, not beside.
            cell.park(0)
            cell.park(1)
            reason = "the grasps do not lie on one side of the fold line the corners gave"
            return Outcome(False, "keypoint_miss", detail={"reason": reason, "grasped": counts})
        seconds = arc_duration(held, point, direction, speed=self.config.arc_speed)
        path = self._arc(held, point, direction, cell.frames_for(seconds))
        cell.follow(path, [1, 0])
        lower = max(float(path[-1, :, 2].mean() - point[2]) - 0.005, 0.0)
        retreat = fold_retreat(path[-1], point, direction, 0.0, 30, lower=lower)
        cell.follow(retreat, [1, 0])
        cell.park(0)
        cell.park(1)
        cell.settle(1.0)
        if cell.diverged:
            reason = cell.sim.divergence_reasons[0]
            return Outcome(False, "other", detail={"reason": f"simulation diverged: {reason}"})
        after = cell.coverage()
        detail = {"grasped": counts}
        if abs(after - 0.5 * before) > self.config.halving_tolerance:
            detail["reason"] = f"the fold did not halve the towel ({before:.2f} -> {after:.2f})"
            return Outcome(False, "other", after, detail=detail)
        return Outcome(True, coverage=after, detail=detail)

    def fold_1(self) -> Outcome:
        if self.corners is None:
            self.corners, self._corners_inferred = self._corners()
        corners = self.corners
        if corners is None:
            return Outcome(False, "keypoint_miss", detail={"reason": "fewer than 4 corners"})
        a, b, c, d = corners
        axes = [c - b]
        short = np.linalg.norm(b - a) + np.linalg.norm(d - c)
        if short >= self.config.square_ratio * (np.linalg.norm(c - b) + np.linalg.norm(a - d)):
            axes.append(b - a)  # a square's fold 1 may halve either pair of edges
        grasps, line = self._halving(corners, axes)
        return self._fold(grasps, line, layers=1, inferred=self._corners_inferred)

    def reposition(self) -> Outcome:
        stack, self._stack_inferred = self._corners()
        if stack is None:
            return Outcome(False, "keypoint_miss", detail={"reason": "fewer than 4 stack corners"})
        self.stack = stack
        a, b, _, _ = self.corners
        self._fold_2_axis = b - a
        arc = self._planned_arc(*self._halving(stack, [self._fold_2_axis]))
        if self.cell.reach_share(arc) >= 1.0:
            return Outcome(True)
        return self._turn(stack)

    def _turn(self, stack: np.ndarray) -> Outcome:
        """The seed's drag and turn between the folds, where the grippers do not reach all
        of fold 2's arc (the arms: its grasps lie on one side of the table): the stack's two
        corners nearest the arms grasped through both layers, the stack turned a quarter
        about its centre, whichever way they reach more of, while it is dragged to the
        table's centre; then its corners are detected again."""
        cell, config = self.cell, self.config
        centre, target = stack.mean(axis=0), np.asarray(HANG_XY, dtype=float)
        near = stack[np.argsort(stack[:, 1])[:2]]
        points = near + config.grasp_inset * (centre - near) / np.linalg.norm(
            centre - near, axis=1, keepdims=True
        )
        planned = np.column_stack([points, cell.sim.surface_height(points[None], 0.02)[0]])
        frames = cell.frames_for(TURN_SECONDS)
        shares = {
            angle: cell.reach_share(turn_path(planned, centre, angle, target, frames))
            for angle in (0.5 * math.pi, -0.5 * math.pi)
        }
        angle = max(shares, key=shares.get)
        counts = cell.grasp_pair(near, config.grasp_inset, layers=2)
        if min(counts) == 0:
            return Outcome(False, "grip_lost", detail={"grasped": counts, "turn": True})
        held = cell.gripper_positions()[[1, 0]]
        cell.follow(turn_path(held, centre, angle, target, frames), [1, 0])
        release_both(cell)
        if cell.diverged:
            reason = f"simulation diverged: {cell.sim.divergence_reasons[0]}"
            return Outcome(False, "other", detail={"reason": reason, "turn": True})
        cos, sin = math.cos(angle), math.sin(angle)
        self._fold_2_axis = np.array([[cos, -sin], [sin, cos]]) @ self._fold_2_axis
        stack, self._stack_inferred = self._corners()
        if stack is None:
            reason = "fewer than 4 stack corners after the turn"
            return Outcome(False, "keypoint_miss", detail={"reason": reason})
        self.stack = stack
        detail = {"turned": round(math.degrees(angle)), "grasped": counts}
        return Outcome(True, coverage=cell.coverage(), detail=detail)

    def fold_2(self) -> Outcome:
        grasps, line = self._halving(self.stack, [self._fold_2_axis])
        outcome = self._fold(grasps, line, layers=2, inferred=self._stack_inferred)
        detail = {**outcome.detail, **self.quality()}
        return Outcome(outcome.ok, outcome.failure, outcome.coverage, detail=detail)

    def quality(self) -> dict:
        """The folded stack's rectangularity (top-down mask) and the spread of the towel's
        four corners [m] (0 when all four lie on one another)."""
        cell = self.cell
        x = cell.positions
        corners = x[cell.sim.mesh.corner_indices, :2]
        spread = float(np.max(np.linalg.norm(corners[:, None] - corners[None], axis=2)))
        extent = float(np.ptp(x[:, :2], axis=0).max()) + 0.1
        centre = tuple(float(v) for v in x[:, :2].mean(axis=0))
        camera = Camera.top_down(resolution=256, extent=extent, center=centre)
        mask = Renderer(camera, cell.sim.mesh).render(cell.sim.positions).mask[0]
        return {"rectangularity": float(rectangularity(mask)), "corner_spread": spread}
