"""Whole-task pipelines: stage sequences over the primitives, with their logs."""
