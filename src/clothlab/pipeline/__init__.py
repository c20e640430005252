"""Whole-task pipelines: seed 003's towel pipeline, from a crumpled towel to a towel folded
twice. The state machine and its tables (``towel``), the tactile tracing servo
(``tracing``), the simulated work cell (``towel_scene``) and what its cameras see
(``towel_views``), UnfoldIR's stages (``unfold_ir``),
alignment and the fold arcs (``towel_folding``) with the corners' geometry
(``towel_corners``) and one trial (``towel_trial``)."""
