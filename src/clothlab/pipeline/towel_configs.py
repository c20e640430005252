"""Settings of seed 003's towel pipeline (seed ``003_6657a2c65b0f0622.txt``): the unfolding
(:mod:`clothlab.pipeline.unfold_ir`) and the alignment and folds
(:mod:`clothlab.pipeline.towel_folding`). Each checks its fields when made: a value out of
range is a ``ValueError`` naming the field and its unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from clothlab.checks import require_above, require_at_least, require_count, require_range
from clothlab.pipeline.tracing import TracingConfig
from clothlab.render.tactile import TactileConfig


@dataclass(frozen=True)
class UnfoldConfig:
    """Settings of the simulated unfolding.

    Attributes:
        pinch_friction: Friction coefficient of the fingertips on cloth [-].
        pinch_force: Grip force of the fingertips while tracing [N].
        pinch_half_extents: Region the fingertips squeeze, along ``u, v, n`` [m]: the pads
            (about 38 x 30 mm) plus half a vertex spacing, and the fingers' half thickness.
        pretrace_depth: How far below the held point the tracing starts [m].
        min_trace: Travel before a corner reading counts [m] (at the start the pads see the
            held corner's own shape).
        max_trace: Longest trace [m] (the longest towel edge is 1.1 m).
        edge_offset: The pads' centre starts this far outside the edge [m].
        corner_advance: After a corner reading the pads slide on this far before gripping
            [m]: the corner shows at the pads' leading side, and a grip there held the
            cloth 5 cm from the corner.
        corner_reach: A grasp within this distance (rest shape) of a corner holds it, and a
            detection this close to a corner finds it [m].
        exposed_outline: An edge lies exposed after tracing when the top camera sees both
            its corners and this fraction of the outline between them [-].
        edge_threshold: Least heatmap score of a corner of the exposed edge [-].
        edge_candidates: Most detections the exposed edge's second corner is chosen from.
        min_edge: Least distance between the exposed edge's two corners [m] (the shortest
            towel edge is 0.3 m).
        held_reach: A detection this close to where the lowest-point grasp let go is its
            corner; with none, that point is [m].
        slip_reach: After a trace that stopped as the cloth was about to slip out (not at a
            corner), no second corner lies this close to where the tracing grasp let go [m]:
            it held the edge between corners, and laid down that point looks like one.
        outline_angle: The exposed edge's second corner may also be a sharp corner of the
            towel's outline in the top image (:func:`clothlab.metrics.outline_corners`),
            one with an interior angle of at most this [deg]; 0 takes the detector's
            corners only. The detector misses the corner adjacent to the held one in most
            lay-downs where it fails, and three in five of those lie on the outline.
        outline_tolerance: The outline's polygon stays within this of its contour [m].
        outline_score: The score an outline corner competes with [-].
        stretch_traced: Before the lay-down after tracing, pull the grasps apart until the
            traced edge between them is taut (a 1 N pull, as a wrist force sensor reads it);
            otherwise they are held 0.9 of the way apart they were after tracing.
        swing: Before the lay-down after the lift by the exposed edge, the hanging towel is
            swung this far to either side across its plane, twice, so that folds that still
            hang closed open more often (:func:`clothlab.pipeline.towel_motions.swing`) [m];
            0: no swing.
        stop_on_judged: A verdict judged from the simulator's state (no edge exposed after
            tracing, the chosen corners not one edge's) ends the trial, as the seed's Table 1
            counts it; False: it is logged and the robot, which cannot know it, carries on
            and grasps and lifts the points it chose.
        tracing: The tactile servo's gains and stopping rules.
        sensor: The fingertip sensor.
    """

    pinch_friction: float = 0.4
    pinch_force: float = 5.0
    pinch_half_extents: tuple[float, float, float] = (0.031, 0.027, 0.015)
    pretrace_depth: float = 0.07
    min_trace: float = 0.08
    max_trace: float = 1.2
    edge_offset: float = 0.004
    corner_advance: float = 0.015
    corner_reach: float = 0.04
    exposed_outline: float = 0.75
    edge_threshold: float = 0.2
    edge_candidates: int = 6
    min_edge: float = 0.15
    held_reach: float = 0.03
    slip_reach: float = 0.04
    outline_angle: float = 120.0
    outline_tolerance: float = 0.02
    outline_score: float = 0.1
    stretch_traced: bool = True
    swing: float = 0.1
    stop_on_judged: bool = True
    # A towel's corners are right angles; on the pipeline's 2.5 cm mesh the readings of a
    # crumpled edge kink by 45-50 degrees well before a corner.
    tracing: TracingConfig = field(
        default_factory=lambda: TracingConfig(speed=0.04, corner_angle=math.radians(60.0))
    )
    sensor: TactileConfig = field(default_factory=TactileConfig)

    def __post_init__(self) -> None:
        require_at_least("pinch_friction", self.pinch_friction, 0.0, "[-]")
        require_above("pinch_force", self.pinch_force, 0.0, "[N]")
        extents = self.pinch_half_extents
        if len(extents) != 3:
            raise ValueError(f"pinch_half_extents must be 3 lengths (u, v, n) [m], got {extents!r}")
        for axis, value in zip("uvn", extents, strict=True):
            require_above(f"pinch_half_extents[{axis}]", value, 0.0, "[m]")
        for name in ("pretrace_depth", "corner_reach", "min_edge", "held_reach"):
            require_above(name, getattr(self, name), 0.0, "[m]")
        for name in ("min_trace", "edge_offset", "corner_advance", "slip_reach", "swing"):
            require_at_least(name, getattr(self, name), 0.0, "[m]")
        require_above("max_trace", self.max_trace, self.min_trace, "[m] (above min_trace)")
        require_range("exposed_outline", self.exposed_outline, 0.0, 1.0, "[-]")
        require_range("edge_threshold", self.edge_threshold, 0.0, 1.0, "[-]")
        require_count("edge_candidates", self.edge_candidates, 2)
        require_range("outline_angle", self.outline_angle, 0.0, 180.0, "[deg]")
        require_above("outline_tolerance", self.outline_tolerance, 0.0, "[m]")
        require_range("outline_score", self.outline_score, 0.0, 1.0, "[-]")
        for name in ("stretch_traced", "stop_on_judged"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class FoldConfig:
    """Settings of alignment and folding.

    Attributes:
        max_turn: Largest turn of the long edges from the table's y axis that counts as
            aligned [rad].
        max_offset: Largest distance of the towel's centre from the table's centre [m].
        grasp_inset: Grasps lie this far inside the detected corners [m].
        arc_speed: Mean gripper speed along a fold arc [m/s].
        relay_below: An aligned towel whose cloth the top camera sees covers less than
            this fraction of the area it showed hanging open from the lift (the grasps' span
            times its depth, about a tenth under its flat area) is lifted and laid down
            again, up to the last alignment attempt [-].
        min_unfolded: Least coverage of the aligned towel before it is folded [-]: one that
            covers less still lies folded (a corner or an edge folded over), which the folds
            would stack into something other than a towel folded twice.
        halving_tolerance: Allowed difference of a fold's coverage from half the coverage
            before it [-].
        corner_threshold: Least heatmap score of a corner when all four are needed (lower
            than the edge detection's 0.2: four are known to be there) [-].
        corner_candidates: Most detections the four corners are chosen from.
        inferred_reach: A grasp at a corner that only completes the rectangle of three
            detected ones (the towel's corner there is folded under, or off the image) that
            closes on nothing is tried once more on the nearest cloth the top camera sees
            within this distance [m] (other grasps: 4 cm).
        inferred_weight: A rectangle completed from three detections wins over four
            detected corners where its outline score (the outline evidence along its sides
            times its fill of the towel), weighted by this, is higher [-], in [0, 1].
        swing: Before each lay-down that aligns the towel, it is swung this far to either
            side across its plane, twice, hanging from its short edge [m]; 0: no swing.
        square_ratio: A towel whose detected short edges are at least this fraction of its
            long ones is aligned with either pair of edges along the table's y axis [-]
            (the square towels' ratio is 1, the others' 0.35-0.71).
    """

    max_turn: float = math.radians(10.0)
    max_offset: float = 0.08
    grasp_inset: float = 0.01
    arc_speed: float = 0.2
    relay_below: float = 0.9
    min_unfolded: float = 0.8
    halving_tolerance: float = 0.1
    corner_threshold: float = 0.1
    corner_candidates: int = 8
    inferred_reach: float = 0.08
    inferred_weight: float = 0.9
    swing: float = 0.1
    square_ratio: float = 0.8

    def __post_init__(self) -> None:
        require_range("max_turn", self.max_turn, 0.0, 0.5 * math.pi, "[rad]")
        require_at_least("max_offset", self.max_offset, 0.0, "[m]")
        require_at_least("grasp_inset", self.grasp_inset, 0.0, "[m]")
        require_at_least("swing", self.swing, 0.0, "[m]")
        require_above("arc_speed", self.arc_speed, 0.0, "[m/s]")
        require_at_least("relay_below", self.relay_below, 0.0, "[-]")
        require_range("min_unfolded", self.min_unfolded, 0.0, 1.0, "[-]")
        require_range("halving_tolerance", self.halving_tolerance, 0.0, 1.0, "[-]")
        require_range("corner_threshold", self.corner_threshold, 0.0, 1.0, "[-]")
        require_count("corner_candidates", self.corner_candidates, 4)
        require_at_least("inferred_reach", self.inferred_reach, 0.0, "[m]")
        require_range("inferred_weight", self.inferred_weight, 0.0, 1.0, "[-]")
        require_range("square_ratio", self.square_ratio, 0.0, 1.0, "[-]")


__all__ = ["FoldConfig", "UnfoldConfig"]
