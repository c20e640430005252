"""UnfoldIR on the simulator: from a crumpled towel to a towel unfolded by lifting one edge
(seed ``003_6657a2c65b0f0622.txt``, "Unfolding" and Figure 1.1-1.8).

The stages, each returning a :class:`clothlab.pipeline.towel.Outcome`:

1. ``grasp_highest``: the top camera's highest cloth point, grasped from above by gripper 0.
2. ``grasp_lowest``: lifted to the hang height; the side depth camera's lowest point is
   grasped by gripper 1, then gripper 0 lets go and the towel hangs from gripper 1.
3. ``trace``: the "pretrace" finds the towel's silhouette edge a few centimetres below the
   held point in the side camera's point cloud (on its +x side); gripper 0 closes
   its tactile fingertips on it as a sliding pinch (:meth:`clothlab.sim.ClothSim.close_pinch`)
   and the tactile servo (:func:`clothlab.pipeline.tracing.tracing_step`) slides down along
   the edge until the sensor reads a corner or the cloth is about to slip out, then grips.
   The seed traces horizontally so that its arms reach along larger towels; floating grippers
   need no reach, so this follows UnfoldIR's original downward tracing, along the edge.
   (Horizontal tracing was tried, the pinched edge first swung up level with the held
   corner: in 4 of 4 trials the cloth slid out of the pads within 2 cm.)
4. ``lay_down_traced``: both grasps brought level and pulled apart until the traced edge
   between them is taut (:func:`clothlab.pipeline.towel_motions.stretch_apart`), the towel
   swept down onto the table so that the traced edge lies on top; fails with
   ``edge_not_exposed`` unless the top camera sees an edge of the towel: both its corners
   and most of the outline between them (a judgement the seed's authors made by eye, made
   here from the simulator's state, :mod:`clothlab.pipeline.towel_judge`). Tracing that
   follows a fold, or slips off early, can still expose one (the seed's Figure 1.5).
5. ``detect_edge``: of the keypoint detector's corners (and the sharp corners of the towel's
   outline, which it misses most often), the one nearest where the
   lowest-point grasp (a corner) was laid down, and the one the towel's outline runs
   straight to from there in the top image (cloth on one side, table on the other). Fails
   with ``keypoint_miss`` unless they are the two corners of one edge (judged, as above).
6. ``grasp_edge``: both corners grasped from above.
7. ``lift_unfold``: lifted by that edge so the towel hangs open, laid down flat.

The two judged verdicts (stages 4 and 5) end the trial, as the seed's Table 1 counts them;
with :attr:`UnfoldConfig.stop_on_judged` off they are logged (``Outcome.judged``) and the
robot goes on with what it saw: it grasps and lifts the two points it chose.
"""

from __future__ import annotations

import math

import numpy as np

from clothlab.perception.keypoints import KeypointDetector
from clothlab.perception.tactile import estimate
from clothlab.pipeline.towel import Outcome
from clothlab.pipeline.towel_configs import UnfoldConfig
from clothlab.pipeline.towel_judge import adjacent, corner_at, exposed_edges, held_corner
from clothlab.pipeline.towel_motions import grasp_distance, hanging_depth, lay_down, release_both
from clothlab.pipeline.towel_scene import HANG_XY, TowelCell
from clothlab.pipeline.towel_views import (
    TrueCorners,
    corner_detections,
    edge_ends,
    silhouette_edge,
    with_outline_corners,
)
from clothlab.pipeline.tracing import CORNER, LOST, TRACING, tracing_step
from clothlab.render.tactile import cell_centres, tactile_reading


def layers_under(reading: np.ndarray, level: float, transmission: float) -> int:
    """Cloth layers between the fingertips in a reading's dark cluster (values below
    ``level``, or the whole reading if none is): each layer keeps the fraction
    ``transmission`` of the light (:mod:`clothlab.render.tactile`), so the cluster's median
    reads ``255 t**k``; 0 if it reads brighter than half a layer's attenuation."""
    values = np.asarray(reading, dtype=float)
    dark = values[values < level]
    if len(dark) == 0:  # one cluster: all open, or cloth over every cell
        dark = values
    median = max(float(np.median(dark)), 1.0)
    if median >= 255.0 * math.sqrt(transmission):
        return 0
    return max(1, round(math.log(median / 255.0) / math.log(transmission)))


#: Seconds the towel hangs from the lowest-point grasp before the pretrace.
HANG_SETTLE = 4.0


