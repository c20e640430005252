"""Whole-task pipelines: the towel pipeline state machine (seed 003) and the tactile
tracing servo its unfolding uses."""