class Unfolding:
    """The unfolding stages on one :class:`TowelCell`; each method is one stage."""

    def __init__(
        self,
        cell: TowelCell,
        detector: KeypointDetector | TrueCorners | None,
        config: UnfoldConfig | None = None,
    ):
        self.cell = cell
        self.detector = detector
        self.config = config or UnfoldConfig()
        self.laid_ends: np.ndarray | None = None  # world points of the traced edge's ends
        self.trace_status: str | None = None  # how the trace stopped
        self.edge_corners: np.ndarray | None = None  # detected corners to lift by
        self.hung_area: float | None = None  # [m^2] the lifted towel's span times its depth

    def _failed(self, failure: str, reason: str, **detail) -> Outcome:
        return Outcome(False, failure, detail={"reason": reason, **detail})

    def _judged(
        self, failure: str, reason: str, coverage: float | None = None, **detail
    ) -> Outcome:
        """A failure judged from the simulator's state: it ends the trial, or, with
        ``config.stop_on_judged`` off, is logged while the robot carries on."""
        detail = {"reason": reason, **detail}
        if self.config.stop_on_judged:
            return Outcome(False, failure, coverage, detail=detail)
        return Outcome(True, coverage=coverage, detail=detail, judged=failure)

    def _diverged(self) -> Outcome | None:
        if self.cell.diverged:
            reasons = self.cell.sim.divergence_reasons[0]
            return self._failed("other", f"simulation diverged: {reasons}")
        return None

    # ------------------------------------------------------------------ 1.1
    def grasp_highest(self) -> Outcome:
        cell = self.cell
        points = cell.cloth_points("top")
        points = points[points[:, 2] > 0.002]
        if len(points) == 0:
            return self._failed("other", "the top camera sees no cloth")
        top = points[np.argmax(points[:, 2])] - [0.0, 0.0, 0.005]
        if cell.grasp(0, top) == 0:
            return self._failed("grip_lost", "the highest-point grasp closed on nothing")
        cell.move([0], np.array([[*HANG_XY, cell.hang_height]]), 2.5)
        cell.settle(1.5)
        return self._diverged() or Outcome(True, detail={"highest": top.tolist()})

    # ------------------------------------------------------------------ 1.2
    def grasp_lowest(self) -> Outcome:
        cell = self.cell
        points = cell.cloth_points("side")
        points = points[points[:, 2] > 0.02]
        if len(points) == 0:
            return self._failed("grip_lost", "the side camera sees no hanging cloth")
        low = points[np.argmin(points[:, 2])] + [0.0, 0.0, 0.005]
        if cell.jaw_grasp(1, low, approach=(0.0, 1.0, 0.0)) == 0:
            return self._failed("grip_lost", "the lowest-point grasp closed on nothing")
        cell.park(0)
        cell.move([1], np.array([[HANG_XY[0] - 0.1, HANG_XY[1], cell.hang_height]]), 2.5)
        # Hanging from its corner the towel opens under its weight; a crumpled one takes a
        # few seconds (after 2 s the tactile reading at the edge was a scatter of folds).
        cell.settle(HANG_SETTLE)
        mesh = cell.sim.mesh
        rest = mesh.rest_positions
        held = cell.held(1)
        to_corner = np.linalg.norm(
            rest[held][:, None] - rest[mesh.corner_indices][None], axis=2
        ).min()
        return self._diverged() or Outcome(True, detail={"lowest_to_corner": float(to_corner)})

    # ------------------------------------------------------------------ 1.3-1.4
    def trace(self) -> Outcome:
        cell, config = self.cell, self.config
        hold = cell.sim.gripper_positions[0, 1]
        edge = silhouette_edge(
            cell.cloth_points("side"), hold, config.pretrace_depth, np.array([1.0, 0.0, 0.0])
        )
        if edge is None:
            return self._failed("edge_not_exposed", "the pretrace found no edge below the grasp")
        point, rotation = edge
        u, v = rotation[:, 0], rotation[:, 1]
        pad = self._centre_on_edge(point, rotation)
        cell.teleport(0, pad)
        pinched = cell.sim.close_pinch(
            0, rotation, config.pinch_half_extents, config.pinch_friction, config.pinch_force
        )[0]
        if pinched == 0:
            cell.park(0)
            return self._failed("grip_lost", "the fingertips closed on no cloth")
        centres = cell_centres(config.sensor)
        layers = None
        start, dt = pad.copy(), cell.sim.config.frame_dt
        max_frames = int(config.max_trace / config.tracing.speed / dt)
        status = TRACING
        for _ in range(max_frames):
            reading = tactile_reading(
                cell.positions, cell.sim.mesh.triangles, pad, rotation, config.sensor
            )
            command = tracing_step(reading, centres, config.tracing)
            # Logged: tracing one layer works best (seed 003). Read as the pads close, before
            # they squeeze the cloth, so layers farther apart than the sensor's reach read 1.
            if layers is None:
                level = command.estimate.threshold.level
                layers = layers_under(reading, level, config.sensor.layer_transmission)
            status = command.status
            velocity = command.velocity
            if status == CORNER and np.dot(pad - start, u) < config.min_trace:
                status = TRACING
                offset = float(command.estimate.centroid[1]) - config.tracing.reference
                across = np.clip(
                    config.tracing.gain * offset,
                    -config.tracing.max_correction,
                    config.tracing.max_correction,
                )
                velocity = np.array([config.tracing.speed, across])
            if status != TRACING:
                break
            pad = self._move_pads(pad + dt * (velocity[0] * u + velocity[1] * v))
        if status == CORNER:  # on, until the corner is between the pads, not at their side
            for _ in range(cell.frames_for(config.corner_advance / config.tracing.speed)):
                pad = self._move_pads(pad + dt * config.tracing.speed * u)
        travelled = float(np.dot(pad - start, u))  # with the slide past a corner
        self.trace_status = status
        cell.sim.open_grippers([0])
        if status == LOST:
            cell.park(0)
            return self._failed("grip_lost", "the cloth left the fingertips", travelled=travelled)
        # The trace ends with a firm grip where the pads are.
        if cell.sim.close_grippers([0])[0, 0] == 0:
            cell.park(0)
            return self._failed("grip_lost", "no cloth under the pads at the end", status=status)
        return self._diverged() or Outcome(
            True, detail={"trace_status": status, "travelled": travelled, "layers": layers}
        )

    def _move_pads(self, pad: np.ndarray) -> np.ndarray:
        """Moves the tracing fingertips to ``pad`` [m] over one frame; returns ``pad``."""
        targets = self.cell.sim.gripper_positions
        targets[0, 0] = pad
        self.cell.sim.set_gripper_targets(targets)
        self.cell.step(1)
        return pad

    def _centre_on_edge(self, point: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """Where to close the fingertips: across the seen edge (along ``v``), the offset whose
        tactile reading (the open fingertips read too) shows an edge with the cloth covering
        closest to half the cells; the camera's edge is a pixel or two off."""
        config, cell = self.config, self.cell
        centres = cell_centres(config.sensor)
        best, best_score = point + config.edge_offset * rotation[:, 1], np.inf
        for offset in np.arange(0.012, -0.0201, -0.002):
            pad = point + offset * rotation[:, 1]
            reading = tactile_reading(
                cell.positions, cell.sim.mesh.triangles, pad, rotation, config.sensor
            )
            found = estimate(reading, centres, config.tracing.min_contrast)
            if found.threshold.has_edge and abs(found.dark_fraction - 0.5) < best_score:
                best, best_score = pad, abs(found.dark_fraction - 0.5)
        return best

    # ------------------------------------------------------------------ 1.5
    def lay_down_traced(self) -> Outcome:
        cell, config = self.cell, self.config
        # The traced edge runs between the grasps, often slack or folded where the towel was
        # crumpled: pulled taut, it lands straight and on top more often (start sets 0-3:
        # an edge exposed in 53, 51, 54 and 49 of 60 trials against 47, 42, 43 and 44).
        span = 0.9 * grasp_distance(cell)
        lay_down(cell, span, cell.hang_height, stretch=config.stretch_traced)
        ends = release_both(cell)
        outcome = self._diverged()
        if outcome is not None:
            return outcome
        coverage = cell.coverage()
        if min(len(held) for held in ends) == 0:
            return Outcome(
                False, "grip_lost", coverage, detail={"reason": "a grasp let go while laying down"}
            )
        mesh = cell.sim.mesh
        corners = [held_corner(mesh, held, config.corner_reach) for held in ends]
        # Any edge: the edge the detector then picks need not start at the held corner (if
        # that corner was not detected), and an edge lifted by two corners unfolds the towel.
        exposed = exposed_edges(cell, config.exposed_outline)
        detail = {
            "held_corners": [int(c) for c in corners if c >= 0],
            "exposed_edges": [[int(a), int(b)] for a, b in exposed],
        }
        # Where the two grasps were laid down: the exposed edge is looked for there.
        self.laid_ends = np.array([cell.positions[held].mean(axis=0) for held in ends])
        if not exposed:
            return self._judged(
                "edge_not_exposed",
                "no edge lies exposed after tracing",
                coverage=coverage,
                **detail,
            )
        return Outcome(True, coverage=coverage, detail=detail)

    # ------------------------------------------------------------------ 1.5 (detector)
    def detect_edge(self) -> Outcome:
        cell, config = self.cell, self.config
        if self.detector is None:
            raise ValueError("detect_edge needs a keypoint detector; this Unfolding has none")
        if self.laid_ends is None:
            return self._failed("keypoint_miss", "nothing was laid down to look at")
        found = corner_detections(
            cell, self.detector, config.edge_threshold, config.edge_candidates
        )
        if config.outline_angle > 0 and not isinstance(self.detector, TrueCorners):
            found = with_outline_corners(
                found, cell, config.outline_angle, config.outline_tolerance, config.outline_score
            )
        # The edge starts at the corner the lowest-point grasp held, where it was laid down:
        # a detection there, or that point itself if the detector missed it (the robot knows
        # where it let go), and ends at the detection with the most outline and score.
        held, traced = self.laid_ends[0, :2], self.laid_ends[1, :2]
        if len(found) == 0 or np.linalg.norm(found.points - held, axis=1).min() > config.held_reach:
            pixel = cell.renderer("top").camera.project(self.laid_ends[:1])[0][0]
            found = found.with_corner(held, pixel)
        avoid = None if self.trace_status == CORNER else traced
        ends = edge_ends(found, held, config.min_edge, avoid, config.slip_reach)
        if ends is None:
            return self._failed("keypoint_miss", "no second corner an edge's length away")
        first, second, evidence = ends
        points = found.points
        chosen = points[[first, second]]
        # Judged from the simulator's state (the seed's authors judged it by eye).
        corners = [corner_at(cell, point, config.corner_reach) for point in chosen]
        detail = {
            "edge_corners": chosen.tolist(),
            "corners": corners,
            "outline_evidence": evidence,
        }
        self.edge_corners = chosen
        if min(corners) < 0:
            return self._judged("keypoint_miss", "a chosen detection is no corner", **detail)
        if not adjacent(cell.sim.mesh, *corners):
            return self._judged("keypoint_miss", "the chosen corners are not one edge's", **detail)
        return Outcome(True, detail=detail)

    # ------------------------------------------------------------------ 1.6
    def grasp_edge(self) -> Outcome:
        cell = self.cell
        corners = self.edge_corners
        inward = corners[::-1] - corners
        inward /= np.linalg.norm(inward, axis=1, keepdims=True)
        heights = cell.sim.surface_height(corners[None], 0.02)[0]
        counts = []
        for gripper, corner, towards, height in zip((1, 0), corners, inward, heights, strict=True):
            point = np.array([*(corner + 0.01 * towards), height])
            counts.append(cell.grasp(gripper, point) or cell.regrasp_on_cloth(gripper, point))
        if min(counts) == 0:
            cell.park(0)
            cell.park(1)
            return self._failed("grip_lost", "a corner grasp closed on nothing", grasped=counts)
        return Outcome(True, detail={"grasped": counts})

    # ------------------------------------------------------------------ 1.7-1.8
    def lift_unfold(self) -> Outcome:
        cell = self.cell
        a, b = cell.sim.gripper_positions[0, 1], cell.sim.gripper_positions[0, 0]
        # A little closer than detected (the stretch below finds the taut span): corners
        # detected off the towel's true corners may lie farther apart than its edge is long.
        span = 0.9 * float(np.linalg.norm((b - a)[:2]))
        height = cell.hang_height
        centre = 0.5 * (a + b)
        left = np.array([centre[0], centre[1], height]) - 0.5 * span * _unit(b - a)
        right = left + span * _unit(b - a)
        cell.move([1, 0], np.stack([left, right]), 2.0)
        if min(len(cell.held(0)), len(cell.held(1))) == 0:
            return self._failed("grip_lost", "a corner slipped out during the lift")
        cell.settle(1.0)
        # Laid down from as high as the towel hangs (the side camera's lowest point), and
        # pulled apart until the edge is taut: detected on a crumpled edge, the corners lie
        # closer than the edge is long, and a slack edge hangs folded.
        lay_height = min(height, hanging_depth(cell) + 0.25)
        span, depth = lay_down(
            cell, span, lay_height, stretch=True, swing_amplitude=self.config.swing
        )
        # Hanging open by one edge, the towel showed about its flat area (a tenth less: the
        # grasps hold it inside its corners, and it sags).
        self.hung_area = span * depth
        release_both(cell)
        return self._diverged() or Outcome(True, coverage=self.cell.coverage())


def _unit(vector: np.ndarray) -> np.ndarray:
    flat = np.array([vector[0], vector[1], 0.0])
    norm = np.linalg.norm(flat)
    return flat / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])


__all__ = ["UnfoldConfig", "Unfolding", "layers_under"]
